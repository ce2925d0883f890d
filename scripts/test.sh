#!/usr/bin/env bash
# Runs girth's tests. Release mode: the scene and grasp tests ray-cast and simulate, which is
# slow unoptimised. shared/ (real CLUBS calibrations, the upstream Panda URDF) is found through
# GIRTH_SHARED or ../shared. The model tests load ONNX Runtime: scripts/setup-onnxruntime
# installs it (the onnxruntime wheel from PyPI, into .ort/) unless ORT_DYLIB_PATH is set.
set -euo pipefail
cd "$(dirname "$0")/.."
# Do not reuse cargo's cached rustc probe (target/.rustc_info.json): on this toolchain (cargo
# 1.95) a fresh target's cache was written with a failed probe during the lint step, and every
# later cargo command in that clone then failed with "failed to run rustc to learn about
# target-specific information". Probing anew costs milliseconds.
export CARGO_CACHE_RUSTC_INFO=0
export GIRTH_SHARED="${GIRTH_SHARED:-$(cd .. && pwd)/shared}"
ORT_DYLIB_PATH="${ORT_DYLIB_PATH:-$(scripts/setup-onnxruntime)}"
export ORT_DYLIB_PATH
exec cargo test --release "$@"
