#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Per-stage times of `bluenoise sample`, in ms and in *sweeps*: each stage's median divided by
# the time of one full Dijkstra sweep over the same M_sub (bench/floor_main.cpp, the faster of a
# binary heap and a bucket queue, measured right before the runs of that case). Meshes: SOCKET,
# FANDISK, ROCKER ARM and the unit icosphere (bench/peers/icosphere.py, level 5); N = 1000 and
# 20000; configurations `default` (no extra options) and `paper` (--subdivision 1 --geodesic
# dijkstra). 1 warm-up + STAGE_RUNS timed runs per case; median and min of every stage and of
# the process wall time (date +%s%N around the command). See docs/performance.md.
#
#   bench/run_stage_times.sh [SCRATCH]     (default /tmp/bluenoise-bench/stage_times)
#
# Environment: see bench_common.sh; STAGE_RUNS (5), STAGE_NS ("1000 20000"), STAGE_MESHES
# (space-separated file names in BLUENOISE_MESHES, plus the word icosphere), STAGE_CONFIGS
# ("default paper"), BLUENOISE_FLOOR (the floor program, default build/bench/bluenoise-floor).
# Results (small, committed): bench/results/stage_times.{md,json,csv}. SCRATCH holds the
# per-run logs, reports and point sets.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"

outdir="${1:-/tmp/bluenoise-bench/stage_times}"
runs="${STAGE_RUNS:-5}"
read -r -a ns <<<"${STAGE_NS:-1000 20000}"
read -r -a meshes <<<"${STAGE_MESHES:-socket.off fandisk.obj rocker-arm.obj icosphere}"
read -r -a configs <<<"${STAGE_CONFIGS:-default paper}"
floor_bin="${BLUENOISE_FLOOR:-$bench_build/bench/bluenoise-floor}"
bench_require_bin
[[ -x "$floor_bin" ]] || { bench_say "no floor program at $floor_bin (ninja -C $bench_build bluenoise-floor)"; exit 66; }
mkdir -p "$outdir/logs" "$outdir/reports" "$outdir/points" "$outdir/meshes" "$BN_RESULTS"
outdir="$(cd "$outdir" && pwd)"
tsv="$outdir/runs.tsv"
floors="$outdir/floor.jsonl"
: >"$tsv"
: >"$floors"
python3 "$bench_here/peers/icosphere.py" "$outdir/meshes/icosphere.off" 5 >/dev/null

config_args() {
  case "$1" in
    default) ;;
    paper) echo "--subdivision 1 --geodesic dijkstra" ;;
    *) bench_say "unknown configuration $1"; exit 64 ;;
  esac
}

load_before="$(bench_loadavg)"
started="$(date -Iseconds)"
for m in "${meshes[@]}"; do
  name="${m%.*}"
  in="$BN_MESHES/$m"
  [[ "$m" == icosphere ]] && in="$outdir/meshes/icosphere.off"
  for n in "${ns[@]}"; do
    for cfg in "${configs[@]}"; do
      read -r -a extra <<<"$(config_args "$cfg")"
      case_name="$name/$n/$cfg"
      if [[ ! -f "$in" ]]; then
        printf '%s\t%s\t%s\t%s\t\t\t\t%s\n' "$case_name" 1 66 0 "missing $in" >>"$tsv"
        continue
      fi
      sub=()
      [[ "$cfg" == paper ]] && sub=(--subdivision 1)
      bench_say "$case_name floor"
      if ! "$floor_bin" "$in" -n "$n" "${sub[@]}" --repeat 3 >"$outdir/logs/floor.tmp" 2>"$outdir/logs/floor.err"; then
        bench_say "floor program failed on $case_name: $(tail -1 "$outdir/logs/floor.err")"
      else
        python3 -c 'import json,sys; d=json.loads(open(sys.argv[1]).read()); d["case"]=sys.argv[2]; print(json.dumps(d))' \
          "$outdir/logs/floor.tmp" "$case_name" >>"$floors"
      fi
      for ((i = 0; i <= runs; i++)); do
        run="$i"; ((i == 0)) && run="warmup"
        key="${name}_${n}_${cfg}_$run"
        bench_say "$case_name run $run"
        bench_run "$tsv" "$case_name" "$run" "$outdir/logs/$key.log" "$outdir/reports/$key.json" -- \
          "$BN_BIN" sample "$in" -n "$n" "${extra[@]}" -o "$outdir/points/$name.ply" \
          --threads "$BN_THREADS" --report "$outdir/reports/$key.json"
      done
    done
  done
done
load_after="$(bench_loadavg)"

BENCH_DIR="$bench_here" python3 - "$tsv" "$floors" "$BN_RESULTS" "$bench_repo" "$runs" "$started" \
  "$load_before" "$load_after" "$BN_BIN" "$BN_THREADS" "$floor_bin" "$outdir" <<'PY'
import csv, json, os, sys
sys.path.insert(0, os.environ["BENCH_DIR"])
import bench_util as U
tsv, floors, results, repo, runs, started, lb, la, binary, threads, floor_bin, outdir = sys.argv[1:]
allruns = U.read_runs(tsv)
floor = {}
for line in open(floors):
    if line.strip():
        d = json.loads(line)
        floor[d["case"]] = d
cases = []
for r in allruns:
    if r["case"] not in cases:
        cases.append(r["case"])
meta = U.machine(repo)
meta.update({"started": started, "loadavg_before": lb, "loadavg_after": la, "binary": binary,
             "runs": int(runs), "warmup_runs": 1, "threads": int(threads),
             "command": "%s sample MESH -n N [CONFIG] -o OUT.ply --threads %s --report REPORT.json"
                        % (binary, threads),
             "configs": {"default": "", "paper": "--subdivision 1 --geodesic dijkstra"},
             "floor_command": "%s MESH -n N [--subdivision 1] --repeat 3" % floor_bin,
             "script": "bench/run_stage_times.sh"})
