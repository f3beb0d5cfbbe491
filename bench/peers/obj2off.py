#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Minimal OBJ -> OFF converter (geometry only).

Reads 'v x y z [w]' and 'f a b c ...' lines; face corners may be written as
v, v/vt, v//vn or v/vt/vn, and negative (relative) indices are resolved.
Everything else (vt, vn, o, g, s, usemtl, mtllib, l, p, comments) is ignored.
Polygons are written as polygons (OFF allows n-gons).  Used to feed MeshLab
2020.09, whose OBJ importer aborts on some files (see README.md).
Usage: obj2off.py IN.obj OUT.off"""
import sys


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: obj2off.py IN.obj OUT.off")
    verts, faces = [], []
    with open(sys.argv[1], "r", errors="replace") as f:
        for lineno, line in enumerate(f, 1):
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                if len(parts) < 4:
                    sys.exit("%s:%d: bad vertex line" % (sys.argv[1], lineno))
                verts.append(tuple(float(x) for x in parts[1:4]))
            elif parts[0] == "f":
                idx = []
                for corner in parts[1:]:
                    i = int(corner.split("/")[0])
                    idx.append(i - 1 if i > 0 else len(verts) + i)
                if len(idx) >= 3:
                    faces.append(idx)
    n = len(verts)
    for fi, face in enumerate(faces):
        for i in face:
            if i < 0 or i >= n:
                sys.exit("%s: face %d references vertex %d of %d" % (sys.argv[1], fi, i + 1, n))
    with open(sys.argv[2], "w") as f:
        f.write("OFF\n%d %d 0\n" % (n, len(faces)))
        for v in verts:
            f.write("%.17g %.17g %.17g\n" % v)
        for face in faces:
            f.write("%d %s\n" % (len(face), " ".join(str(i) for i in face)))
    print("obj2off: %d vertices, %d faces -> %s" % (n, len(faces), sys.argv[2]), file=sys.stderr)


if __name__ == "__main__":
    main()
