#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Regenerates bench/results/subdivision_curve.md (and its raw data subdivision_curve.csv): the
# quality-vs-cost curve behind `subdivision = auto` (kAutoEdgeFraction in
# core/include/bluenoise/pipeline.h). Environment as in bench/bench_common.sh, plus
#   CURVE_N          target sample count          (default 1000)
#   CURVE_RUNS       seeds per point (0, 1, ...)   (default 3)
#   CURVE_FRACTIONS  h_sub / R_min values          (default 0.35,0.5,0.7,1.0,1.4,2.0)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bench_common.sh"
curve_bin="$bench_build/bench/bluenoise-subdivision-curve"
[[ -x "$curve_bin" ]] || { bench_say "missing $curve_bin (build target bluenoise-subdivision-curve)"; exit 66; }
n="${CURVE_N:-1000}"
runs="${CURVE_RUNS:-3}"
fractions="${CURVE_FRACTIONS:-0.35,0.5,0.7,1.0,1.4,2.0}"
csv="$BN_RESULTS/subdivision_curve.csv"
load_before="$(bench_loadavg)"
"$curve_bin" "$BN_MESHES" "$n" "$runs" "$fractions" > "$csv.tmp"
mv "$csv.tmp" "$csv"
commit="$(git -C "$bench_repo" rev-parse --short HEAD 2>/dev/null || echo unknown)"
python3 - "$csv" "$BN_RESULTS/subdivision_curve.md" "$n" "$runs" "$commit" "$load_before" "$(bench_loadavg)" <<'PY'
import csv, sys, datetime
src, dst, n, runs, commit, load0, load1 = sys.argv[1:]
rows = list(csv.DictReader(open(src)))
cols = [("mesh", "mesh"), ("fraction", "h_sub/R_min"), ("msub_vertices", "M_sub V"),
        ("vertices_per_sample", "V/N"), ("subdivide_ms", "subdivide ms"),
        ("classify_ms", "classify ms"), ("sample_ms", "sample ms"), ("sample_sweeps", "sample sweeps"),
        ("ball_us", "ball µs"), ("dijkstra_us", "Dijkstra µs"), ("fmm_us", "FMM µs"),
        ("count_per_n", "count/N"), ("rho_geodesic", "rho geodesic"),
        ("rho_euclidean", "rho euclidean"), ("radius_ratio_min", "min d/max(R)"),
        ("corners_hit", "corners hit"), ("feature_gap_max", "max crease gap")]
out = ["# Subdivision density: quality vs cost", "",
       f"Command: `bench/run_subdivision_curve.sh` (N = {n}, {runs} seeds; stage times are medians "
       f"over the seeds, in ms and in full Dijkstra sweeps over the same M_sub; rho and count/N "
       f"medians, min d/max(R) the smallest, crease gap the largest, corners hit the fewest, "
       f"from `analyze_samples`). Raw data: `subdivision_curve.csv`. Commit {commit}, "
       f"{datetime.date.today()}; 2 cores shared with other jobs (load average {load0} before, "
       f"{load1} after), so times are noisy.", "",
       "h_sub = fraction * R_min for `subdivision = auto`; memory grows with M_sub V (about 420 "
       "bytes per M_sub vertex at peak, bench/results/scaling.md). ball / Dijkstra / FMM µs: mean "
       "time of one conflict region of radius 2 R_min (the surface ball the chord test uses, and "
       "the two geodesic searches).", "",
       "| " + " | ".join(h for _, h in cols) + " |", "|" + "---|" * len(cols)]
for r in rows:
    cells = []
    for k, _ in cols:
        if k == "corners_hit":
            cells.append(f"{r['corners_hit']}/{r['corners']}")
        else:
            cells.append(r[k])
    out.append("| " + " | ".join(cells) + " |")
out += ["", "How the default fraction was chosen from this curve: docs/sampling.md."]
open(dst, "w").write("\n".join(out) + "\n")
PY
bench_say "wrote $csv and $BN_RESULTS/subdivision_curve.md"
