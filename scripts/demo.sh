#!/usr/bin/env bash
# Builds girth (release) and runs the main job on the bundled sample: the Franka hand's ranked,
# collision-checked grasps on a wine bottle in a generated Clubs-style box, then a measurement of
# an analytic bottle. Outputs go to out/ (JSON, PNG overlays, PLY).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
mkdir -p out
bin="${CARGO_TARGET_DIR:-target}/release/girth"   # where cargo build put it
scene=datasets/clubs-style/sample/box_scenes/box_2/realsense_d415
ts=$(ls "$scene/rgb_images" | head -n 1 | cut -c1-10)

echo "== girth gripper info grippers/franka_hand.urdf"
"$bin" gripper info grippers/franka_hand.urdf

echo
echo "== girth grasp --scene $scene --frame $ts --label wine_bottle_7"
# Exit status 1 means "no grasp found", which is an answer, not a failure of the demo.
"$bin" grasp --scene "$scene" --frame "$ts" --gripper grippers/franka_hand.urdf \
  --label wine_bottle_7 --json out/grasps.json --overlay out/grasps.png --ply out/grasps.ply \
  || [ $? -eq 1 ]

echo
echo "== girth measure datasets/analytic/bottle"
a=datasets/analytic/bottle
"$bin" measure --mask "$a/mask.png" --depth "$a/depth.png" --intrinsics "$a/intrinsics.json" \
  --json out/bottle.json --overlay out/bottle.png

echo
echo "wrote out/grasps.json out/grasps.png out/grasps.ply out/bottle.json out/bottle.png"
