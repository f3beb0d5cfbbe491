#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Side-by-side comparison with the peer samplers, all in ONE invocation:
#  1. ours (bluenoise sample) on the icosphere (20,480 faces) and fandisk.obj at N = 20000:
#     approximate (default), --exact and --uniform, COMPARE_RUNS (3) runs each;
#  2. bench/peers/run_peers.sh (Open3D 0.16 and MeshLab 2020.09), re-run now so that the numbers
#     are measured under the same conditions;
#  3. bluenoise-quality MESH POINTS.ply --target N on every point set (when the binary exists).
#
#   bench/run_compare.sh [OUTDIR]            (default /tmp/bluenoise-bench/compare)
#
# Environment: see bench_common.sh; COMPARE_N (20000), COMPARE_RUNS (3),
# PEERS_REPEATS (Open3D repeats, 5; MeshLab uses MESHLAB_REPEATS, 3),
# COMPARE_SKIP_PEERS=1 (skip step 2), COMPARE_SKIP_QUALITY=1 (skip step 3),
# QUALITY_TIMEOUT (s per point set, 1800), QUALITY_ARGS (extra bluenoise-quality options),
# COMPARE_REPORT_ONLY=1 (measure nothing; re-render compare.md from an earlier run's OUTDIR).
# Writes OUTDIR/compare.json, OUTDIR/ours_*.ply, OUTDIR/peers/ (run_peers.sh's output),
# OUTDIR/quality/*.json, OUTDIR/{logs,reports}/ and bench/results/compare.md.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"

outdir="${1:-/tmp/bluenoise-bench/compare}"
n="${COMPARE_N:-20000}"
runs="${COMPARE_RUNS:-3}"
qtimeout="${QUALITY_TIMEOUT:-1800}"
read -r -a qargs <<<"${QUALITY_ARGS:-}"
bench_require_bin
mkdir -p "$outdir/logs" "$outdir/reports" "$outdir/meshes" "$outdir/quality" "$BN_RESULTS"
outdir="$(cd "$outdir" && pwd)"
tsv="$outdir/runs.tsv"
qtsv="$outdir/quality.tsv"
state="$outdir/state.env"   # load averages etc. of the measuring run, for COMPARE_REPORT_ONLY=1

# The icosphere exactly as run_peers.sh makes it (icosphere.py level 5: 10,242 V, 20,480 F).
ico="$outdir/meshes/icosphere.off"
python3 "$bench_here/peers/icosphere.py" "$ico" 5 >"$outdir/logs/icosphere.log" 2>&1 ||
  bench_say "icosphere.py failed (see $outdir/logs/icosphere.log): the icosphere cases will fail"
declare -A mesh_path=([icosphere]="$ico" [fandisk]="$BN_MESHES/fandisk.obj")
mesh_names=(icosphere fandisk)

if [[ "${COMPARE_REPORT_ONLY:-0}" == 1 ]]; then
  # Re-render compare.md from OUTDIR's data without measuring anything.
  [[ -f "$state" ]] || { bench_say "no $state: run without COMPARE_REPORT_ONLY first"; exit 66; }
  source "$state"
else
: >"$tsv"
: >"$qtsv"

# --- 1. ours ---------------------------------------------------------------------------
load_ours_before="$(bench_loadavg)"
started="$(date -Iseconds)"
for m in "${mesh_names[@]}"; do
  for mode in approximate exact uniform; do
    flag=()
    [[ $mode == exact ]] && flag=(--exact)
    [[ $mode == uniform ]] && flag=(--uniform)
    for ((i = 1; i <= runs; i++)); do
      bench_say "ours $mode $m N=$n run $i"
      rep="$outdir/reports/ours_${m}_${mode}_$i.json"
      bench_run "$tsv" "$m/$mode" "$i" "$outdir/logs/ours_${m}_${mode}_$i.log" "$rep" -- \
        "$BN_BIN" sample "${mesh_path[$m]}" -n "$n" -o "$outdir/ours_${m}_${n}_${mode}.ply" "${flag[@]}" \
        --threads "$BN_THREADS" --report "$rep"
    done
  done
done
load_ours_after="$(bench_loadavg)"

