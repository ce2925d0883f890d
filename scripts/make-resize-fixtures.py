#!/usr/bin/env python3
"""Writes the reference resizes of girth's `segment::resize` tests into tests/models/resize/:
a 37x23 RGB source (seeded noise over a colour ramp), Pillow's BILINEAR resize and OpenCV's
INTER_LINEAR resize of it to a few sizes (shrinking, enlarging, one axis and both).

    .venv/bin/pip install pillow opencv-python-headless numpy
    .venv/bin/python scripts/make-resize-fixtures.py
"""
import os

import cv2
import numpy as np
from PIL import Image

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "models", "resize")
os.makedirs(OUT, exist_ok=True)
rng = np.random.default_rng(7)
y, x = np.mgrid[0:23, 0:37]
ramp = np.stack([x * 6, y * 10, (x + y) * 4], axis=-1).astype(np.float64)
src = np.clip(ramp + rng.integers(-40, 41, size=ramp.shape), 0, 255).astype(np.uint8)
Image.fromarray(src).save(os.path.join(OUT, "source.png"))
for w, h in [(16, 10), (50, 31), (37, 12), (101, 23), (7, 40)]:
    Image.fromarray(src).resize((w, h), resample=Image.Resampling.BILINEAR).save(
        os.path.join(OUT, f"pil_{w}x{h}.png"))
    Image.fromarray(cv2.resize(src, (w, h), interpolation=cv2.INTER_LINEAR)).save(
        os.path.join(OUT, f"cv_{w}x{h}.png"))
print("wrote", OUT)
