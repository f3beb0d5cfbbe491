#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Write a unit icosphere as OFF: icosahedron, midpoint-subdivided LEVEL times
(default 5 -> 20,480 faces, 10,242 vertices), every vertex projected to the
unit sphere.  Usage: icosphere.py OUT.off [LEVEL]"""
import math
import sys


def icosphere(level):
    t = (1.0 + math.sqrt(5.0)) / 2.0
    verts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
             (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
             (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
             (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
             (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
             (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]

    def unit(p):
        n = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
        return (p[0] / n, p[1] / n, p[2] / n)

    verts = [unit(v) for v in verts]
    for _ in range(level):
        cache = {}

        def mid(a, b):
            key = (a, b) if a < b else (b, a)
            idx = cache.get(key)
            if idx is None:
                pa, pb = verts[a], verts[b]
                verts.append(unit(((pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2)))
                idx = len(verts) - 1
                cache[key] = idx
            return idx

        new_faces = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new_faces
    return verts, faces


def main():
    if len(sys.argv) < 2:
        sys.exit("usage: icosphere.py OUT.off [LEVEL]")
    level = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    verts, faces = icosphere(level)
    with open(sys.argv[1], "w") as f:
        f.write("OFF\n%d %d 0\n" % (len(verts), len(faces)))
        for v in verts:
            f.write("%.9g %.9g %.9g\n" % v)
        for a, b, c in faces:
            f.write("3 %d %d %d\n" % (a, b, c))
    print("icosphere level %d: %d vertices, %d faces -> %s" % (level, len(verts), len(faces), sys.argv[1]),
          file=sys.stderr)


if __name__ == "__main__":
    main()