# --- 2. peers ----------------------------------------------------------------------------
peers_rc=0
if [[ "${COMPARE_SKIP_PEERS:-0}" != 1 ]]; then
  bench_say "running bench/peers/run_peers.sh $outdir/peers (Open3D, MeshLab; a few minutes)"
  bash "$bench_here/peers/run_peers.sh" "$outdir/peers" "${PEERS_REPEATS:-5}" \
    >"$outdir/logs/run_peers.log" 2>&1 || peers_rc=$?
  ((peers_rc)) && bench_say "run_peers.sh exited $peers_rc (see $outdir/logs/run_peers.log); going on"
  if [[ -f "$outdir/peers/meshes/icosphere.off" ]] && ! cmp -s "$ico" "$outdir/peers/meshes/icosphere.off"; then
    bench_say "WARNING: the peers' icosphere differs from ours"
  fi
else
  bench_say "COMPARE_SKIP_PEERS=1: peers not run"
fi
load_peers_after="$(bench_loadavg)"

# --- 3. quality --------------------------------------------------------------------------
quality_state="not run (COMPARE_SKIP_QUALITY=1)"
if [[ "${COMPARE_SKIP_QUALITY:-0}" != 1 ]]; then
  if [[ -x "$BN_QUALITY" ]]; then
    quality_state="run"
    for m in "${mesh_names[@]}"; do
      sets=("ours approximate:$outdir/ours_${m}_${n}_approximate.ply"
            "ours exact:$outdir/ours_${m}_${n}_exact.ply"
            "ours uniform:$outdir/ours_${m}_${n}_uniform.ply"
            "open3d single:$outdir/peers/open3d_${m}_${n}.ply"
            "meshlab single:$outdir/peers/meshlab_${m}_${n}.ply"
            "meshlab exact:$outdir/peers/meshlab_${m}_${n}_exact.ply")
      for s in "${sets[@]}"; do
        label="${s%%:*}" ply="${s#*:}"
        key="${m}_${label// /_}"
        if [[ ! -f "$ply" ]]; then
          printf '%s\t%s\t%s\t%s\t%s\n' "$m" "$label" 66 0 "missing $ply" >>"$qtsv"
          continue
        fi
        bench_say "quality $m $label"
        rc=0 t0=$(date +%s%N)
        timeout "$qtimeout" "$BN_QUALITY" "${mesh_path[$m]}" "$ply" --target "$n" "${qargs[@]}" \
          >"$outdir/quality/$key.json" 2>"$outdir/logs/quality_$key.log" || rc=$?
        t1=$(date +%s%N)
        ((rc)) && bench_say "quality FAILED ($rc) on $m $label"
        printf '%s\t%s\t%s\t%s\t%s\n' "$m" "$label" "$rc" "$(( (t1 - t0) / 1000000 ))" "$outdir/quality/$key.json" >>"$qtsv"
      done
    done
  else
    quality_state="not run: $BN_QUALITY does not exist (ninja -C $bench_build bluenoise-quality)"
    bench_say "$quality_state"
  fi
fi
load_after="$(bench_loadavg)"
declare -p started load_ours_before load_ours_after load_peers_after load_after peers_rc quality_state >"$state"
fi

BENCH_DIR="$bench_here" python3 - "$tsv" "$qtsv" "$outdir" "$BN_RESULTS/compare.md" "$bench_repo" "$n" "$runs" \
  "$started" "$load_ours_before" "$load_ours_after" "$load_peers_after" "$load_after" "$BN_BIN" \
  "$BN_THREADS" "$peers_rc" "$quality_state" "$BN_QUALITY" "${qargs[*]:-}" <<'PY'
import json, os, subprocess, sys
sys.path.insert(0, os.environ["BENCH_DIR"])
import bench_util as U
(tsv, qtsv, outdir, md_path, repo, n, runs, started, l_ob, l_oa, l_pa, l_a, binary, threads,
 peers_rc, quality_state, qbin, qargs) = sys.argv[1:]
n = int(n)
meta = U.machine(repo)
try:
    meta["bluenoise_version"] = subprocess.run([binary, "--version"], capture_output=True, text=True,
                                               timeout=10).stdout.strip()
except Exception:
    meta["bluenoise_version"] = "unknown"
