// The JavaScript package (web/pkg, built by web/build.sh) and the page
// (web/index.html) in headless Chromium on SwiftShader's WebGPU. Prints one
// JSON report for tests/web.rs, which compares it with the native crate:
//
//   node tests/browser/web.cjs NODE_MODULES CHROMIUM SCREENSHOT.png TIMES...
//
// - frames: crowd.frame(t) (WebGPU) of examples/crowd.json at each time,
//   and frameCpu(t) (the wasm CPU path);
// - eval: evalTracks(examples/walk.json) at the same times;
// - drawn: crowd.draw into a canvas at two times, the pixels that are not
//   the background and the pixels that changed between them;
// - page: web/index.html drawing live (its frame count grows), saved as
//   SCREENSHOT.png; the page given a bad crowd file shows its error;
// - speed: agent evaluations per second of crowd.frame and crowd.draw.
"use strict";
const fs = require("node:fs");
const http = require("node:http");
const path = require("node:path");

const [modulesDir, chromium, shot, ...timeArgs] = process.argv.slice(2);
const times = timeArgs.map(Number);
const { launch } = require("./chromium.cjs");
const root = path.resolve(__dirname, "..", "..", "web");
const bad = '{"version": 1,\n  "paths": {"a": {"interpolation": "linear", "keys": []}},\n  "agents": [{"path": "b", "duration": 1}]}\n';
const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm", ".json": "application/json" };

const server = http.createServer((req, res) => {
  const url = new URL(req.url, "http://x");
  if (url.pathname === "/bad.json") {
    res.writeHead(200, { "content-type": "application/json" });
    return res.end(bad);
  }
  if (url.pathname === "/test.html") {
    res.writeHead(200, { "content-type": "text/html" });
    return res.end("<!doctype html><title>test</title>");
  }
  const file = path.join(root, path.normalize(url.pathname === "/" ? "/index.html" : url.pathname));
  if (!file.startsWith(root) || !fs.existsSync(file)) {
    res.writeHead(404);
    return res.end();
  }
  res.writeHead(200, { "content-type": types[path.extname(file)] || "application/octet-stream" });
  fs.createReadStream(file).pipe(res);
});

// In the test page: the package's API.
async function api(times) {
  const m = await import("/pkg/inbetween_web.js");
  await m.default();
  const crowdText = await (await fetch("/examples/crowd.json")).text();
  const walk = await (await fetch("/examples/walk.json")).text();
  const crowd = m.Crowd.fromJson(crowdText, { "walk.json": walk });
  const out = { agents: crowd.agents, frames: [], cpu: [] };
  for (const t of times) {
    const f = await crowd.frame(t);
    out.frames.push({
      time: t,
      positions: Array.from(f.positions),
      alive: f.alive ? Array.from(f.alive) : null,
      // (NaN is not JSON: null)
      attributes: f.attributes ? Array.from(f.attributes, (x) => (Number.isNaN(x) ? null : x)) : null,
      width: f.attributeWidth,
    });
    const c = crowd.frameCpu(t);
    out.cpu.push({ time: t, positions: Array.from(c.positions) });
  }
  const e = m.evalTracks(walk, new Float64Array(times));
  out.eval = { names: e.names, dims: e.dims, values: Array.from(e.values) };
  // drawing: the canvas copied into a 2-D one in the same task
  const canvas = document.createElement("canvas");
  canvas.width = 320;
  canvas.height = 240;
  document.body.appendChild(canvas);
  const copy = document.createElement("canvas");
  copy.width = canvas.width;
  copy.height = canvas.height;
  const ctx = copy.getContext("2d", { willReadFrequently: true });
  const pixels = async (t) => {
    await crowd.draw(canvas, t);
    ctx.drawImage(canvas, 0, 0);
    return ctx.getImageData(0, 0, copy.width, copy.height).data;
  };
  const a = await pixels(1.0);
  const b = await pixels(3.0);
  let lit = 0;
  let changed = 0;
  const bg = [20, 22, 28];
  for (let i = 0; i < a.length; i += 4) {
    if (Math.abs(a[i] - bg[0]) + Math.abs(a[i + 1] - bg[1]) + Math.abs(a[i + 2] - bg[2]) > 12) lit++;
    if (a[i] !== b[i] || a[i + 1] !== b[i + 1] || a[i + 2] !== b[i + 2]) changed++;
  }
  out.drawn = { pixels: a.length / 4, lit, changed };
  // errors are exceptions with the crate's message
  try {
    m.Crowd.fromJson(await (await fetch("/bad.json")).text());
    out.error = null;
  } catch (err) {
    out.error = String(err.message);
  }
  // speed: a larger crowd (the first emitter's count raised), frames in a row
  const doc = JSON.parse(crowdText);
  doc.emitters[0].count = 20000;
  const big = m.Crowd.fromJson(JSON.stringify(doc), { "walk.json": walk });
  await big.frame(0);
  const n = 10;
  let t0 = performance.now();
  for (let k = 1; k <= n; k++) await big.frame(k * 0.1);
  const frameSec = (performance.now() - t0) / 1000 / n;
  await big.draw(canvas, 0);
  t0 = performance.now();
  for (let k = 1; k <= n; k++) await big.draw(canvas, k * 0.1);
  // (the last draw's work is done once a readback after it returns)
  await big.frame(2);
  const drawSec = (performance.now() - t0) / 1000 / (n + 1);
  out.speed = { agents: big.agents, frame_s: frameSec, draw_s: drawSec };
  return out;
}

(async () => {
  await new Promise((ok) => server.listen(0, "127.0.0.1", ok));
  const base = `http://127.0.0.1:${server.address().port}`;
  const browser = await launch(modulesDir, chromium, ["--window-size=900,800"]);
  const report = {};
  try {
    const page = await browser.newPage();
    const logs = [];
    page.on("console", (m) => logs.push(m.text()));
    page.on("pageerror", (e) => logs.push(String(e)));
    await page.goto(`${base}/test.html`);
    Object.assign(report, await page.evaluate(api, times));
    // the page, live
    const live = await browser.newPage();
    live.on("pageerror", (e) => logs.push(String(e)));
    await live.setViewport({ width: 860, height: 760 });
    await live.goto(`${base}/index.html`);
    await live.waitForFunction(() => Number(document.body.dataset.frames || 0) >= 3 || document.body.dataset.state === "error", { timeout: 120000 });
    const first = await live.evaluate(() => Number(document.body.dataset.frames || 0));
    await new Promise((ok) => setTimeout(ok, 1500));
    const later = await live.evaluate(() => Number(document.body.dataset.frames || 0));
    const a = await live.screenshot({ path: shot });
    await new Promise((ok) => setTimeout(ok, 700));
    const b = await live.screenshot();
    report.page = {
      state: await live.evaluate(() => document.body.dataset.state || ""),
      error: await live.evaluate(() => document.getElementById("error").textContent),
      frames: [first, later],
      screenshots_differ: !a.equals(b),
      readout: await live.evaluate(() => document.getElementById("ms").textContent),
    };
    // a bad file: its message on the page
    const broken = await browser.newPage();
    await broken.goto(`${base}/index.html?file=/bad.json`);
    await broken.waitForFunction(() => document.body.dataset.state === "error", { timeout: 60000 });
    report.page_error = await broken.evaluate(() => document.getElementById("error").textContent);
    report.logs = logs;
  } finally {
    await browser.close();
    server.close();
  }
  console.log(JSON.stringify(report));
})().catch((e) => {
  console.error(e);
  process.exit(2);
});
