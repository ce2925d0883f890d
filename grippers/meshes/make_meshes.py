#!/usr/bin/env python3
"""Writes the small collision meshes the bundled gripper URDFs use (run from this directory).

- robotiq_2f85_base.dae: the 2F-85 body as an octagonal prism, 75 mm across the flats' circle,
  61 mm tall, in millimetres (<unit meter="0.001">, Z_UP), placed by a node <translate>.
- wsg50_finger.stl (binary): a WSG 50 finger body, a prism tapering from 25 x 18 mm at the jaw
  to 20 x 10 mm at the tip, 62 mm long, its inner side 2 mm behind the pad's face (y = 0.002).
- franka_hand_body.stl, franka_finger_body.stl (binary, metres): the Franka hand's body and finger
  as convex polytopes, intersections of the support planes below, which fit_franka_hand.py fitted
  to the upstream collision meshes (shared/grippers-upstream/panda/, not copied here): each holds
  the upstream mesh's convex hull and is at most 3.8 mm (body) / 1.4 mm (finger) bigger anywhere.
"""
import math
import struct

# --- Robotiq base (COLLADA, millimetres) ---
r, h = 37.5, 61.0
ring = [(r * math.cos(math.pi / 8 + k * math.pi / 4), r * math.sin(math.pi / 8 + k * math.pi / 4)) for k in range(8)]
verts = [(x, y, 0.0) for x, y in ring] + [(x, y, h) for x, y in ring]
tris = []
for k in range(8):
    a, b = k, (k + 1) % 8
    tris += [(a, b, 8 + b), (a, 8 + b, 8 + a)]
for k in range(1, 7):
    tris += [(0, k + 1, k), (8, 8 + k, 8 + k + 1)]
floats = " ".join(f"{c:g}" for v in verts for c in v)
p = " ".join(str(i) for t in tris for i in t)
dae = f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="millimeter" meter="0.001"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="base" name="base"><mesh>
      <source id="base-pos"><float_array id="base-pos-array" count="{3 * len(verts)}">{floats}</float_array>
        <technique_common><accessor source="#base-pos-array" count="{len(verts)}" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="base-vtx"><input semantic="POSITION" source="#base-pos"/></vertices>
      <triangles count="{len(tris)}"><input semantic="VERTEX" source="#base-vtx" offset="0"/><p>{p}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene"><node id="base-node"><translate>0 0 0</translate><instance_geometry url="#base"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"""
open("robotiq_2f85_base.dae", "w").write(dae)

# --- WSG 50 finger body (binary STL, metres) ---
def box_taper(x0, y0, x1, y1, y_in, length):
    """Prism from a (2 x0) x y0 rectangle at z = 0 to (2 x1) x y1 at z = length, inner side at y_in."""
    lo = [(-x0, y_in, 0), (x0, y_in, 0), (x0, y_in + y0, 0), (-x0, y_in + y0, 0)]
    hi = [(-x1, y_in, length), (x1, y_in, length), (x1, y_in + y1, length), (-x1, y_in + y1, length)]
    v = lo + hi
    quads = [(0, 1, 2, 3), (7, 6, 5, 4), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0)]
    return [(v[a], v[b], v[c]) for q in quads for (a, b, c) in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]

tri = box_taper(0.0125, 0.018, 0.010, 0.010, 0.002, 0.062)
with open("wsg50_finger.stl", "wb") as f:
    f.write(b"girth WSG 50 finger body (binary STL, metres)".ljust(80, b" "))
    f.write(struct.pack("<I", len(tri)))
    for t in tri:
        f.write(struct.pack("<3f", 0, 0, 0))
        for v in t:
            f.write(struct.pack("<3f", *v))
        f.write(b"\0\0")


