#!/usr/bin/env python3
"""Fits girth's hold model (grasp::score::hold_probability) to hold-test verdicts.

    cargo run --release --example grasp_study -- /tmp/fit --all --csv fit.csv
    python3 scripts/fit_hold.py fit.csv [more.csv ...]

Logistic regression (L2, lambda 0.003 (env LAMBDA) on the weights, not the bias) by gradient descent over the
feature columns of grasp_study's CSV; prints HOLD_WEIGHTS, the calibration table (hold rate per
predicted-probability bin) and the threshold MIN_SCORE: the lowest predicted probability above
which at least 85 % of the fit grasps held (or, when no threshold reaches that, the one with the
best hold rate keeping at least 10 grasps). Fit only on fit seeds (5000-5999), never on the
seeds the figures are reported on.
"""
import csv
import math
import sys

FEATURES = ["width", "cog", "form_closure", "friction", "torque", "pad_overlap",
            "clearance", "tilt", "surface"]


def load(paths):
    rows = []
    for p in paths:
        with open(p) as f:
            for r in csv.DictReader(f):
                rows.append(([float(r[k]) for k in FEATURES], int(r["held"])))
    return rows


def fit(rows, lam=float(__import__("os").environ.get("LAMBDA", "0.003")), steps=20000, lr=0.5):
    n = len(FEATURES)
    w = [0.0] * (n + 1)
    for _ in range(steps):
        g = [0.0] * (n + 1)
        for x, y in rows:
            z = w[0] + sum(a * b for a, b in zip(w[1:], x))
            p = 1.0 / (1.0 + math.exp(-z))
            e = p - y
            g[0] += e
            for i in range(n):
                g[i + 1] += e * x[i]
        m = len(rows)
        w[0] -= lr * g[0] / m
        for i in range(n):
            w[i + 1] -= lr * (g[i + 1] / m + lam * w[i + 1])
    return w


def prob(w, x):
    z = w[0] + sum(a * b for a, b in zip(w[1:], x))
    return 1.0 / (1.0 + math.exp(-z))


def main():
    rows = load(sys.argv[1:])
    held = sum(y for _, y in rows)
    print(f"{len(rows)} grasps, {held} held ({100.0 * held / max(1, len(rows)):.0f} %)")
    w = fit(rows)
    print("pub const HOLD_WEIGHTS: [f64; 10] = [" + ", ".join(f"{v:.3}" for v in w) + "];")
    ps = sorted(((prob(w, x), y) for x, y in rows), reverse=True)
    print("calibration (predicted P(hold) bin: grasps, held, hold rate):")
    for lo in [0.0, 0.2, 0.4, 0.6, 0.8]:
        b = [y for p, y in ps if lo <= p < lo + 0.2 or (lo == 0.8 and p == 1.0)]
        if b:
            print(f"  [{lo:.1f}, {lo + 0.2:.1f}): {len(b):4} {sum(b):4}  {100.0 * sum(b) / len(b):5.1f} %")
    # Thresholds that keep at least 10 fit grasps: the lowest with >= 85 % held, else the best.
    cands = []
    kept = good = 0
    for p, y in ps:
        kept += 1
        good += y
        if kept >= 10:
            cands.append((good / kept, p, kept, good))
    ok = [c for c in cands if c[0] >= 0.85]
    r, p, k, g = min(ok, key=lambda c: c[1]) if ok else max(cands)
    best = (p, k, g)
    print(f"pub const MIN_SCORE: f64 = {best[0]:.3};  // keeps {best[1]} grasps, {best[2]} held")


if __name__ == "__main__":
    main()
