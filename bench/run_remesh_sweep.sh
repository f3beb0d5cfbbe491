#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Robustness sweep of the remesh: every shared mesh and every generated shape at a few N and
# seeds, plus large inputs, through `bluenoise-remesh sample`. Each run must either meet every
# guarantee, or fail with exit 64 and the documented "too few samples" reason (which names an
# estimated count), and in both cases the time after sampling (triangulation, or failing) must
# stay within the bound: 2x the sampling time (SWEEP_BOUND), 0.5x for the large inputs
# (SWEEP_LARGE_BOUND). Anything else is a defect: a crash, a hang (past BENCH_TIMEOUT), a remesh
# that breaks a guarantee, or an exit 64 whose reason is not "too few samples" (for example
# "output edges have more than two triangles").
#
#   bench/run_remesh_sweep.sh [OUTDIR]     (default /tmp/bluenoise-bench/remesh-sweep)
#
# Environment: see bench_common.sh; SWEEP_MESHES (shared mesh files), SWEEP_SHAPES (generated
# shapes), SWEEP_NS ("1000 2000 5000"), SWEEP_SEEDS ("0 1"), SWEEP_RELAX ("0"), SWEEP_MODES
# ("exact": the --remesh modes run, e.g. "exact quality"),
# SWEEP_LARGE ("1": armadillo, 86k faces, closed scan, and armadillo refined twice, 1.38M
# faces, made with bluenoise-refine; "0": skip), SWEEP_LARGE_NS ("2000 20000").
# Writes OUTDIR/*.json, OUTDIR/runs.tsv and bench/results/remesh_sweep.md (+ remesh_sweep.tsv).
set -euo pipefail
BENCH_TIMEOUT="${BENCH_TIMEOUT:-600}"
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"

outdir="${1:-/tmp/bluenoise-bench/remesh-sweep}"
read -r -a meshes <<<"${SWEEP_MESHES:-socket.off rocker-arm.obj fandisk.obj eight.off 3holes.off camelhead.off nefertiti.off bunny.off spot.obj beetle.obj chamfer-cube.off part.off sphereWithHole.stl TinyTorus.obj armadillo.obj}"
read -r -a shapes <<<"${SWEEP_SHAPES:-cube sphere cylinder torus plate1 plate5 plate9 bracket}"
read -r -a ns <<<"${SWEEP_NS:-1000 2000 5000}"
read -r -a seeds <<<"${SWEEP_SEEDS:-0 1}"
read -r -a relaxes <<<"${SWEEP_RELAX:-0}"
read -r -a modes <<<"${SWEEP_MODES:-exact}"
read -r -a large_ns <<<"${SWEEP_LARGE_NS:-2000 20000}"
bound="${SWEEP_BOUND:-2.0}"
large_bound="${SWEEP_LARGE_BOUND:-0.5}"
remesh="${BLUENOISE_REMESH:-$bench_build/bench/bluenoise-remesh}"
[[ -x "$remesh" ]] || { bench_say "bluenoise-remesh not found at $remesh"; exit 66; }
bench_require_bin
mkdir -p "$outdir/inputs" "$BN_RESULTS"

started="$(date -Iseconds)"
load_start="$(bench_loadavg)"
tsv="$outdir/runs.tsv"
: >"$tsv"

# one_run FILE N SEED RELAX BOUND MODE
one_run() {
  local file="$1" n="$2" s="$3" k="$4" b="$5" mode="$6" base name rc=0 t0 t1
  name="$(basename "${file%.*}")_${n}_${s}_${k}_$mode"
  base="$outdir/$name"
  bench_say "$(basename "$file") N=$n seed $s relax $k $mode"
  t0=$(date +%s%N)
  timeout "$BN_TIMEOUT" "$remesh" sample "$file" -n "$n" --seed "$s" --relax "$k" \
    --remesh "$mode" --threads "$BN_THREADS" >"$base.json" 2>"$base.err" || rc=$?
  t1=$(date +%s%N)
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$(basename "$file")" "$n" "$s" "$k" "$rc" \
    "$base" "$(((t1 - t0) / 1000000))" "$b" "$mode" >>"$tsv"
}

for shape in "${shapes[@]}"; do
  [[ -s "$outdir/inputs/$shape.ply" ]] || "$BN_BIN" generate "$shape" -o "$outdir/inputs/$shape.ply" >/dev/null 2>&1
done
for mode in "${modes[@]}"; do
  for n in "${ns[@]}"; do
    for s in "${seeds[@]}"; do
      for k in "${relaxes[@]}"; do
        for m in "${meshes[@]}"; do one_run "$BN_MESHES/$m" "$n" "$s" "$k" "$bound" "$mode"; done
        for shape in "${shapes[@]}"; do
          one_run "$outdir/inputs/$shape.ply" "$n" "$s" "$k" "$bound" "$mode"
        done
      done
    done
  done