# --- Franka hand body and finger (binary STL, metres), from fit_franka_hand.py's planes ---
HAND_PLANES = [
    ((1.0000, 0.0000, 0.0000), 0.03162),
    ((-1.0000, 0.0000, 0.0000), 0.03164),
    ((0.0000, 1.0000, 0.0000), 0.10043),
    ((0.0000, -1.0000, 0.0000), 0.10399),
    ((0.0000, 0.0000, 1.0000), 0.06597),
    ((0.0000, 0.0000, -1.0000), 0.02593),
    ((-0.7968, -0.3750, -0.4739), 0.04680),
    ((0.7968, -0.3750, -0.4739), 0.04696),
    ((0.3293, 0.5615, -0.7592), 0.05837),
    ((-0.3293, 0.5615, -0.7592), 0.05859),
    ((0.7529, -0.0508, -0.6562), 0.02313),
    ((-0.7529, -0.0508, -0.6562), 0.02317),
    ((-0.7797, -0.4932, 0.3856), 0.08269),
    ((0.7797, -0.4932, 0.3856), 0.08256),
    ((-0.8713, 0.3662, 0.3268), 0.06891),
    ((0.8713, 0.3662, 0.3268), 0.06932),
    ((-0.0112, 0.1458, -0.9892), 0.01898),
    ((0.0112, 0.1458, -0.9892), 0.01895),
    ((0.9693, 0.0010, 0.2457), 0.03215),
    ((-0.9693, 0.0010, 0.2457), 0.03233),
    ((0.7869, -0.6139, -0.0626), 0.07094),
    ((-0.7869, -0.6139, -0.0626), 0.07068),
    ((0.7267, 0.6831, -0.0727), 0.07950),
    ((-0.7267, 0.6831, -0.0727), 0.07948),
    ((0.9848, -0.1651, -0.0533), 0.03153),
    ((-0.9848, -0.1651, -0.0533), 0.03139),
    ((-0.0116, 0.8880, -0.4596), 0.08055),
    ((0.0116, 0.8880, -0.4596), 0.08054),
    ((-0.1010, -0.7860, 0.6099), 0.11521),
    ((0.1010, -0.7860, 0.6099), 0.11472),
    ((0.9855, 0.1550, 0.0695), 0.03791),
    ((-0.9855, 0.1550, 0.0695), 0.03799),
    ((-0.1571, 0.7987, 0.5808), 0.11468),
    ((0.1571, 0.7987, 0.5808), 0.11535),
]
FINGER_PLANES = [
    ((1.0000, 0.0000, 0.0000), 0.01056),
    ((-1.0000, 0.0000, 0.0000), 0.01062),
    ((0.0000, 1.0000, 0.0000), 0.02644),
    ((0.0000, -1.0000, 0.0000), 0.00021),
    ((0.0000, 0.0000, 1.0000), 0.05402),
    ((0.0000, 0.0000, -1.0000), -0.00001),
    ((0.0000, -1.0000, 0.0000), -0.00060),
    ((0.2733, 0.9059, 0.3233), 0.03225),
    ((-0.2733, 0.9059, 0.3233), 0.03210),
    ((0.8341, -0.0279, 0.5509), 0.03527),
    ((-0.8341, -0.0279, 0.5509), 0.03540),
    ((0.0008, 0.9544, 0.2984), 0.03003),
    ((-0.0008, 0.9544, 0.2984), 0.03001),
    ((0.1327, -0.9889, -0.0664), -0.00098),
    ((-0.1327, -0.9889, -0.0664), -0.00101),
    ((-0.9978, -0.0588, 0.0304), 0.01046),
    ((0.9978, -0.0588, 0.0304), 0.01045),
]


def polytope_triangles(planes, eps=1e-10):
    """Outward triangles of {x : n.x <= d}: each face's vertices in angular order, as a fan."""
    def det3(m):
        return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    dot = lambda a, b: sum(x * y for x, y in zip(a, b))
    verts = []
    for i in range(len(planes)):
        for j in range(i + 1, len(planes)):
            for k in range(j + 1, len(planes)):
                m = [list(planes[t][0]) for t in (i, j, k)]
                den = det3(m)
                if abs(den) < 1e-9:
                    continue
                x = []
                for c in range(3):
                    mc = [r[:] for r in m]
                    for r, t in enumerate((i, j, k)):
                        mc[r][c] = planes[t][1]
                    x.append(det3(mc) / den)
                if all(dot(n, x) - d <= eps for n, d in planes) and not any(math.dist(x, v) < 1e-7 for v in verts):
                    verts.append(tuple(x))
    tris = []
    for n, d in planes:
        on = [v for v in verts if abs(dot(n, v) - d) < 1e-8]
        if len(on) < 3:
            continue
        c = [sum(v[i] for v in on) / len(on) for i in range(3)]
        # an in-plane basis (u, w) with u x w = n
        a = (1.0, 0.0, 0.0) if abs(n[0]) < 0.9 else (0.0, 1.0, 0.0)
        u = [a[1] * n[2] - a[2] * n[1], a[2] * n[0] - a[0] * n[2], a[0] * n[1] - a[1] * n[0]]
        w = [n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0]]
        on.sort(key=lambda v: math.atan2(dot([v[i] - c[i] for i in range(3)], w), dot([v[i] - c[i] for i in range(3)], u)))
        tris += [(on[0], on[t], on[t + 1]) for t in range(1, len(on) - 1)]
    return tris


def write_stl(path, header, tris):
    with open(path, "wb") as f:
        f.write(header.ljust(80, b" "))
        f.write(struct.pack("<I", len(tris)))
        for t in tris:
            f.write(struct.pack("<3f", 0, 0, 0))
            for v in t:
                f.write(struct.pack("<3f", *v))
            f.write(b"\0\0")


write_stl("franka_hand_body.stl", b"girth Franka hand body, flange frame (binary STL, metres)", polytope_triangles(HAND_PLANES))
write_stl("franka_finger_body.stl", b"girth Franka finger body, left finger frame (binary STL, metres)", polytope_triangles(FINGER_PLANES))
