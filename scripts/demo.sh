#!/usr/bin/env bash
# Builds girth (release) and runs the main job on the bundled sample: the Franka hand's ranked,
# collision-checked grasps on a spray can in a generated Clubs-style box, each simulated for hold
# (--validate, with a strip of the trial per grasp), then a measurement of an analytic bottle.
# Outputs go to out/ (JSON, PNG overlays, PLY, out/sim/grasp_<rank>.png).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/devnull.sh
empty_dev_null
cargo build --release
mkdir -p out
bin="${CARGO_TARGET_DIR:-target}/release/girth"   # where cargo build put it
scene=datasets/clubs-style/sample/box_scenes/box_3/realsense_d415
ts=$(ls "$scene/rgb_images" | head -n 1 | cut -c1-10)

echo "== girth gripper info grippers/franka_hand.urdf"
"$bin" gripper info grippers/franka_hand.urdf

echo
echo "== girth grasp --scene $scene --frame $ts --label spray_can_3 --validate"
# Every collision-free grasp, ranked by its predicted hold probability; --validate closes the
# hand on each in the hold simulation. Exit status 1 means "no grasp found", which is an
# answer, not a failure of the demo.
"$bin" grasp --scene "$scene" --frame "$ts" --gripper grippers/franka_hand.urdf \
  --label spray_can_3 --validate --sim-video out/sim \
  --json out/grasps.json --overlay out/grasps.png --ply out/grasps.ply \
  || [ $? -eq 1 ]

echo
echo "== girth measure datasets/analytic/bottle"
a=datasets/analytic/bottle
"$bin" measure --mask "$a/mask.png" --depth "$a/depth.png" --intrinsics "$a/intrinsics.json" \
  --json out/bottle.json --overlay out/bottle.png

echo
echo "wrote out/grasps.json out/grasps.png out/grasps.ply out/sim/ out/bottle.json out/bottle.png"
