#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Writes the seed corpus of the fuzz targets: tests/fuzz/corpus/{job,mesh}/seed-*.

Deterministic, so rerunning it changes nothing. Job seeds are the shipped example and demo jobs,
the service configuration, and a selection of the bad-job table of tests/test_job.cpp; mesh
seeds are tiny meshes in every format and encoding the readers know, valid and broken.
Files under other names are never touched here: gen-cube.* (written by `bluenoise generate cube`,
the real writers' output) and regression inputs (found by fuzzing, fixed since).
"""
import json
import struct
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent

BASE_JOB = {
    "schema_version": 1,
    "job_id": "job-1",
    "input": {"mesh": "meshes/part.off"},
    "sampling": {"target_samples": 1000},
    "outputs": {"samples": "out/samples.ply"},
}


def job_with(path, value):
    job = json.loads(json.dumps(BASE_JOB))
    node = job
    keys = path.split("/")
    for key in keys[:-1]:
        node = node.setdefault(key, {})
    node[keys[-1]] = value
    return json.dumps(job)


def job_without(path):
    job = json.loads(json.dumps(BASE_JOB))
    node = job
    keys = path.split("/")
    for key in keys[:-1]:
        node = node[key]
    del node[keys[-1]]
    return json.dumps(job)


def compact_with(old, new):
    return json.dumps(BASE_JOB).replace(old, new, 1)


def job_seeds():
    seeds = {}
    for folder in ("config/examples", "config/demo"):
        for path in sorted((ROOT / folder).glob("*.json")):
            seeds[f"{Path(folder).name}-{path.stem}"] = path.read_bytes()
    seeds["service-config"] = (ROOT / "config/service.json").read_bytes()
    full = dict(BASE_JOB)
    full["sampling"] = {"target_samples": 500, "seed": 18446744073709551615, "count": "exact",
                        "features": False, "geodesic": "dijkstra", "subdivision": 3,
                        "alpha": 0.77}
    full["outputs"] = {"samples": "out/a/b.PLY", "ascii": True}
    full["limits"] = {"timeout_s": 1.5}
    seeds["job-all-fields"] = json.dumps(full, indent=1)
    seeds["job-base"] = json.dumps(BASE_JOB)
    seeds["job-subdivision-auto"] = job_with("sampling/subdivision", "auto")
    text = {
        "empty": "",
        "whitespace": " \n\t\r\n ",
        "truncated": json.dumps(BASE_JOB)[:60],
        "top-array": "[" + json.dumps(BASE_JOB) + "]",
        "top-number": "42",
        "top-null": "null",
        "trailing-garbage": json.dumps(BASE_JOB) + " x",
        "comment": "/* job */" + json.dumps(BASE_JOB),
        "nan": compact_with("1000", "NaN"),
        "exponent": compact_with("1000", "1e3"),
        "two-pow-64": compact_with("1000", "18446744073709551616"),
        "huge-double": compact_with("1000", "1e400"),
        "nested-33": "[" * 33 + "]" * 33,
        "nested-objects": '{"a":' * 40 + "1" + "}" * 40,
        "duplicate-top": compact_with('"job_id"', '"job_id": "x", "job_id"'),
        "duplicate-sampling": compact_with('"target_samples"', '"seed": 1, "seed": 2, '
                                           '"target_samples"'),
        "escapes": compact_with("meshes/part.off", "m\\u00e9sh\\/\\t\\ud83d\\ude00.off"),
        "lone-surrogate": compact_with("meshes/part.off", "meshes/\\ud800.off"),
        "control-char-key": compact_with('"input"', '"in\\u0001put"'),
        "config-bad": '{"threads": -1, "job": {"max_json_depth": 1}}',
        "config-timeouts": '{"job": {"default_timeout_s": 100, "max_timeout_s": 10}}',
        "config-instance": '{"instance_id": "..", "log_level": "loud"}',
    }
    seeds.update({f"text-{k}": v for k, v in text.items()})
    seeds["bin-invalid-utf8"] = compact_with("meshes/part.off", "meshes/p\xff\xfe.off").encode(
        "latin-1")
    seeds["bin-overlong-utf8"] = compact_with("meshes/part.off", "meshes/\xc0\xaf.off").encode(
        "latin-1")
    seeds["bin-binary"] = bytes(range(256))
    bad = {
        "schema-2": job_with("schema_version", 2),
        "schema-1.0": job_with("schema_version", 1.0),
        "no-job-id": job_without("job_id"),
        "job-id-number": job_with("job_id", 1),
        "input-string": job_with("input", "meshes/part.off"),
        "mesh-dotdot": job_with("input/mesh", "meshes/../../x.off"),
        "mesh-absolute": job_with("input/mesh", "/etc/passwd"),
        "mesh-empty-component": job_with("input/mesh", "meshes//part.off"),
        "mesh-nul": job_with("input/mesh", "part\u0000.off"),
        "mesh-long": job_with("input/mesh", "a" * 4097),
        "target-0": job_with("sampling/target_samples", 0),
        "target-float": job_with("sampling/target_samples", 1.5),
        "seed-negative": job_with("sampling/seed", -1),
        "count-bad": job_with("sampling/count", "Exact"),
        "subdivision-13": job_with("sampling/subdivision", 13),
        "alpha-low": job_with("sampling/alpha", 0.0009),
        "samples-txt": job_with("outputs/samples", "out/samples.txt"),
        "outputs-mesh": job_with("outputs/mesh", "out/remesh.ply"),
        "mesh-mode-alone": job_with("outputs/mesh_mode", "quality"),
        "limits-unknown": job_with("limits/memory_mb", 100),
        "timeout-0": job_with("limits/timeout_s", 0),
        "unknown-top": job_with("extra", 1),
    }
    seeds.update({f"bad-{k}": v for k, v in bad.items()})
    return seeds


CUBE_V = [(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)]
CUBE_QUADS = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
TET_V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TET_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def off(vertices, faces, keyword="OFF"):
    lines = [keyword, f"{len(vertices)} {len(faces)} 0"] if keyword else [
        f"{len(vertices)} {len(faces)} 0"]
    lines += [" ".join(map(str, v)) for v in vertices]
    lines += [f"{len(f)} " + " ".join(map(str, f)) for f in faces]
    return "\n".join(lines) + "\n"


def obj(vertices, faces):
    lines = ["# seed", "o cube"] + [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    return "\n".join(lines) + "\n"


def ply_ascii(vertices, faces):
    head = ["ply", "format ascii 1.0", "comment seed", f"element vertex {len(vertices)}",
            "property float x", "property float y", "property float z", "property uchar red",
            f"element face {len(faces)}", "property list uchar int vertex_indices",
            "element edge 1", "property int vertex1", "property int vertex2", "end_header"]
    body = [f"{x} {y} {z} 255" for x, y, z in vertices]
    body += [f"{len(f)} " + " ".join(map(str, f)) for f in faces] + ["0 1"]
    return "\n".join(head + body) + "\n"


def ply_binary(vertices, faces, big):
    order = ">" if big else "<"
    name = "binary_big_endian" if big else "binary_little_endian"
    head = (f"ply\nformat {name} 1.0\nelement vertex {len(vertices)}\nproperty double x\n"
            "property double y\nproperty double z\nproperty list uchar float texcoord\n"
            f"element face {len(faces)}\nproperty uchar flags\n"
            "property list uchar uint vertex_indices\nend_header\n").encode()
    body = b""
    for v in vertices:
        body += struct.pack(order + "3dB2f", *v, 2, 0.5, 0.25)
    for f in faces:
        body += struct.pack(order + "BB" + "I" * len(f), 7, len(f), *f)
    return head + body


def triangles(vertices, faces):
    for f in faces:
        for k in range(1, len(f) - 1):
            yield vertices[f[0]], vertices[f[k]], vertices[f[k + 1]]


def stl_ascii(vertices, faces):
    lines = ["solid seed"]
    for tri in triangles(vertices, faces):
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += [f"      vertex {x} {y} {z}" for x, y, z in tri]
        lines += ["    endloop", "  endfacet"]
    return "\n".join(lines + ["endsolid seed"]) + "\n"


def stl_binary(vertices, faces):
    tris = list(triangles(vertices, faces))
    out = b"binary seed".ljust(80, b" ") + struct.pack("<I", len(tris))
    for tri in tris:
        out += struct.pack("<3f", 0, 0, 0)
        for v in tri:
            out += struct.pack("<3f", *v)
        out += b"\0\0"
    return out


def for_extension(ext, text):
    """Pads text with blank lines until fuzz_mesh.cpp's size-based name gets `ext` (for files
    that only the extension can identify)."""
    while len(text) % 4 != [".off", ".obj", ".ply", ".stl"].index(ext):
        text += "\n"
    return text


def mesh_seeds():
    seeds = {
        "cube.off": off(CUBE_V, CUBE_QUADS),
        "cube-nokeyword.off": for_extension(".off", off(CUBE_V, CUBE_QUADS, keyword="")),
        "tet-coff.off": "COFF\n# comment\n4 4 6\n" + "".join(
            f"{x} {y} {z} 255 0 0 255\n" for x, y, z in TET_V) + "".join(
            f"3 {a} {b} {c} 1 2 3\n" for a, b, c in TET_F),
        "cube.obj": obj(CUBE_V, CUBE_QUADS),
        "tet-slashes.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n"
                           "f 1/1/1 3/1/1 2/1/1\nf 1//1 2//1 4//1\nf -4 -1 -2\n"
                           "f 2/1 3/1 4/1 # end\ns off\nusemtl x\n",
        "tet-forward.obj": "f 1 2 3\nf 1 3 4\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n",
        "cube-ascii.ply": ply_ascii(CUBE_V, CUBE_QUADS),
        "cube-le.ply": ply_binary(CUBE_V, CUBE_QUADS, big=False),
        "cube-be.ply": ply_binary(CUBE_V, CUBE_QUADS, big=True),
        "cube-ascii.stl": stl_ascii(CUBE_V, CUBE_QUADS),
        "cube-binary.stl": stl_binary(CUBE_V, CUBE_QUADS),
        "tet-crlf.off": off(TET_V, TET_F).replace("\n", "\r\n"),
        # Broken on purpose: each must be refused with a message.
        "bad-huge-count.off": "OFF\n1000000000 1000000000 0\n0 0 0\n",
        "bad-index.off": "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
        "bad-nan.obj": "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "bad-index0.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
        "bad-huge-element.ply": "ply\nformat binary_little_endian 1.0\nelement vertex "
                                "4294967295\nproperty float x\nproperty float y\n"
                                "property float z\nend_header\n\0\0\0\0",
        "bad-list-length.ply": "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                               "property float y\nproperty float z\nelement face 1\n"
                               "property list uchar int vertex_indices\nend_header\n"
                               "0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n",
        "bad-truncated.stl": stl_binary(TET_V, TET_F)[:-7],
        "bad-facet.stl": "solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                         "endloop\nendfacet\nendsolid\n",
        "bad-degenerate.off": "OFF\n3 1 0\n0 0 0\n0 0 0\n0 0 0\n3 0 1 2\n",
    }
    return seeds


def write(folder, seeds):
    folder.mkdir(parents=True, exist_ok=True)
    for name, content in seeds.items():
        data = content.encode() if isinstance(content, str) else content
        if len(data) >= 20 * 1024:
            sys.exit(f"seed {name} is {len(data)} bytes, over the 20 KB limit")
        (folder / f"seed-{name}").write_bytes(data)


if __name__ == "__main__":
    write(HERE / "corpus" / "job", job_seeds())
    write(HERE / "corpus" / "mesh", mesh_seeds())
