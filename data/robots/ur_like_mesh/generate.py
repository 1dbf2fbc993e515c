#!/usr/bin/env python3
"""Writes ur_like_mesh.urdf and meshes/*.obj: the UR-like arm of ../ur_like (same joints, so
the closed-form UR solver applies) with one closed, non-convex triangle mesh per link, so the
bounding convex decomposition is exercised (a single hull of these links sticks out by
1-3 cm) from a fresh clone, without ../shared/data.

Each link mesh is a prism: a rectilinear, non-convex profile polygon in one plane of the
link frame, extruded along the third axis. Run from this folder: python3 generate.py
"""

import os
import re

HERE = os.path.dirname(os.path.abspath(__file__))

# link: (profile axes (u, v), extrusion axis, extrusion range, CCW polygon in (u, v))
LINKS = {
    # A foot and a column (inverted T), profile in x-z.
    "base_link": ("xz", "y", (-0.075, 0.075),
                  [(-0.09, 0.0), (0.09, 0.0), (0.09, 0.02), (0.06, 0.02), (0.06, 0.085),
                   (-0.06, 0.085), (-0.06, 0.02), (-0.09, 0.02)]),
    # Body around the pan axis and a side arm towards the lift joint (y = 0.136).
    "shoulder_link": ("yz", "x", (-0.06, 0.06),
                      [(-0.06, -0.075), (0.06, -0.075), (0.06, -0.045), (0.15, -0.045),
                       (0.15, 0.06), (0.06, 0.06), (0.06, 0.075), (-0.06, 0.075)]),
    # Lift joint block, thin bar, elbow block offset towards the elbow (y = -0.12).
    "upper_arm_link": ("yz", "x", (-0.06, 0.06),
                       [(-0.06, -0.06), (0.06, -0.06), (0.06, 0.06), (0.035, 0.06),
                        (0.035, 0.48), (-0.165, 0.48), (-0.165, 0.37), (-0.035, 0.37),
                        (-0.035, 0.06), (-0.06, 0.06)]),
    # Dumbbell: elbow block, thin bar, wrist block.
    "forearm_link": ("yz", "x", (-0.045, 0.045),
                     [(-0.05, -0.05), (0.05, -0.05), (0.05, 0.05), (0.025, 0.05),
                      (0.025, 0.35), (0.045, 0.35), (0.045, 0.435), (-0.045, 0.435),
                      (-0.045, 0.35), (-0.025, 0.35), (-0.025, 0.05), (-0.05, 0.05)]),
    # L: around the wrist-1 axis, then up around the wrist-2 axis (y = 0.093).
    "wrist_1_link": ("yz", "x", (-0.04, 0.04),
                     [(-0.04, -0.035), (0.135, -0.035), (0.135, 0.1), (0.05, 0.1),
                      (0.05, 0.035), (-0.04, 0.035)]),
    # L: around the wrist-2 axis, then out along the wrist-3 axis (z = 0.095).
    "wrist_2_link": ("yz", "x", (-0.04, 0.04),
                     [(-0.035, -0.04), (0.035, -0.04), (0.035, 0.05), (0.09, 0.05),
                      (0.09, 0.135), (-0.035, 0.135)]),
    # T: stem and flange (tool0 at y = 0.0823).
    "wrist_3_link": ("yz", "x", (-0.04, 0.04),
                     [(-0.04, -0.025), (0.048, -0.025), (0.048, -0.045), (0.083, -0.045),
                      (0.083, 0.045), (0.048, 0.045), (0.048, 0.025), (-0.04, 0.025)]),
}


def cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def inside_triangle(p, a, b, c):
    """Closed test: a point on an edge blocks the ear too (it would touch the diagonal)."""
    if p in (a, b, c):
        return False
    return cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0


def ear_clip(poly):
    """Triangles (index triples, CCW) of a simple CCW polygon."""
    idx = list(range(len(poly)))
    tris = []
    while len(idx) > 3:
        for k in range(len(idx)):
            i, j, l = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            if cross(poly[i], poly[j], poly[l]) <= 0:
                continue  # reflex or collinear corner
            if any(inside_triangle(poly[m], poly[i], poly[j], poly[l])
                   for m in idx if m not in (i, j, l)):
                continue
            tris.append((i, j, l))
            idx.pop(k)
            break
        else:
            raise ValueError("polygon is not simple and counter-clockwise")
    tris.append(tuple(idx))
    areas = [cross(poly[a], poly[b], poly[c]) for a, b, c in tris]
    polygon = sum(cross((0, 0), poly[k - 1], poly[k]) for k in range(len(poly)))
    assert min(areas) > 0 and abs(sum(areas) - polygon) < 1e-12, "bad triangulation"
    return tris


def prism(plane, axis, extent, poly):
    """Vertices (3D) and CCW-outward triangles of the extruded polygon."""
    area = sum(cross((0, 0), poly[k - 1], poly[k]) for k in range(len(poly)))
    assert area > 0, "profile must be counter-clockwise"
    slot = {"x": 0, "y": 1, "z": 2}
    u, v, w = slot[plane[0]], slot[plane[1]], slot[axis]
    # u x v must point along +w, else swap the caps' orientation.
    sign = 1 if (u, v, w) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1
    n = len(poly)
    verts = []
    for h in extent:
        for p in poly:
            x = [0.0, 0.0, 0.0]
            x[u], x[v], x[w] = p[0], p[1], h
            verts.append(x)
    lo = 0 if sign > 0 else n  # cap at the low end of the extrusion faces -w
    hi = n - lo
    tris = []
    for a, b, c in ear_clip(poly):
        tris.append((hi + a, hi + b, hi + c))
        tris.append((lo + a, lo + c, lo + b))
    for k in range(n):
        a, b = k, (k + 1) % n
        tris.append((lo + a, lo + b, hi + b))
        tris.append((lo + a, hi + b, hi + a))
    return verts, tris


def main():
    os.makedirs(os.path.join(HERE, "meshes"), exist_ok=True)
    for name, (plane, axis, extent, poly) in LINKS.items():
        verts, tris = prism(plane, axis, extent, poly)
        with open(os.path.join(HERE, "meshes", name + ".obj"), "w") as out:
            out.write("# KABouM generated test mesh (data/robots/ur_like_mesh/generate.py)\n")
            out.write("o %s\n" % name)
            for x in verts:
                out.write("v %.6f %.6f %.6f\n" % tuple(x))
            for t in tris:
                out.write("f %d %d %d\n" % (t[0] + 1, t[1] + 1, t[2] + 1))
    with open(os.path.join(HERE, "..", "ur_like", "ur_like.urdf")) as f:
        source = f.read()
    joints = source[source.index('  <link name="base"/>'):]
    links = "".join(
        '  <link name="%s">\n    <collision><geometry><mesh filename="meshes/%s.obj"/>'
        "</geometry></collision>\n  </link>\n" % (name, name) for name in LINKS)
    header = (
        '<?xml version="1.0"?>\n'
        "<!-- KABouM test robot, generated by generate.py: the joints of ../ur_like/ur_like.urdf\n"
        "     with one non-convex mesh per link (meshes/*.obj). -->\n"
        '<robot name="ur_like_mesh">\n')
    with open(os.path.join(HERE, "ur_like_mesh.urdf"), "w") as out:
        out.write(header + links + joints)
    assert re.search(r"</robot>\s*$", joints)


if __name__ == "__main__":
    main()
