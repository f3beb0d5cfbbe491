# SPDX-License-Identifier: MIT
"""Renders the generated part of bench/results/paper_eval.md from run_paper_eval.sh's OUTDIR.

The text between the GENERATED markers is replaced; everything else in the file (the written
reading of the results) is kept."""
import json
import os
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_util as U  # noqa: E402

(outdir, md_path, n, runs, started, load_before, load_after, binary, mesh_out, peers_state,
 repo) = sys.argv[1:]
n, runs = int(n), int(runs)
BEGIN, END = "<!-- BEGIN GENERATED (bench/run_paper_eval.sh) -->", "<!-- END GENERATED -->"

times = {}
for line in open(os.path.join(outdir, "times.tsv")):
    p = line.rstrip("\n").split("\t")
    if len(p) == 6:
        count = p[5]
        if count.startswith("{"):  # a report's "samples" object (older times.tsv)
            import ast
            count = ast.literal_eval(count)["count"]
        times.setdefault((p[0], p[1], p[2]), []).append((float(p[4]), int(count)))


def load(name):
    try:
        return json.load(open(os.path.join(outdir, "analysis", name + ".json")))
    except Exception:
        return None


def fmt(x, nd=3):
    return "—" if x is None else ("%.*f" % (nd, x) if isinstance(x, (int, float)) else str(x))


def row(label, a, key, nsets):
    t = times.get(key, [])
    ms = statistics.median([x[0] for x in t]) if t else None
    if a is None:
        return "| %s | — | — | — | — | — | — | — | — | — | %s |" % (label, fmt(ms, 1))
    m = a["runs_mean"]
    q = a["quality"]
    sp = a["spectrum"]["summary"]
    corners = "%.1f / %d" % (m.get("corners_hit", 0), q["corners"]) if q["corners"] else "n/a"
    return "| %s | %d | %.0f | %s | %s | %s | %s | %s @ %s | %s | %s | %s |" % (
        label, len(a["runs"]), m.get("count", 0), fmt(m.get("rho_geodesic")),
        fmt(m.get("coverage")), corners, fmt(m.get("feature_gap_max"), 2),
        fmt(sp["peak_value"]), fmt(sp["peak_frequency"], 2), fmt(sp["low_frequency_energy"]),
        fmt(sp["anisotropy_beyond_cutoff_db"], 1), fmt(ms, 1))


meta = U.machine(repo)
try:
    version = subprocess.run([binary, "--version"], capture_output=True, text=True,
                             timeout=10).stdout.strip()
except Exception:
    version = "unknown"
ref = load("plane_reference")
lines = [BEGIN, "",
         "Measured by one run of `bench/run_paper_eval.sh` started %s (rendered %s): N = %d, "
         "%d sets per sampler and mesh (MeshLab is deterministic: one set)." % (started, meta["date"], n, runs),
         "",
         "- machine: %s, nproc = %s, kernel %s; load average before %s, after %s" % (
             meta["cpu"], meta["nproc"], meta["kernel"], load_before, load_after),
         "- ours: bluenoise %s, git commit `%s`, `--threads 2`; `sample --mesh-out` available: %s" % (
             version, meta["git_commit"], "yes" if mesh_out == "1" else "no"),
         "- peers: %s" % peers_state,
         "",
         "Columns (all from `bluenoise analyze`, the same code for every tool; means over the sets): "
         "ρ = geodesic d_min / hexagonal spacing; coverage = largest geodesic distance from the "
         "surface to a sample / spacing; corners hit = input corners (≥ 3 creases at 30°) with a "
         "sample on them; largest feature gap = longest crease stretch without a sample / spacing; "
         "spectrum columns from the surface DDA averaged over the sets: RAPS peak (value @ "
         "frequency × spacing), low-frequency energy = mean RAPS for f < 0.5 (white noise 1), "
         "anisotropy = mean dB for f ≥ 1.0. Time: ours = report `timings_ms.total` (load to "
         "write, in-process), Open3D = `SamplePointsPoissonDisk` only, MeshLab = wall minus an "
         "empty-script run (bench/peers/README.md); medians.",
         ""]
if ref:
    sp = ref["spectrum"]["summary"]
    lines += ["Reference, maximal Poisson disk on a flat square (ours `--uniform`, %d sets, "
              "%d boundary-free sources): ρ = %s, RAPS peak %s @ %s, low-frequency energy %s, "
              "anisotropy %s dB. These are the “ideal” curves in the plots." % (
                  len(ref["runs"]), ref["spectrum"]["sources"], fmt(ref["runs_mean"].get("rho_euclidean")),
                  fmt(sp["peak_value"]), fmt(sp["peak_frequency"], 2), fmt(sp["low_frequency_energy"]),
                  fmt(sp["anisotropy_beyond_cutoff_db"], 1)), ""]
hdr = ("| sampler | sets | count | ρ geodesic | coverage | corners hit | largest feature gap | "
       "RAPS peak | low-freq. energy | anisotropy f ≥ 1 (dB) | time ms |")
for m, title in (("fandisk", "FANDISK"), ("rocker-arm", "ROCKER ARM"), ("socket", "SOCKET")):
    a = load("ours_%s_classified" % m)
    lines += ["## %s" % title, ""]
    if a and a.get("remesh"):
        r = a["remesh"]
        lines += ["Remesh of seed 1: %d vertices, %d triangles, genus %s (input %s), %d boundary "
                  "loops, %d non-manifold edges." % (r["output"]["vertices"], r["output"]["triangles"],
                                                     r["output"]["genus"], r["input"]["genus"],
                                                     r["output"]["boundary_loops"],
                                                     r["output"]["nonmanifold_edges"]), ""]
    lines += [hdr, "|" + "---|" * 11,
              row("ours, with classification", a, ("ours", m, "classified"), runs),
              row("ours, `--uniform` (without)", load("ours_%s_uniform" % m), ("ours", m, "uniform"), runs),
              row("Open3D 0.16", load("open3d_%s" % m), ("open3d", m, "single"), runs),
              row("MeshLab 2020.09, exact N", load("meshlab_%s" % m), ("meshlab", m, "exact"), 1),
              ""]
    pics = ["[%s](paper/%s/%s.svg)" % (f, m, f) for f in
            ("samples", "samples_uniform", "remesh", "raps", "anisotropy", "pcf", "nn_histogram",
             "samples_open3d", "samples_meshlab", "raps_open3d", "raps_meshlab")
            if os.path.exists(os.path.join(os.path.dirname(md_path), "paper", m, f + ".svg"))]
    lines += ["Pictures: " + ", ".join(pics), ""]
lines += ["Raw data: `%s` (analysis/*.json, sets/, reports/, logs/)." % outdir, "", END]
generated = "\n".join(lines)

text = open(md_path).read() if os.path.exists(md_path) else (
    "# The paper's evaluation, reproduced (Figures 2 and 3) with the peers side by side\n\n"
    + BEGIN + "\n" + END + "\n\n## Reading\n\n(to be written)\n")
if BEGIN in text and END in text:
    a, b = text.index(BEGIN), text.index(END) + len(END)
    text = text[:a] + generated + text[b:]
else:
    text = text + "\n" + generated + "\n"
open(md_path, "w").write(text)