res = {"meta": meta, "cases": {}}
SW = ["subdivide", "classify", "sample"]
csv_rows = []
for c in cases:
    timed = [r for r in allruns if r["case"] == c and r["run"] != "warmup"]
    s = U.summarize(timed)
    s.pop("parameters", None)
    s["floor"] = floor.get(c)
    sweep = s["floor"]["sweep_ms"] if s["floor"] else None
    if s.get("runs_ok") and sweep:
        s["sweeps"] = {k: s["stages_ms"][k]["median"] / sweep for k in SW}
    res["cases"][c] = s
    mesh, n, cfg = c.split("/")
    row = {"mesh": mesh, "n": n, "config": cfg, "runs_ok": s.get("runs_ok", 0), "runs": s["runs"]}
    if s.get("runs_ok"):
        for k in U.STAGES:
            row[k + "_ms"] = "%.3f" % s["stages_ms"][k]["median"]
        row["wall_ms"] = "%.3f" % s["wall_ms"]["median"]
        row["peak_rss_mib"] = "%.1f" % (s["peak_rss_bytes"]["max"] / 2**20)
        row["m_sub_vertices"] = s["m_sub_vertices"]
        row["samples"] = s["count"]["median"]
    if sweep:
        row["sweep_ms"] = "%.3f" % sweep
        row["heap_ms"] = "%.3f" % s["floor"]["heap_ms"]
        row["bucket_ms"] = "%.3f" % s["floor"]["bucket_ms"]
    for k, v in s.get("sweeps", {}).items():
        row[k + "_sweeps"] = "%.2f" % v
    csv_rows.append(row)
U.dump(os.path.join(results, "stage_times.json"), res)
fields = []
for r in csv_rows:
    for k in r:
        if k not in fields:
            fields.append(k)
with open(os.path.join(results, "stage_times.csv"), "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=fields)
    w.writeheader()
    w.writerows(csv_rows)

def mm(d):
    return "—" if not d or d.get("median") is None else "%.1f / %.1f" % (d["median"], d["min"])
hdr = ["mesh", "N", "config", "M_sub V", "samples", "ok"] + U.STAGES[:-1] + \
      ["total", "process wall", "wall − total", "peak RSS MiB", "sweep ms (heap / bucket)",
       "subdivide sw", "classify sw", "sample sw"]
rows = []
for c, s in res["cases"].items():
    mesh, n, cfg = c.split("/")
    if not s.get("runs_ok"):
        rows.append([mesh, n, cfg] + ["FAILED"] + ["—"] * (len(hdr) - 4))
        continue
    st = s["stages_ms"]
    fl = s["floor"]
    sw = s.get("sweeps", {})
    rows.append([mesh, n, cfg, s["m_sub_vertices"],
                 "%d" % s["count"]["median"], "%d/%d" % (s["runs_ok"], s["runs"])] +
                [mm(st[k]) for k in U.STAGES[:-1]] +
                [mm(st["total"]), mm(s["wall_ms"]), "%.1f" % (s["wall_ms"]["median"] - st["total"]["median"]),
                 U.mib(s["peak_rss_bytes"]["max"]),
                 "%.2f (%.2f / %.2f)" % (fl["sweep_ms"], fl["heap_ms"], fl["bucket_ms"]) if fl else "—"] +
                ["%.1f" % sw[k] if k in sw else "—" for k in SW])
fails = [(c, x) for c, s in res["cases"].items() for x in s["failures"]]
lines = [
    "# Stage times of `bluenoise sample`, in ms and in sweeps", "",
    "Generated by `bench/run_stage_times.sh` on %s." % meta["date"], "",
    "- command (per case, %s timed runs after 1 warm-up): `%s`; config `paper` adds "
    "`--subdivision 1 --geodesic dijkstra`" % (runs, meta["command"]),
    "- sweep: `%s`, one full Dijkstra sweep over the same M_sub (median of 3, the faster of a "
    "binary heap and a bucket queue), measured just before the case's runs. *sw* columns are "
    "the stage's median ÷ the sweep." % meta["floor_command"],
    "- machine: %s, nproc = %s, %s RAM, kernel %s" % (meta["cpu"], meta["nproc"], meta["memory"], meta["kernel"]),
    "- git commit: `%s`; binary: `%s`" % (meta["git_commit"], binary),
    "- load average (1/5/15 min) before: %s; after: %s (a shared machine: other engineers' "
    "builds and benchmarks ran at the same time)" % (lb, la),
    "- cells are **median / min** in ms. Stages come from the report's `timings_ms` (in-process, "
    "steady clock); *process wall* is `date +%s%N` around the whole command (start-up, dynamic "
    "loading and exit included). Peak RSS is the report's `peak_rss_bytes` (max over runs).",
    "- `--threads %s`." % threads,
    "", U.md_table(hdr, rows), ""]
if fails:
    lines += ["Failures:", ""] + ["- %s run %s: %s" % (c, x["run"], x["error"]) for c, x in fails] + [""]
else:
    lines += ["No run failed.", ""]
lines += ["Raw data: `bench/results/stage_times.json` (every case: stage medians/min, floor "
          "record, sweeps) and `bench/results/stage_times.csv`; per-run logs and reports in `%s`." % outdir, ""]
open(os.path.join(results, "stage_times.md"), "w").write("\n".join(lines))
print("\n".join(lines))
PY
