#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Time and peak RSS of `bluenoise sample` against the size of M_sub.
#  1. armadillo.obj at several N with default (auto) subdivision, SCALING_RUNS (3) runs each:
#     median per stage, peak RSS, and the cost per 1k M_sub vertices (to judge linearity).
#  2. the "1M-face input" case: armadillo refined x16 faces with bluenoise-refine (K = 2 uniform
#     1-to-4 splits: 86,482 -> 1,383,712 faces), sampled at N = 100,000 (default options), and,
#     for reference, the same input with --subdivision 0 (M_sub = the input). Target: <= 1 GiB.
#
#  3. input faces: armadillo x1, x4 (K = 1) and x16 (K = 2) at N = SCALING_FACES_N (20000),
#     SCALING_RUNS runs each (part 2 must have made x16; x4 is refined here).
# Every series gets least-squares log-log slopes of time and peak RSS (1.00 = linear).
#
#   bench/run_scaling.sh [OUTDIR]            (default /tmp/bluenoise-bench/scaling)
#
# Environment: see bench_common.sh; SCALING_NS ("300 1000 3000 10000 20000 30000"),
# SCALING_RUNS (3), SCALING_BIG_N (100000), SCALING_BIG_RUNS (1), SCALING_BIG_K (2),
# SCALING_SKIP_BIG (set to 1 to skip parts 2 and 3), SCALING_FACES_N (20000).
# Writes OUTDIR/runs.tsv, OUTDIR/{logs,reports,points}/, the refined meshes OUTDIR/armadillo_x*.ply
# (scratch), and bench/results/scaling.{md,json,csv} (small, committed).
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"

outdir="${1:-/tmp/bluenoise-bench/scaling}"
read -r -a ns <<<"${SCALING_NS:-300 1000 3000 10000 20000 30000}"
runs="${SCALING_RUNS:-3}"
big_n="${SCALING_BIG_N:-100000}"
big_runs="${SCALING_BIG_RUNS:-1}"
big_k="${SCALING_BIG_K:-2}"
bench_require_bin
mkdir -p "$outdir/logs" "$outdir/reports" "$outdir/points" "$BN_RESULTS"
outdir="$(cd "$outdir" && pwd)"
tsv="$outdir/runs.tsv"
: >"$tsv"
arm="$BN_MESHES/armadillo.obj"

# sample_runs CASE KEY INPUT N: `runs` timed runs of bluenoise sample (default options).
sample_runs() {
  local c="$1" key="$2" input="$3" n="$4" i
  for ((i = 1; i <= runs; i++)); do
    bench_say "$c run $i"
    bench_run "$tsv" "$c" "$i" "$outdir/logs/${key}_$i.log" "$outdir/reports/${key}_$i.json" -- \
      "$BN_BIN" sample "$input" -n "$n" -o "$outdir/points/$key.ply" --threads "$BN_THREADS" \
      --report "$outdir/reports/${key}_$i.json"
  done
}

load_before="$(bench_loadavg)"
started="$(date -Iseconds)"
for n in "${ns[@]}"; do
  sample_runs "armadillo N=$n" "armadillo_$n" "$arm" "$n"
done
load_mid="$(bench_loadavg)"

refined="$outdir/armadillo_x$((4 ** big_k)).ply"
refine_json="$outdir/refine.json"
: >"$refine_json"
if [[ "${SCALING_SKIP_BIG:-0}" != 1 ]]; then
  if [[ -x "$BN_REFINE" ]]; then
    bench_say "refining armadillo (K=$big_k) -> $refined"
    bench_run "$tsv" "refine K=$big_k" 1 "$outdir/logs/refine.log" "" -- "$BN_REFINE" "$arm" "$refined" "$big_k"
    grep -E '^\{' "$outdir/logs/refine.log" | tail -1 >"$refine_json" || true
  else
    bench_say "refine tool not found at $BN_REFINE (ninja -C $bench_build bluenoise-refine): big case skipped"
    printf '%s\t1\t66\t0\t\t\t\t%s\n' "refine K=$big_k" "missing $BN_REFINE" >>"$tsv"
  fi
  if [[ -f "$refined" ]]; then
    for ((i = 1; i <= big_runs; i++)); do
      c="armadillo x$((4 ** big_k)) N=$big_n"
      bench_say "$c run $i"
      bench_run "$tsv" "$c" "$i" "$outdir/logs/big_$i.log" "$outdir/reports/big_$i.json" -- \
        "$BN_BIN" sample "$refined" -n "$big_n" -o "$outdir/points/big.ply" --threads "$BN_THREADS" \
        --report "$outdir/reports/big_$i.json"
      c="armadillo x$((4 ** big_k)) N=$big_n --subdivision 0"
      bench_say "$c run $i"
      bench_run "$tsv" "$c" "$i" "$outdir/logs/big_sub0_$i.log" "$outdir/reports/big_sub0_$i.json" -- \
        "$BN_BIN" sample "$refined" -n "$big_n" -o "$outdir/points/big_sub0.ply" --threads "$BN_THREADS" \
        --subdivision 0 --report "$outdir/reports/big_sub0_$i.json"
    done
  fi
  faces_n="${SCALING_FACES_N:-20000}"
  x4="$outdir/armadillo_x4.ply"
  if [[ -x "$BN_REFINE" ]]; then
    bench_run "$tsv" "refine K=1" 1 "$outdir/logs/refine1.log" "" -- "$BN_REFINE" "$arm" "$x4" 1
  fi
  for input in "$arm" "$x4" "$refined"; do
    [[ -f "$input" ]] || continue
    tag="$(basename "${input%.*}")"
    sample_runs "faces $tag N=$faces_n" "faces_$tag" "$input" "$faces_n"
  done