done
if [[ "${SWEEP_LARGE:-1}" == 1 ]]; then
  # The 1M-face input: armadillo (86,482 faces) with two 1-to-4 midpoint splits (1,383,712).
  big="$outdir/inputs/armadillo_x16.ply"
  [[ -s "$big" ]] || "$BN_REFINE" "$BN_MESHES/armadillo.obj" "$big" 2 >/dev/null
  for mode in "${modes[@]}"; do
    for n in "${large_ns[@]}"; do
      one_run "$BN_MESHES/armadillo.obj" "$n" 0 0 "$large_bound" "$mode"
      one_run "$big" "$n" 0 0 "$large_bound" "$mode"
    done
  done
fi

cp "$tsv" "$BN_RESULTS/remesh_sweep.tsv"
python3 - "$tsv" "$BN_RESULTS/remesh_sweep.md" "$started" "$BN_TIMEOUT" "$load_start" "$(bench_loadavg)" <<'PY'
import json, re, sys
tsv, md, started, timeout, load0, load1 = sys.argv[1:7]
verdicts = ['ok', 'too few samples (exit 64)', 'DEFECT', 'OVER TIME']
rows, counts = [], {}
stage_re = re.compile(r'^bluenoise-remesh: (\w+) ([0-9.eE+-]+) ms$')
for line in open(tsv):
    m, n, s, k, rc, base, wall, bound, mode = line.rstrip('\n').split('\t')
    err = open(base + '.err').read().strip().splitlines()
    stages = {}
    for e in err:
        g = stage_re.match(e)
        if g: stages[g.group(1)] = float(g.group(2))
    sample_ms = stages.get('sample', 0.0)
    before = sum(stages.get(x, 0.0) for x in ('load', 'repair', 'subdivide', 'classify', 'sample'))
    if rc == '0':
        j = json.load(open(base + '.json'))
        t = j['triangulation']
        after_ms = j['ms']['triangulate']
        ok = j['meets_guarantees'] and not t['relax_dropped']
        verdict = 'ok' if ok else 'DEFECT'
        what = (f"{j['samples']} samples + {t['added_vertices']} added, genus {j['output']['genus']}, "
                f"mean Q {j['quality_mean']:.3f}, min angle {j['angle_min_deg']:.1f}°, "
                f"Hausdorff {j['hausdorff_percent']:.2f}%")
    else:
        # the failure's own time: from the end of sampling to the exit (not the measurement)
        after_ms = max(0.0, float(wall) - before) if 'sample' in stages else float(wall)
        last = next((e for e in reversed(err) if not stage_re.match(e)), '')
        if rc == '64' and 'needs an estimated' in last:
            verdict = 'too few samples (exit 64)'
        else:
            verdict = 'DEFECT'
        what = f"exit {rc}" + (" (timeout)" if rc == '124' else '') + f": {last[:220]}"
    ratio = after_ms / sample_ms if sample_ms > 0 else float('inf')
    if verdict != 'DEFECT' and ratio > float(bound):
        verdict = 'OVER TIME'
    counts.setdefault(mode, {v: 0 for v in verdicts})[verdict] += 1
    rows.append(f"| {m} | {n} | {s} | {k} | {mode} | {verdict} | {sample_ms:.0f} | {after_ms:.0f} | "
                f"{ratio:.2f} (≤ {bound}) | {what} |")
totals = '; '.join(f"{mode}: {c['ok']} ok, {c['too few samples (exit 64)']} too few samples, "
                   f"{c['DEFECT']} defects, {c['OVER TIME']} over the time bound" for mode, c in counts.items())
with open(md, 'w') as f:
    f.write(f"""# Remesh robustness sweep

Generated by `bench/run_remesh_sweep.sh` on {started} (load average {load0} at the start, {load1}
at the end: a shared 2-core machine, so the times are noisy): `bluenoise-remesh sample FILE -n N
--seed S --relax K --remesh MODE` on the shared meshes, the generated shapes and two large inputs (armadillo,
86k faces, and armadillo refined twice with `bluenoise-refine`, 1.38M faces), {timeout} s per run.
"ok": the remesh meets every guarantee (closed or the same boundary loops, manifold, oriented like
the input, no duplicate or degenerate triangle, same genus). "too few samples": exit 64 with the
documented reason and an estimated count. "DEFECT": anything else (crash, timeout, a broken
guarantee, exit 64 for another reason). "OVER TIME": the time after sampling (triangulation, or
the failure) is over the bound times the sampling time (2x; 0.5x for the large inputs).
Raw data: `bench/results/remesh_sweep.tsv` (file, N, seed, relax, exit code, base name, wall ms,
bound, mode); the per-run JSON and logs stay in the output folder.

Totals: {totals}.

| input | N | seed | relax | mode | verdict | sample ms | after ms | after / sample | result |
|---|---|---|---|---|---|---|---|---|---|
""" + "\n".join(rows) + "\n")
print(md)
sys.exit(1 if any(c['DEFECT'] or c['OVER TIME'] for c in counts.values()) else 0)
PY