meta.update({"started": started, "n": n, "runs": int(runs), "threads": int(threads),
             "loadavg": {"before_ours": l_ob, "after_ours": l_oa, "after_peers": l_pa, "after_quality": l_a},
             "peers_exit_code": int(peers_rc), "quality": quality_state, "quality_args": qargs})
penv = {}
try:
    penv = json.load(open(os.path.join(outdir, "peers", "env.json")))
except Exception:
    pass
peers = []
try:
    for line in open(os.path.join(outdir, "peers", "peers.jsonl")):
        if line.strip():
            peers.append(json.loads(line))
except Exception:
    pass
quality = {}
if os.path.exists(qtsv):
    for line in open(qtsv):
        p = line.rstrip("\n").split("\t")
        if len(p) < 5:
            continue
        m, label, rc, ms, path = p[:5]
        q = {"rc": int(rc), "ms": int(ms)}
        if q["rc"] == 0:
            try:
                txt = [l for l in open(path) if l.strip().startswith("{")]
                q.update(json.loads(txt[-1]))
            except Exception as e:
                q["rc"] = -1
                q["error"] = "unreadable output: %s" % e
        else:
            log = os.path.join(outdir, "logs", "quality_%s_%s.log" % (m, label.replace(" ", "_")))
            q["error"] = "timeout" if q["rc"] == 124 else ("exit %d: %s" % (q["rc"], U.log_tail(log) or path))
        quality[(m, label)] = q

allruns = U.read_runs(tsv)
res = {"meta": meta, "peers_env": penv, "meshes": {}}
mesh_names = ["icosphere", "fandisk"]
for m in mesh_names:
    rows = []
    for mode in ("approximate", "exact", "uniform"):
        s = U.summarize([r for r in allruns if r["case"] == "%s/%s" % (m, mode)])
        row = {"tool": "ours", "mode": mode, "source": "report timings_ms.total (in-process: load, repair, "
               "subdivide, classify, sample, write), median of %s" % runs, "summary": s}
        if s.get("runs_ok"):
            row["ms"] = s["stages_ms"]["total"]["median"]
            row["wall_ms"] = s["wall_ms"]["median"]
            row["count"] = s["count"]["median"]
            row["threads"] = int(threads)
            row["peak_rss_bytes"] = s["peak_rss_bytes"]["max"]
        else:
            row["error"] = "; ".join(x["error"] for x in s["failures"]) or "no run"
        rows.append(row)
    for tool, mode in (("open3d", "single"), ("meshlab", "single"), ("meshlab", "exact")):
        rec = next((p for p in peers if p.get("tool") == tool and p.get("mesh") == m and p.get("n") == n
                    and p.get("mode", "single") == mode), None)
        row = {"tool": tool, "mode": mode}
        if rec is None:
            row["error"] = "no measurement (run_peers.sh exit %s)" % peers_rc
        elif "error" in rec:
            row["error"] = rec["error"]
        elif tool == "open3d":
            row.update(ms=rec.get("median_ms"), wall_ms=None, peak_rss_bytes=rec.get("peak_rss_bytes"), count=rec.get("count"), threads=rec.get("threads"),
                       source="in-process steady_clock around SamplePointsPoissonDisk only (mesh load "
                              "excluded), median of %d" % len(rec.get("runs_ms", [])))
        else:
            walls = rec.get("wall_ms") or []
            row.update(ms=rec.get("ms"), wall_ms=U.med(walls), peak_rss_bytes=rec.get("peak_rss_bytes"),
                       count=rec.get("count"), threads=rec.get("threads"),
                       source="wall minus load: median wall of meshlabserver with the filter − median wall "
                              "with an empty script, %d repeats" % len(walls))
        row["peer_record"] = rec
        rows.append(row)
    base = rows[0].get("ms")
    for row in rows:
        row["quality"] = quality.get((m, "%s %s" % (row["tool"], row["mode"])))
        row["ratio"] = row["ms"] / base if base and row.get("ms") else None
    res["meshes"][m] = rows
