#!/usr/bin/env python3
"""Fits the Franka hand's collision polytopes to the upstream collision meshes (run from this
directory; needs $GIRTH_SHARED, default ../../../shared). Prints the support planes that
make_meshes.py writes as franka_hand_body.stl and franka_finger_body.stl.

Each polytope is an outer approximation of the upstream mesh's convex hull H: the intersection of
half-spaces n.x <= h_H(n) (h_H the support function, so H is inside by construction), starting
from the six axis directions and adding, while the polytope's farthest vertex is more than
TARGET from H, the plane facing that vertex (and its mirror in x, the hand being symmetric in
x). The upstream meshes are read, never copied: only the planes (4-decimal normals, offsets
rounded up to 0.01 mm so H stays inside) go into make_meshes.py.

Frames: the hand mesh is in the hand flange frame (as grippers/franka_hand.urdf's `hand` link),
the finger mesh (collision/finger-high-quality.obj) in the left finger's frame. The finger's
polytope is also clipped at y >= FINGER_CLIP, behind the pad box's inner face (y = 0) by more
than girth's 0.5 mm pad slab, so the pad stays the 17.5 x 17.5 mm box.
"""
import itertools
import math
import os
import sys

TARGET = {"hand": 0.004, "finger": 0.0015}
MAX_PLANES = {"hand": 40, "finger": 40}
FINGER_CLIP = 0.0006


def load_obj(fn):
    return [tuple(map(float, l.split()[1:4])) for l in open(fn) if l.startswith("v ")]


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(v):
    n = math.sqrt(dot(v, v))
    return (v[0] / n, v[1] / n, v[2] / n)


def hull_triangles(pts, eps=1e-9):
    """Triangles spanning every supporting plane through three or more of the points."""
    planes = {}
    for i, j, k in itertools.combinations(range(len(pts)), 3):
        nv = cross(sub(pts[j], pts[i]), sub(pts[k], pts[i]))
        if dot(nv, nv) < 1e-24:
            continue
        nv = norm(nv)
        d = dot(nv, pts[i])
        s = [dot(nv, p) - d for p in pts]
        if max(s) <= eps:
            pass
        elif min(s) >= -eps:
            nv, d = (-nv[0], -nv[1], -nv[2]), -d
        else:
            continue
        key = tuple(round(c, 5) for c in nv) + (round(d, 6),)
        planes.setdefault(key, set()).update((i, j, k))
    tris = []
    for idx in planes.values():
        idx = sorted(idx)
        tris += [(pts[idx[0]], pts[a], pts[b]) for a, b in itertools.combinations(idx[1:], 2)]
    return tris


def closest_on_triangle(p, a, b, c):
    """Ericson, Real-Time Collision Detection, 5.1.5."""
    ab, ac, ap = sub(b, a), sub(c, a), sub(p, a)
    d1, d2 = dot(ab, ap), dot(ac, ap)
    if d1 <= 0 and d2 <= 0:
        return a
    bp = sub(p, b)
    d3, d4 = dot(ab, bp), dot(ac, bp)
    if d3 >= 0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        v = d1 / (d1 - d3)
        return tuple(a[i] + v * ab[i] for i in range(3))
    cp = sub(p, c)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    if d6 >= 0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        w = d2 / (d2 - d6)
        return tuple(a[i] + w * ac[i] for i in range(3))
    va = d3 * d6 - d5 * d4
    if va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return tuple(b[i] + w * (c[i] - b[i]) for i in range(3))
    den = 1 / (va + vb + vc)
    v, w = vb * den, vc * den
    return tuple(a[i] + ab[i] * v + ac[i] * w for i in range(3))


def nearest(p, tris, inside):
    """(distance, point) from p to the hull (0 inside)."""
    if inside(p):
        return 0.0, p
    best = None
    for t in tris:
        q = closest_on_triangle(p, *t)
        d = math.dist(p, q)
        if best is None or d < best[0]:
            best = (d, q)
    return best


def det3(m):
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


def vertices(planes, eps=1e-10):
    """Vertices of {x : n.x <= d for every (n, d)} (bounded), by every triple of planes."""
    out = []
    for (n1, d1), (n2, d2), (n3, d3) in itertools.combinations(planes, 3):
        m = [list(n1), list(n2), list(n3)]
        den = det3(m)
        if abs(den) < 1e-9:
            continue
        x = []
        for c in range(3):
            mc = [r[:] for r in m]
            for r, d in enumerate((d1, d2, d3)):
                mc[r][c] = d
            x.append(det3(mc) / den)
        x = tuple(x)
        if all(dot(n, x) - d <= eps for n, d in planes) and not any(math.dist(x, v) < 1e-7 for v in out):
            out.append(x)
    return out


def rounded_plane(pts, n):
    n = tuple(round(c, 4) for c in n)
    h = max(dot(n, v) for v in pts)
    return n, math.ceil(h * 1e5 - 1e-9) / 1e5


def fit(pts, target, max_planes, extra=()):
    tris = hull_triangles(pts)
    centre = tuple(sum(p[i] for p in pts) / len(pts) for i in range(3))
    hplanes = []
    for a, b, c in tris:
        nv = norm(cross(sub(b, a), sub(c, a)))
        if dot(nv, sub(centre, a)) > 0:
            nv = (-nv[0], -nv[1], -nv[2])
        hplanes.append((nv, dot(nv, a)))
    inside = lambda p: all(dot(n, p) - d <= 1e-12 for n, d in hplanes)
    planes = [rounded_plane(pts, d) for d in [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]]
    planes += list(extra)
    while True:
        vs = vertices(planes)
        (d, q), v = max(((nearest(v, tris, inside), v) for v in vs), key=lambda t: t[0][0])
        print(f"# {len(planes)} planes, {len(vs)} vertices, farthest {d * 1e3:.2f} mm from the hull", file=sys.stderr)
        if d <= target or len(planes) >= max_planes:
            return planes, vs, d
        n = norm(sub(v, q))
        for m in {n, (-n[0], n[1], n[2])}:
            planes.append(rounded_plane(pts, m))


def main():
    shared = os.environ.get("GIRTH_SHARED", "../../../shared")
    coll = os.path.join(shared, "grippers-upstream/panda/meshes/panda/collision")
    hand = load_obj(os.path.join(coll, "hand.obj"))
    finger = load_obj(os.path.join(coll, "finger-high-quality.obj"))
    out = {}
    out["hand"], _, _ = fit(hand, TARGET["hand"], MAX_PLANES["hand"])
    out["finger"], _, _ = fit(finger, TARGET["finger"], MAX_PLANES["finger"],
                              extra=[((0.0, -1.0, 0.0), -FINGER_CLIP)])
    for name, planes in out.items():
        print(f"{name.upper()}_PLANES = [")
        for n, d in planes:
            print(f"    (({n[0]:.4f}, {n[1]:.4f}, {n[2]:.4f}), {d:.5f}),")
        print("]")


if __name__ == "__main__":
    main()