fi
load_after="$(bench_loadavg)"

BENCH_DIR="$bench_here" python3 - "$tsv" "$outdir" "$BN_RESULTS/scaling.md" "$bench_repo" "$started" \
  "$load_before" "$load_mid" "$load_after" "$BN_BIN" "$BN_THREADS" "$runs" "$big_runs" "$refine_json" \
  "$BN_REFINE" "$arm" "$refined" "$big_k" "$big_n" <<'PY'
import json, os, sys
sys.path.insert(0, os.environ["BENCH_DIR"])
import bench_util as U
(tsv, outdir, md_path, repo, started, lb, lm, la, binary, threads, runs, big_runs, refine_json,
 refine_bin, arm, refined, big_k, big_n) = sys.argv[1:]
allruns = U.read_runs(tsv)
cases = []
for r in allruns:
    if r["case"] not in cases:
        cases.append(r["case"])
meta = U.machine(repo)
meta.update({"started": started, "loadavg_before": lb, "loadavg_after_part1": lm, "loadavg_after": la,
             "binary": binary, "threads": int(threads)})
refine = None
try:
    refine = json.loads(open(refine_json).read().strip() or "null")
except ValueError:
    pass
res = {"meta": meta, "refine": refine, "cases": {}}
for c in cases:
    if c.startswith("refine"):
        rr = [r for r in allruns if r["case"] == c]
        res["refine_run"] = {"rc": rr[-1]["rc"], "wall_ms": rr[-1]["wall_ms"],
                             "maxrss_kb": rr[-1]["maxrss_kb"], "error": rr[-1].get("error")}
        continue
    res["cases"][c] = U.summarize([r for r in allruns if r["case"] == c])
    res["cases"][c].pop("parameters", None)

import math
def slope(points):
    """Least-squares slope of log(y) against log(x); None with fewer than 2 usable points."""
    pts = [(math.log(x), math.log(y)) for x, y in points if x and y and x > 0 and y > 0]
    if len(pts) < 2:
        return None
    mx_ = sum(p[0] for p in pts) / len(pts)
    my_ = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx_) ** 2 for p in pts)
    return sum((p[0] - mx_) * (p[1] - my_) for p in pts) / sxx if sxx > 0 else None
def series_slopes(items, xkey):
    ok = [s for _, s in items if s.get("runs_ok")]
    xs = {"m_sub_vertices": lambda s: s["m_sub_vertices"], "input_triangles": lambda s: s["input_triangles"],
          "n": lambda s: s["count"]["median"]}[xkey]
    out = {"x": xkey, "points": len(ok)}
    for k in ("subdivide", "classify", "sample", "total"):
        out[k + "_ms"] = slope([(xs(s), s["stages_ms"][k]["median"]) for s in ok])
    out["peak_rss"] = slope([(xs(s), s["peak_rss_bytes"]["max"]) for s in ok])
    return out
series1 = [(c, s) for c, s in res["cases"].items() if c.startswith("armadillo N=")]
series3 = [(c, s) for c, s in res["cases"].items() if c.startswith("faces ")]
res["slopes"] = {"armadillo_vs_m_sub_vertices": series_slopes(series1, "m_sub_vertices"),
                 "armadillo_vs_samples": series_slopes(series1, "n"),
                 "faces_vs_input_triangles": series_slopes(series3, "input_triangles")}