U.dump(os.path.join(outdir, "compare.json"), res)
# Small, committed: per tool/mode the time, whole-process wall, peak RSS and the ratios of the
# speed targets (ours approximate, default options, against each peer).
summary = {"meta": meta, "command": "bench/run_compare.sh", "rows": []}
for m, rows in res["meshes"].items():
    ours = rows[0]
    for row in rows:
        summary["rows"].append({k: row.get(k) for k in ("tool", "mode", "ms", "wall_ms", "count", "threads",
                                                         "peak_rss_bytes", "error")} | {"mesh": m})
    for row in rows[3:]:
        if ours.get("wall_ms") and row.get("wall_ms"):
            summary.setdefault("whole_process_speedup", {})["%s %s %s" % (m, row["tool"], row["mode"])] = \
                row["wall_ms"] / ours["wall_ms"]
        if ours.get("ms") and row.get("ms"):
            summary.setdefault("sampling_speedup", {})["%s %s %s" % (m, row["tool"], row["mode"])] = \
                row["ms"] / ours["ms"]
U.dump(os.path.join(os.path.dirname(md_path), "compare.json"), summary)

def q(row, key, nd=3):
    qq = row.get("quality")
    if not qq or qq.get("rc"):
        return "—"
    v = qq.get(key)
    return "—" if v is None else ("%.*f" % (nd, v) if isinstance(v, float) else str(v))
label = {("ours", "approximate"): "ours, approximate (default)", ("ours", "exact"): "ours, --exact",
         ("ours", "uniform"): "ours, --uniform", ("open3d", "single"): "Open3D 0.16 SamplePointsPoissonDisk",
         ("meshlab", "single"): "MeshLab 2020.09 Poisson-disk, single pass",
         ("meshlab", "exact"): "MeshLab 2020.09 Poisson-disk, exact N"}
src = {"ours": "[a]", "open3d": "[b]", "meshlab": "[c]"}
hdr = ["tool / mode", "time ms", "process wall ms", "peak RSS MiB", "time ÷ ours-approx", "threads", "count", "count error",
       "ρ Euclidean", "ρ geodesic", "coverage", "corners hit", "largest feature gap",
       "own-radius check"]
lines = ["# Side-by-side: ours vs Open3D and MeshLab (N = %d)" % n, "",
         "Measured by one run of `bench/run_compare.sh` started %s (this file rendered %s); every number "
         "below comes from that run." % (started, meta["date"]), "",
         "- machine: %s, nproc = %s, %s RAM, kernel %s" % (meta["cpu"], meta["nproc"], meta["memory"], meta["kernel"]),
         "- ours: bluenoise %s, git commit `%s`, `--threads %s` (the default here)" % (meta["bluenoise_version"], meta["git_commit"], threads),
         "- peers: %s" % (", ".join("%s %s" % kv for kv in penv.get("packages", {}).items()) or "not run"),
         "- load average (1/5/15 min): before ours %s; after ours %s; after peers %s; after quality %s"
         % (l_ob, l_oa, l_pa, l_a)]
if penv:
    lines.append("- peers' own env.json: load at start %s, at end %s" %
                 (" ".join(penv.get("loadavg_at_start", [])), " ".join(penv.get("loadavg_at_end", []))))
lines += ["- quality: " + (("run: `%s`" % ("%s MESH POINTS.ply --target %d %s" % (qbin, n, qargs)).strip())
                         if quality_state == "run" else quality_state), "",
          "Where the times come from:", "",
          "- **[a] ours**: `timings_ms.total` of the report (in-process steady clock over load, repair, "
          "subdivide, classify, sample and write), median of %s runs; *process wall* is `date +%%s%%N` "
          "around the whole command, median of %s runs." % (runs, runs),
          "- **[b] Open3D**: `open3d_poisson` times `TriangleMesh::SamplePointsPoissonDisk(N)` only "
          "(steady_clock in-process, mesh loading excluded), median of its repeats. No per-run process wall.",
          "- **[c] MeshLab**: meshlabserver logs no per-filter time, so *time* = median wall time of "
          "`meshlabserver` with the Poisson-disk script − median wall time with an empty script (start-up, "
          "plugin loading, mesh I/O), ±10 ms; *process wall* is the median wall with the filter "
          "(see bench/peers/README.md).",
          "- *time ÷ ours-approx* > 1 means slower than ours in its default mode. The single-pass MeshLab "
          "count is ≈1.45 N, so compare at equal N with its exact mode.",
          "- Quality columns come from `bluenoise-quality` on the produced point set, the same code for "
          "every tool: ρ = smallest pairwise distance / hexagonal-packing spacing (Euclidean, and geodesic "
          "on a refined copy of the mesh), coverage = largest geodesic distance from the surface to the "
          "nearest point / spacing (lower is better), corners hit = input corners with a point on them, "
          "largest feature gap = longest stretch of sharp crease without a point / spacing. "
          "On the CAD part judge ρ geodesic, not ρ Euclidean (docs/design.md §7). *Own-radius check* (ours only: "
          "the PLY carries each sample's radius R(s)) = min over pairs of d_geodesic(s, t) / max(R(s), R(t)) "
          "and the number of pairs below 1 − tolerance; ≥ 1 means a valid Poisson-disk set for its own radii. "
          "ρ measures against a uniform spacing, so it is low by design for the adaptive (classified) sets.", ""]
