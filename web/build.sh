#!/usr/bin/env bash
# Builds the JavaScript package web/pkg (an ES module, inbetween_web.js,
# its TypeScript declarations and the wasm) from the crate for
# wasm32-unknown-unknown with wgpu's WebGPU backend, and copies the
# examples the page loads into web/examples. Needs the wasm32 target
# (`rustup target add wasm32-unknown-unknown`) and wasm-bindgen-cli at the
# crate's wasm-bindgen version (`cargo install wasm-bindgen-cli --version
# 0.2.130`). Then: python3 -m http.server -d web
set -euo pipefail
cd "$(dirname "$0")/.."
want=$(sed -n 's/^wasm-bindgen = "=\(.*\)"$/\1/p' web/Cargo.toml)
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ "$have" != "$want" ]; then
  echo "web/build.sh: wasm-bindgen $want is needed (found: ${have:-none}); cargo install wasm-bindgen-cli --version $want" >&2
  exit 1
fi
cargo build --release -p inbetween-web --target wasm32-unknown-unknown
wasm-bindgen --target web --out-dir web/pkg target/wasm32-unknown-unknown/release/inbetween_web.wasm
mkdir -p web/examples
cp examples/crowd.json examples/walk.json web/examples/
echo "web/pkg: $(du -h web/pkg/inbetween_web_bg.wasm | cut -f1) wasm; serve with: python3 -m http.server -d web"