U.dump(os.path.join(outdir, "scaling.json"), res)
U.dump(os.path.join(os.path.dirname(md_path), "scaling.json"), res)
import csv
with open(os.path.join(os.path.dirname(md_path), "scaling.csv"), "w", newline="") as fcsv:
    w = csv.writer(fcsv)
    w.writerow(["case", "runs_ok", "input_triangles", "m_sub_vertices", "samples"] +
               [k + "_ms" for k in U.STAGES] + ["wall_ms", "peak_rss_bytes", "time_maxrss_bytes"])
    for c, s in res["cases"].items():
        if not s.get("runs_ok"):
            w.writerow([c, 0])
            continue
        w.writerow([c, s["runs_ok"], s["input_triangles"], s["m_sub_vertices"], s["count"]["median"]] +
                   ["%.3f" % s["stages_ms"][k]["median"] for k in U.STAGES] +
                   ["%.3f" % s["wall_ms"]["median"], s["peak_rss_bytes"]["max"], s["time_maxrss_bytes"]["max"]])

GiB = 1 << 30
def row_abs(c, s):
    if not s.get("runs_ok"):
        return [c, "FAILED: " + "; ".join(x["error"] for x in s["failures"])[:200]] + ["—"] * 11
    st = s["stages_ms"]
    med = lambda k: st[k]["median"]
    cnt = s["count"]
    return [c, s["input_triangles"], s["m_sub_vertices"],
            "%d" % cnt["median"] if cnt["min"] == cnt["max"] else "%d–%d" % (cnt["min"], cnt["max"]),
            "%d/%d" % (s["runs_ok"], s["runs"]),
            U.f(med("load") + med("repair")), U.f(med("subdivide")), U.f(med("classify")),
            U.f(med("sample")), U.f(med("total")), U.f(s["wall_ms"]["median"]),
            U.mib(s["peak_rss_bytes"]["max"]), U.mib(s["time_maxrss_bytes"]["max"])]
def row_rel(c, s):
    if not s.get("runs_ok"):
        return [c] + ["—"] * 7
    st = s["stages_ms"]
    kv = s["m_sub_vertices"] / 1000.0
    per = lambda k: "%.2f" % (st[k]["median"] / kv)
    return [c, s["m_sub_vertices"], per("subdivide"), per("classify"), per("sample"), per("total"),
            "%.0f" % (s["peak_rss_bytes"]["max"] / s["m_sub_vertices"]),
            "%.0f" % (s["count"]["median"] and s["m_sub_vertices"] / s["count"]["median"])]
hdr_abs = ["case", "input F", "M_sub V", "samples", "runs ok", "load+repair", "subdivide", "classify",
           "sample", "total (report)", "process wall", "peak RSS MiB (report)", "max RSS MiB (time)"]
hdr_rel = ["case", "M_sub V", "subdivide ms/1k V", "classify ms/1k V", "sample ms/1k V",
           "total ms/1k V", "RSS bytes / M_sub V", "M_sub V / sample"]
part1 = series1
part3 = series3
part2 = [(c, s) for c, s in res["cases"].items() if c not in dict(part1) and c not in dict(part3)]

lines = ["# Scaling of `bluenoise sample` with the size of M_sub", "",
         "Generated by `bench/run_scaling.sh` on %s." % meta["date"], "",
         "- machine: %s, nproc = %s, %s RAM, kernel %s; `--threads %s` (the default here)"
         % (meta["cpu"], meta["nproc"], meta["memory"], meta["kernel"], threads),
         "- git commit: `%s`; binary: `%s`" % (meta["git_commit"], binary),
         "- load average (1/5/15 min) before: %s; after part 1: %s; after part 2: %s" % (lb, lm, la),
         "- times are medians in ms (report `timings_ms`; *process wall* by `date +%s%N`); RSS is the "
         "maximum over runs of the report's `peak_rss_bytes` and of `/usr/bin/time -f %M`.",
         "", "## 1. armadillo.obj, default options (auto subdivision), %s runs per N" % runs, "",
         "Command: `%s sample %s -n N -o OUT.ply --threads %s --report REPORT.json`" % (binary, arm, threads),
         "", U.md_table(hdr_abs, [row_abs(c, s) for c, s in part1]), "",
         "Cost per M_sub vertex (median stage time / (M_sub vertices / 1000)); a linear pipeline keeps "
         "these columns constant:", "", U.md_table(hdr_rel, [row_rel(c, s) for c, s in part1 + part2]), ""]
