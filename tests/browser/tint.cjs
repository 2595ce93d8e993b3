// Every WGSL module the crate composes, compiled by Chromium's WebGPU (Tint)
// in headless Chromium, and every compute pipeline the crate makes created
// from it with the crate's own bind group layout, on a device with WebGPU's
// default limits. Prints one JSON report; exits 1 on any message.
//
//   node tests/browser/tint.cjs WGSL_DIR NODE_MODULES [CHROMIUM]
//
// WGSL_DIR is written by `inbetween info --wgsl WGSL_DIR` (the modules and
// pipelines.json); NODE_MODULES holds puppeteer-core. A negative control, a
// module with a constant NaN, must be rejected.
"use strict";
const fs = require("node:fs");
const http = require("node:http");
const path = require("node:path");

const [dir, modulesDir, chromium = "/usr/bin/chromium"] = process.argv.slice(2);
const { launch } = require("./chromium.cjs");
const manifest = JSON.parse(fs.readFileSync(path.join(dir, "pipelines.json"), "utf8"));
const modules = manifest.modules.map((name) => ({
  name,
  code: fs.readFileSync(path.join(dir, name), "utf8"),
}));
const control = {
  name: "control.wgsl",
  code:
    "const nan = bitcast<f32>(0x7fc00000u);\n" +
    "@group(0) @binding(0) var<storage, read_write> out: array<f32>;\n" +
    "@compute @workgroup_size(1) fn main() { out[0] = nan; }\n",
};

// In the page: compile each module, then make each pipeline.
async function check(modules, pipelines, control) {
  const adapter = await navigator.gpu.requestAdapter();
  if (!adapter) return { fatal: "no WebGPU adapter" };
  const info = adapter.info || {};
  // no required limits: WebGPU's defaults
  const device = await adapter.requestDevice();
  const compile = async (m) => {
    device.pushErrorScope("validation");
    const module = device.createShaderModule({ label: m.name, code: m.code });
    const ci = await module.getCompilationInfo();
    const err = await device.popErrorScope();
    const messages = ci.messages.map(
      (x) => `${m.name}:${x.lineNum}:${x.linePos}: ${x.type}: ${x.message}`,
    );
    if (err) messages.push(`${m.name}: ${err.message}`);
    return { module, messages };
  };
  const compiled = {};
  const out = { adapter: `${info.vendor || ""} ${info.architecture || ""} ${info.description || ""}`.trim(), modules: [], pipelines: [] };
  for (const m of modules) {
    const c = await compile(m);
    compiled[m.name] = c.module;
    out.modules.push({ name: m.name, messages: c.messages });
  }
  for (const p of pipelines) {
    const variants = p.rotation_free ? [{}, { ROTATIONS: 0 }] : [{}];
    for (const constants of variants) {
      const messages = [];
      device.pushErrorScope("validation");
      let layout;
      try {
        const bgl = device.createBindGroupLayout({
          entries: p.bindings.map((b) => ({
            binding: b.binding,
            visibility: GPUShaderStage.COMPUTE,
            buffer: { type: b.type },
          })),
        });
        layout = device.createPipelineLayout({ bindGroupLayouts: [bgl] });
      } catch (e) {
        messages.push(`layout: ${e.message}`);
      }
      const lerr = await device.popErrorScope();
      if (lerr) messages.push(`layout: ${lerr.message}`);
      if (layout) {
        try {
          await device.createComputePipelineAsync({
            label: p.entry,
            layout,
            compute: { module: compiled[p.module], entryPoint: p.entry, constants },
          });
        } catch (e) {
          messages.push(e.message);
        }
      }
      out.pipelines.push({
        module: p.module,
        entry: p.entry,
        constants: Object.keys(constants).join(","),
        messages,
      });
    }
  }
  const c = await compile(control);
  out.control = c.messages;
  return out;
}

(async () => {
  const server = http.createServer((req, res) => {
    res.writeHead(200, { "content-type": "text/html" });
    res.end("<!doctype html><title>tint</title>");
  });
  await new Promise((ok) => server.listen(0, "127.0.0.1", ok));
  const url = `http://127.0.0.1:${server.address().port}/`;
  const browser = await launch(modulesDir, chromium);
  let report;
  try {
    const page = await browser.newPage();
    await page.goto(url);
    report = await page.evaluate(check, modules, manifest.pipelines, control);
  } finally {
    await browser.close();
    server.close();
  }
  console.log(JSON.stringify(report, null, 1));
  const bad =
    !!report.fatal ||
    report.modules.some((m) => m.messages.length) ||
    report.pipelines.some((p) => p.messages.length) ||
    !(report.control || []).some((m) => m.includes("error"));
  process.exit(bad ? 1 : 0);
})().catch((e) => {
  console.error(e);
  process.exit(2);
});
