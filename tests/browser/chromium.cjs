// Headless Chromium with WebGPU on SwiftShader, for tests/browser/*.cjs:
// Debian's chromium driven by puppeteer-core (which downloads no browser),
// without the background connections that a closed network refuses.
"use strict";
const fs = require("node:fs");
const os = require("node:os");
const path = require("node:path");

// The browser at `chromium`, with puppeteer-core from `modulesDir`.
async function launch(modulesDir, chromium, extra = []) {
  const puppeteer = require(path.join(path.resolve(modulesDir), "puppeteer-core"));
  return puppeteer.launch({
    executablePath: chromium,
    headless: true,
    userDataDir: fs.mkdtempSync(path.join(os.tmpdir(), "inbetween-chromium-")),
    args: [
      "--no-sandbox",
      "--disable-background-networking",
      "--disable-component-update",
      "--disable-sync",
      "--no-first-run",
      "--disable-quic",
      "--enable-unsafe-webgpu",
      "--enable-features=Vulkan",
      "--use-vulkan=swiftshader",
      "--use-webgpu-adapter=swiftshader",
      "--use-angle=swiftshader",
      ...extra,
    ],
  });
}

module.exports = { launch };
