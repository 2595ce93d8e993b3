// The page: loads a crowd file (examples/crowd.json, or ?file=NAME) with
// the keyframe files it references, and draws it with the crate's renderer
// into the canvas, live; play/pause, a time slider, the first emitter's
// agent count, and the time each frame takes. A file the crate refuses
// shows its error (file:line:column) on the page.
import init, { Crowd } from "./pkg/inbetween_web.js";

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const name = params.get("file") || "examples/crowd.json";
$("file").textContent = name;

const fail = (e) => {
  $("error").textContent = String(e && e.message ? e.message : e);
  document.body.dataset.state = "error";
};

async function load(text) {
  // the keyframe files the crowd's paths reference, from beside it
  const files = {};
  const doc = JSON.parse(text);
  const base = name.includes("/") ? name.slice(0, name.lastIndexOf("/") + 1) : "";
  for (const p of Object.values(doc.paths || {})) {
    if (p && typeof p.file === "string" && !(p.file in files)) {
      const r = await fetch(base + p.file);
      if (r.ok) files[p.file] = await r.text();
    }
  }
  return Crowd.fromJson(text, files);
}

async function main() {
  await init();
  let text = await (await fetch(name)).text();
  let crowd;
  try {
    crowd = await load(text);
  } catch (e) {
    return fail(e);
  }
  const canvas = $("view");
  let playing = true;
  let t = 0;
  let last = performance.now();
  let count = null;
  try {
    count = JSON.parse(text).emitters?.[0]?.count ?? null;
  } catch (_) {}
  $("count").value = count ?? "";
  $("count").disabled = count === null;
  $("agents").textContent = `${crowd.agents} agents`;
  $("play").onclick = () => {
    playing = !playing;
    $("play").textContent = playing ? "pause" : "play";
  };
  $("time").oninput = () => {
    t = Number($("time").value);
  };
  $("count").onchange = async () => {
    const doc = JSON.parse(text);
    doc.emitters[0].count = Math.max(0, Math.floor(Number($("count").value)));
    try {
      const next = await load(JSON.stringify(doc));
      crowd.free();
      crowd = next;
      $("agents").textContent = `${crowd.agents} agents`;
      $("error").textContent = "";
    } catch (e) {
      fail(e);
    }
  };
  // the frame time: between animation frames (the GPU's work included,
  // which the browser waits for before the next), smoothed
  let ms = null;
  const frame = async (now) => {
    const dt = now - last;
    if (playing) {
      t += dt / 1000;
      if (t > Number($("time").max)) t = 0;
      $("time").value = t;
    }
    last = now;
    ms = ms === null ? dt : 0.9 * ms + 0.1 * dt;
    $("now").textContent = `${t.toFixed(2)} s`;
    try {
      await crowd.draw(canvas, t);
    } catch (e) {
      return fail(e);
    }
    $("ms").textContent = `${ms.toFixed(1)} ms a frame`;
    document.body.dataset.state = "drawing";
    document.body.dataset.frames = String(Number(document.body.dataset.frames || 0) + 1);
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
}

main().catch(fail);