for m in mesh_names:
    rows = res["meshes"][m]
    mp = {"icosphere": "icosphere level 5 (10,242 V, 20,480 F), %s" % os.path.join(outdir, "meshes", "icosphere.off"),
          "fandisk": "fandisk.obj (6,475 V, 12,946 F)"}[m]
    lines += ["## %s" % mp, ""]
    trs = []
    for row in rows:
        name = "%s %s" % (label[(row["tool"], row["mode"])], src[row["tool"]])
        if row.get("error"):
            trs.append([name, "FAILED: %s" % row["error"][:160]] + ["—"] * (len(hdr) - 2))
            continue
        qq = row.get("quality") or {}
        ce = qq.get("count_error") if not qq.get("rc") else None
        if ce is None and row.get("count") is not None:
            ce = (row["count"] - n) / n
        ch, gap = "—", q(row, "feature_gap_max")
        if qq and not qq.get("rc") and qq.get("corners") is not None:
            ch = "%s / %s" % (qq.get("corners_hit"), qq.get("corners")) if qq["corners"] else "n/a (no corners)"
            if qq.get("feature_edges") == 0:
                gap = "n/a (no creases)"
        rr = "n/a (no radii)"
        if qq and not qq.get("rc") and qq.get("radius_ratio_min") is not None:
            rr = "%.3f, %s pairs < %.2f" % (qq["radius_ratio_min"], qq.get("radius_violations"),
                                            1 - (qq.get("radius_tolerance") or 0.0))
        trs.append([name, U.f(row.get("ms")), U.f(row.get("wall_ms")),
                    U.mib(row["peak_rss_bytes"]) if row.get("peak_rss_bytes") else "—",
                    "%.2f" % row["ratio"] if row.get("ratio") else "—", U.f(row.get("threads")),
                    U.f(row.get("count"), 0), "%+.2f%%" % (100 * ce) if ce is not None else "—",
                    q(row, "rho_euclidean"), q(row, "rho_geodesic"), q(row, "coverage"), ch,
                    gap, rr])
    lines += [U.md_table(hdr, trs), ""]
    bad = [(r, r["quality"]) for r in rows if r.get("quality") and r["quality"].get("rc")]
    for r, qq in bad:
        lines.append("- quality of %s %s failed: %s" % (r["tool"], r["mode"], qq.get("error")))
    if bad:
        lines.append("")
lines += ["## Commands", "",
          "```sh",
          "# [a] ours, 3 runs per mode (MODEFLAG: none | --exact | --uniform)",
          "%s sample MESH -n %d -o OUT.ply [MODEFLAG] --threads %s --report REPORT.json" % (binary, n, threads),
          "# [b], [c] the peers (Open3D: open3d_poisson MESH N OUT.ply 5; MeshLab: meshlab_poisson.sh MESH N OUT.ply single|exact 3)",
          "bash %s/bench/peers/run_peers.sh %s/peers" % (repo, outdir),
          "# quality of every point set",
          ("%s MESH POINTS.ply --target %d %s" % (qbin, n, qargs)).strip(),
          "# all of the above:",
          "bash %s/bench/run_compare.sh %s" % (repo, outdir),
          "```", "",
          "Raw data: `%s/compare.json` (ours' reports in `reports/`, peers in `peers/peers.jsonl`, quality in `quality/`)." % outdir, ""]
open(md_path, "w").write("\n".join(lines))
print("\n".join(lines))
PY
