#!/usr/bin/env python3
"""Writes ../arch.obj: a wheel-arch shell in a normalised frame.

Frame: origin at the wheel centre, x forward, y left, z up (vehicle frame).
Radial lengths (x, z) are in units of the arch's inner radius, y in units
of the arch's half-width, so `sim/src/assets.rs` scales x, z by the inner
radius and y by the half-width.  Parts (all closed solids, CCW faces seen
from outside, outward normals):
  * the shell: a cylindrical sector about the wheel axis, inner radius 1,
    thickness 0.04, from 35 deg above the front horizontal over the top to
    170 deg (rear), spanning y in [-1, 1];
  * the inboard wall (wheel-house liner, at y < -1): an annular sector
    r in [0.7, 1.04] over the same angles, 0.03 thick.
Open below, so the camera inside the arch at the front-top of the tire sees
the tire front and the road ahead; the lip and the wall cast the shadow
edges of a low sun.  Rerun with `python3 assets/src/make_arch.py`.
"""
import math
import os

FRONT_DEG, REAR_DEG = 35.0, 170.0
SEGMENTS = 54
SHELL_T = 0.04
WALL_R_IN, WALL_T = 0.7, 0.03

verts, norms, faces = [], [], []


def v(p):
    verts.append(p)
    return len(verts)


def n(d):
    l = math.sqrt(sum(c * c for c in d))
    norms.append(tuple(c / l for c in d))
    return len(norms)


def quad(ps, ns):
    """ps, ns: 4 points and 4 normals; wound so the face normal agrees with ns."""
    a, b, c = ps[0], ps[1], ps[2]
    e1 = [b[i] - a[i] for i in range(3)]
    e2 = [c[i] - a[i] for i in range(3)]
    cr = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
    avg = [sum(nn[i] for nn in ns) for i in range(3)]
    order = [0, 1, 2, 3] if sum(cr[i] * avg[i] for i in range(3)) > 0 else [3, 2, 1, 0]
    vi = [v(ps[k]) for k in order]
    ni = [n(ns[k]) for k in order]
    faces.append((vi[0], ni[0], vi[1], ni[1], vi[2], ni[2]))
    faces.append((vi[0], ni[0], vi[2], ni[2], vi[3], ni[3]))


def pt(r, th, y):
    return (r * math.cos(th), y, r * math.sin(th))


def radial(th, sign):
    return (sign * math.cos(th), 0.0, sign * math.sin(th))


def tangent(th, sign):
    return (-sign * math.sin(th), 0.0, sign * math.cos(th))


def sector(r0, r1, y0, y1):
    ths = [math.radians(FRONT_DEG + (REAR_DEG - FRONT_DEG) * i / SEGMENTS) for i in range(SEGMENTS + 1)]
    for a, b in zip(ths, ths[1:]):
        # inner (towards the axis) and outer curved faces, smooth normals
        quad([pt(r0, a, y0), pt(r0, b, y0), pt(r0, b, y1), pt(r0, a, y1)],
             [radial(a, -1), radial(b, -1), radial(b, -1), radial(a, -1)])
        quad([pt(r1, a, y0), pt(r1, b, y0), pt(r1, b, y1), pt(r1, a, y1)],
             [radial(a, 1), radial(b, 1), radial(b, 1), radial(a, 1)])
        # flat faces at y0 and y1
        for y, s in ((y0, -1.0), (y1, 1.0)):
            quad([pt(r0, a, y), pt(r1, a, y), pt(r1, b, y), pt(r0, b, y)], [(0.0, s, 0.0)] * 4)
    # end caps
    for th, s in ((ths[0], -1), (ths[-1], 1)):
        quad([pt(r0, th, y0), pt(r1, th, y0), pt(r1, th, y1), pt(r0, th, y1)], [tangent(th, s)] * 4)


sector(1.0, 1.0 + SHELL_T, -1.0, 1.0)
sector(WALL_R_IN, 1.0 + SHELL_T, -1.0 - WALL_T, -1.0)

out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "arch.obj")
with open(out, "w") as f:
    f.write("# tireeye wheel-arch shell, normalised frame (see assets/src/make_arch.py)\n")
    f.write("# x, z in units of the arch inner radius, y in units of its half-width\n")
    f.write("o arch\n")
    for p in verts:
        f.write("v %.6f %.6f %.6f\n" % p)
    for d in norms:
        f.write("vn %.6f %.6f %.6f\n" % d)
    for fa in faces:
        f.write("f %d//%d %d//%d %d//%d\n" % fa)
print(out, len(verts), "vertices", len(faces), "triangles")
