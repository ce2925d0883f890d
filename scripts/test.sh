#!/usr/bin/env bash
# Runs girth's tests. Release mode: the scene and grasp tests ray-cast and simulate, which is
# slow unoptimised. shared/ (real CLUBS calibrations, the upstream Panda URDF) is found through
# GIRTH_SHARED or ../shared. The model tests load ONNX Runtime: scripts/setup-onnxruntime
# installs it (the onnxruntime wheel from PyPI, into .ort/) unless ORT_DYLIB_PATH is set.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/devnull.sh
export GIRTH_SHARED="${GIRTH_SHARED:-$(cd .. && pwd)/shared}"
ORT_DYLIB_PATH="${ORT_DYLIB_PATH:-$(scripts/setup-onnxruntime)}"
export ORT_DYLIB_PATH
empty_dev_null
# The API docs build without a broken or private intra-doc link (rustdoc's own lints).
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --release --quiet
exec cargo test --release "$@"