ok1 = [(c, s) for c, s in part1 if s.get("runs_ok")]
if len(ok1) >= 2:
    a, b = ok1[0][1], ok1[-1][1]
    ratio_v = b["m_sub_vertices"] / a["m_sub_vertices"]
    ratio_t = b["stages_ms"]["total"]["median"] / a["stages_ms"]["total"]["median"]
    import math
    lines += ["From the smallest to the largest M_sub (×%.1f vertices) the total time grows ×%.1f "
              "(log-log slope %.2f; 1.00 = linear)." % (ratio_v, ratio_t, math.log(ratio_t) / math.log(ratio_v)), ""]
    tail = [x for x in ok1 if x[1]["m_sub_vertices"] >= 200000]
    if len(tail) >= 2:
        a, b = tail[0][1], tail[-1][1]
        rv = b["m_sub_vertices"] / a["m_sub_vertices"]
        for k in ("subdivide", "classify", "sample", "total"):
            rt = b["stages_ms"][k]["median"] / a["stages_ms"][k]["median"]
            lines.append("- %s: slope %.2f between %d and %d M_sub vertices" %
                         (k, math.log(rt) / math.log(rv), a["m_sub_vertices"], b["m_sub_vertices"]))
        lines.append("")
lines += ["## 2. 1M-face input at N = %s" % big_n, ""]
if refine:
    lines += ["Input: `%s %s %s %s` (K = %s uniform 1-to-4 midpoint splits): %d → %d vertices, "
              "%d → %d faces; subdivide %.0f ms, write %.0f ms." %
              (refine_bin, arm, refined, big_k, big_k, refine["input_vertices"], refine["output_vertices"],
               refine["input_triangles"], refine["output_triangles"], refine["subdivide_ms"], refine["write_ms"]), ""]
elif "refine_run" in res:
    lines += ["Refining failed: %s" % res["refine_run"].get("error"), ""]
if part2:
    lines += ["Commands: `%s sample %s -n N -o OUT.ply --threads %s --report REPORT.json` (default options), "
              "and the same with `--subdivision 0` for reference; %s run(s) each." % (binary, refined, threads, big_runs), "",
              U.md_table(hdr_abs, [row_abs(c, s) for c, s in part2]), ""]
    for c, s in part2:
        if s.get("runs_ok"):
            rss = max(x for x in (s["peak_rss_bytes"]["max"], s["time_maxrss_bytes"]["max"]) if x)
            lines.append("- %s: peak RSS %.2f GiB — %s the 1 GiB target; total %.1f s." %
                         (c, rss / GiB, "within" if rss <= GiB else "**over**", s["stages_ms"]["total"]["median"] / 1e3))
    lines.append("")
else:
    lines += ["Not run.", ""]
lines += ["## 3. Input faces at fixed N", ""]
if part3:
    lines += [U.md_table(hdr_abs, [row_abs(c, s) for c, s in part3]), ""]
else:
    lines += ["Not run.", ""]
fmt = lambda v: "—" if v is None else "%.2f" % v
lines += ["## Log-log slopes (least squares; 1.00 = linear, target ≤ 1.05)", "",
          U.md_table(["series", "x", "points", "subdivide", "classify", "sample", "total", "peak RSS"],
                     [[k, v["x"], v["points"], fmt(v["subdivide_ms"]), fmt(v["classify_ms"]),
                       fmt(v["sample_ms"]), fmt(v["total_ms"]), fmt(v["peak_rss"])]
                      for k, v in res["slopes"].items()]),
          "", "Peak RSS includes the process's fixed ~20 MiB (binary, libraries, thread stacks), "
          "which flattens its slope at small sizes.", ""]
fails = [(c, x) for c, s in res["cases"].items() for x in s["failures"]]
if res.get("refine_run", {}).get("rc"):
    fails.append(("refine", {"run": 1, "error": res["refine_run"]["error"]}))
lines += (["Failures:", ""] + ["- %s run %s: %s" % (c, x["run"], x["error"]) for c, x in fails]
          if fails else ["No run failed."]) + [""]
lines += ["Raw data: `bench/results/scaling.json` and `bench/results/scaling.csv` (per-case "
          "medians, slopes); per-run table `runs.tsv` and reports in `%s`." % outdir, ""]
open(md_path, "w").write("\n".join(lines))
print("\n".join(lines))
PY
