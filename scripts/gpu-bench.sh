#!/usr/bin/env bash
# GPU benchmark and GPU-vs-CPU checks on a machine with a real GPU, from
# prebuilt binaries (no Rust toolchain needed there).
#
#   scripts/gpu-bench.sh --collect DIR   # here: build, then copy the release binary
#                                        # and the GPU test executables into DIR
#   scripts/gpu-bench.sh DIR [OUT]       # there: run them, results into OUT (default .)
#
# The Vulkan loader and driver are found the usual way (VK_DRIVER_FILES /
# VK_ICD_FILENAMES, ldconfig); WGPU_ADAPTER_NAME picks an adapter by name.
set -euo pipefail

tests=(gpu gpu_kernels gpu_velocity gpu_rotation crowd bake)

if [ "${1:-}" = "--collect" ]; then
  dir=${2:?usage: $0 --collect DIR}
  mkdir -p "$dir"
  cargo build --release
  cargo test --release --no-run 2>&1 | tee "$dir/build.log" >/dev/null
  cp target/release/inbetween "$dir/"
  for t in "${tests[@]}"; do
    exe=$(ls -t target/release/deps/"$t"-* 2>/dev/null | grep -v '\.d$' | head -n 1)
    cp "$exe" "$dir/$t"
  done
  echo "collected into $dir"
  exit 0
fi

bin=${1:?usage: $0 DIR [OUT]}
out=${2:-.}
mkdir -p "$out"
bin=$(cd "$bin" && pwd)
export INBETWEEN_REQUIRE_GPU=1
"$bin/inbetween" info | tee "$out/info.txt"
"$bin/inbetween" bench | tee "$out/bench.txt"
"$bin/inbetween" bench --format json -o "$out/bench.json"
# every GPU workload is a row of bench.json: grid in both mappings, the
# store-only ceiling, queries, tables, crowds (bench and demo sizes,
# resident frames, kernel time, host cost), rotations
"$bin/inbetween" crowd --device gpu | tee "$out/crowd-gpu.txt"
"$bin/inbetween" crowd | tee "$out/crowd.txt"
for t in "${tests[@]}"; do
  "$bin/$t" --test-threads 1 --nocapture 2>&1 | tee "$out/test-$t.txt"
done
