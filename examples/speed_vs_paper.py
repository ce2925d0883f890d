"""Side by side in one run: the paper's reference code (StructuresComp/measure-anything,
MeasureAnything/MeasureAnything.py) and girth on the bundled analytic cases (README, "Speed").

    python3 -m venv /tmp/mavenv
    /tmp/mavenv/bin/pip install numpy opencv-python-headless scikit-image scikit-learn scipy
    GIT_LFS_SKIP_SMUDGE=1 git clone --depth 1 https://github.com/StructuresComp/measure-anything /tmp/measure-anything
    cargo build --release --example measure_profile
    /tmp/mavenv/bin/python -W ignore examples/speed_vs_paper.py /tmp/measure-anything [ROUNDS]

Only MeasureAnything/MeasureAnything.py is used (not its checkpoint/, SAM or the ZED SDK). The
paths of the cases and of girth's measure_profile are taken from this file's place in the
repository, so the script runs from any directory.

Each round runs the reference's measuring steps once per case (mask processing, skeleton,
slopes, segments and depth, diameters, volume and length, as its interactive_demo_clubs_3d.py
calls them; SAM and the ZED camera are stubbed out, the mask is given) and then girth's
`measure_profile` example for 50 runs of the same case (`measure` in-process; its median),
alternating so both see the same machine load. Times exclude reading the files; the wall
clock of both, and the CPU time of both (the reference's process, girth's measuring thread). The cylinder
runs the reference with thin_and_long (its rod skeleton) and girth in auto mode (default); the
bottle the reference's symmetry axis and girth with --mode general.
"""
import json
import pathlib
import statistics
import subprocess
import sys
import time
import types

import cv2
import numpy as np

if len(sys.argv) < 2:
    sys.exit("usage: speed_vs_paper.py MEASURE_ANYTHING_DIR [ROUNDS]")
ref_root = sys.argv[1]
rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
ROOT = pathlib.Path(__file__).resolve().parent.parent
PROFILE = ROOT / "target/release/examples/measure_profile"
if not (pathlib.Path(ref_root) / "MeasureAnything/MeasureAnything.py").is_file():
    sys.exit(f"{ref_root}/MeasureAnything/MeasureAnything.py not found: clone "
             "https://github.com/StructuresComp/measure-anything there")
if not PROFILE.is_file():
    sys.exit(f"{PROFILE} not found: run `cargo build --release --example measure_profile`")
sys.path.insert(0, ref_root)
# The reference imports the ZED SDK and ultralytics at module level; neither is used here.
sys.modules["pyzed"] = types.ModuleType("pyzed")
sys.modules["pyzed.sl"] = types.ModuleType("pyzed.sl")
sys.modules["pyzed"].sl = sys.modules["pyzed.sl"]
# With a numpy depth array the reference still compares a status to sl.ERROR_CODE.SUCCESS.
sys.modules["pyzed.sl"].ERROR_CODE = types.SimpleNamespace(SUCCESS=0)
ultra = types.ModuleType("ultralytics")
ultra.SAM = lambda *a, **k: None
sys.modules["ultralytics"] = ultra
sys.modules.setdefault("pudb", types.ModuleType("pudb"))
from MeasureAnything.MeasureAnything import MeasureAnything  # noqa: E402

CASES = [("cylinder", True, "auto"), ("bottle", False, "general")]


def reference_once(case, thin_and_long):
    d = ROOT / "datasets/analytic" / case
    mask = cv2.imread(f"{d}/mask.png", cv2.IMREAD_UNCHANGED) > 0
    depth = cv2.imread(f"{d}/depth.png", cv2.IMREAD_UNCHANGED).astype(np.float64) * 0.001
    k = json.load(open(f"{d}/intrinsics.json"))
    t0, c0 = time.perf_counter(), time.process_time()
    o = MeasureAnything(zed=None, stride=10, thin_and_long=thin_and_long, window=25)
    o.depth = depth
    o.fx, o.fy, o.cx, o.cy = k["fx"], k["fy"], k["cx"], k["cy"]
    o.k1, o.k2, o.p1, o.p2, o.k3 = (k.get("dist") or [0, 0, 0, 0, 0])[:5]
    o.initial_binary_mask = mask
    o.process_mask()
    if thin_and_long:
        o.skeletonize_and_prune()
        o.augment_skeleton()
    else:
        o.build_skeleton_from_symmetry_axis()
    o.calculate_perpendicular_slope()
    seg, dep = o.calculate_line_segment_coordinates_and_depth()
    diam = o.calculate_diameter(seg, dep)
    volume, length = o.calculate_volume_and_length(seg, dep)
    ms = (time.perf_counter() - t0) * 1e3
    cpu = (time.process_time() - c0) * 1e3
    return ms, cpu, float(np.median(diam)), float(length)


def girth_once(case, mode):
    out = subprocess.run(
        [str(PROFILE), str(ROOT / "datasets/analytic" / case), mode, "50"],
        capture_output=True, text=True, check=True).stdout
    # "... total MEDIAN (MIN)  cpu per run CPU"
    return float(out.split("total ")[1].split()[0]), float(out.split("cpu per run ")[1].split()[0])


res = {c: ([], [], [], []) for c, _, _ in CASES}
for r in range(rounds):
    for case, thin, mode in CASES:
        ms, cpu, d, l = reference_once(case, thin)
        g, gcpu = girth_once(case, mode)
        for v, x in zip(res[case], (ms, g, cpu, gcpu)):
            v.append(x)
        print(f"round {r} {case:8} reference {ms:8.1f} ms (CPU {cpu:8.1f}; diameter "
              f"{1e3 * d:.1f} mm, length {1e3 * l:.1f} mm)  girth {g:6.3f} ms (CPU {gcpu:6.3f})  "
              f"ratio {ms / g:6.0f}x (CPU {cpu / gcpu:6.0f}x)", flush=True)
for case, _, _ in CASES:
    ref, g, rc, gc = res[case]
    ratios = [a / b for a, b in zip(ref, g)]
    cratios = [a / b for a, b in zip(rc, gc)]
    print(f"{case:8} reference median {statistics.median(ref):.1f} ms (range {min(ref):.1f}-"
          f"{max(ref):.1f}), girth median {statistics.median(g):.3f} ms (range {min(g):.3f}-"
          f"{max(g):.3f}), ratio per round {min(ratios):.0f}-{max(ratios):.0f}x; CPU time: "
          f"reference median {statistics.median(rc):.1f} ms, girth {statistics.median(gc):.3f} ms, "
          f"ratio per round {min(cratios):.0f}-{max(cratios):.0f}x")
