#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The triangulation of the samples (sample_file with triangulate = true) against the
# sampling stage, and its quality beside CGAL 5.5's isotropic remeshing at the same vertex
# count, on the paper's three CAD meshes at N = 1,000 and 10,000.
#
#   bench/run_triangulation.sh [OUTDIR]      (default /tmp/bluenoise-bench/triangulation)
#
# Environment: see bench_common.sh (BLUENOISE_BUILD must hold bench/bluenoise-remesh);
# TRI_RUNS (3 timed runs per case, medians reported), TRI_NS ("1000 10000"), TRI_MESHES
# ("fandisk.obj rocker-arm.obj socket.off"), CGAL_BUILD_DIR (/tmp/bluenoise-cgal-build),
# CGAL_MODE (constrain | protect, see peers/cgal/cgal_remesh.cpp), FEATURE_ANGLE (25, the
# default TriangulationOptions::feature_angle_deg), TRI_RELAX (5: our remesh is also made with
# --relax 5, the opt-in tangential relaxation; 0 skips those runs), TRI_QUALITY (1: our remesh
# is also made with --remesh quality, and CGAL matches that run's vertex count; 0 skips it).
# Installs libcgal-dev with apt-get when missing (never part of the project build), builds
# bench/peers/cgal, and writes OUTDIR/json/*.json, the remeshes OUTDIR/{ours,cgal}_*.off and
# bench/results/triangulation.md. Both remeshes are measured by the same measure_remesh().
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"

outdir="${1:-/tmp/bluenoise-bench/triangulation}"
runs="${TRI_RUNS:-3}"
read -r -a ns <<<"${TRI_NS:-1000 10000}"
read -r -a meshes <<<"${TRI_MESHES:-fandisk.obj rocker-arm.obj socket.off}"
cgal_build="${CGAL_BUILD_DIR:-/tmp/bluenoise-cgal-build}"
cgal_mode="${CGAL_MODE:-constrain}"
angle="${FEATURE_ANGLE:-25}"
relax="${TRI_RELAX:-5}"
quality="${TRI_QUALITY:-1}"
remesh="${BLUENOISE_REMESH:-$bench_build/bench/bluenoise-remesh}"
if [[ ! -x "$remesh" ]]; then
  bench_say "bluenoise-remesh not found at $remesh (cmake --build $bench_build --target bluenoise-remesh)"
  exit 66
fi
mkdir -p "$outdir/json" "$outdir/meshes" "$BN_RESULTS"
outdir="$(cd "$outdir" && pwd)"

if ! dpkg -s libcgal-dev >/dev/null 2>&1; then
  bench_say "installing libcgal-dev"
  sudo_cmd=()
  [[ "$(id -u)" != 0 ]] && sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get install -y --no-install-recommends libcgal-dev ||
    { "${sudo_cmd[@]}" apt-get update -qq &&
      "${sudo_cmd[@]}" apt-get install -y --no-install-recommends libcgal-dev; }
fi
cmake -S "$bench_here/peers/cgal" -B "$cgal_build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$cgal_build" -j2 >/dev/null
cgal="$cgal_build/cgal_remesh"

started="$(date -Iseconds)"
load_before="$(bench_loadavg)"
for m in "${meshes[@]}"; do
  name="${m%.*}"
  in="$BN_MESHES/$m"
  [[ -f "$in" ]] || { bench_say "missing $in"; exit 66; }
  # CGAL gets the repaired input the sampler sees (its OFF reader is then never the issue).
  "$remesh" repair "$in" "$outdir/meshes/$name.off" >/dev/null
  for n in "${ns[@]}"; do
    for ((i = 1; i <= runs; i++)); do
      bench_say "$name N=$n ours run $i"
      "$remesh" sample "$in" -n "$n" --seed 0 --threads "$BN_THREADS" \
        -o "$outdir/ours_${name}_$n.off" >"$outdir/json/ours_${name}_${n}_$i.json"
      if ((relax > 0)); then
        bench_say "$name N=$n ours --relax $relax run $i"
        "$remesh" sample "$in" -n "$n" --seed 0 --threads "$BN_THREADS" --relax "$relax" \
          -o "$outdir/relaxed_${name}_$n.off" >"$outdir/json/relaxed_${name}_${n}_$i.json"
      fi
      if ((quality > 0)); then
        bench_say "$name N=$n ours --remesh quality run $i"
        "$remesh" sample "$in" -n "$n" --seed 0 --threads "$BN_THREADS" --remesh quality \
          -o "$outdir/quality_${name}_$n.off" >"$outdir/json/quality_${name}_${n}_$i.json"
      fi
    done
    matched="ours"
    ((quality > 0)) && matched="quality"
    v="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["output"]["vertices"])' \
      "$outdir/json/${matched}_${name}_${n}_1.json")"
    bench_say "$name N=$n CGAL at $v vertices"
    "$cgal" "$outdir/meshes/$name.off" "$outdir/cgal_${name}_$n.off" "$v" "$angle" 5 "$cgal_mode" \
      >"$outdir/json/cgal_${name}_$n.json"
    "$remesh" measure "$in" "$outdir/cgal_${name}_$n.off" >"$outdir/json/cgalq_${name}_$n.json"
  done
done

python3 - "$outdir" "$BN_RESULTS/triangulation.md" "$started" "$load_before" "$(bench_loadavg)" \
  "$runs" "$cgal_mode" "$angle" "${ns[*]}" "${meshes[*]}" "$relax" "$(basename "$bench_build")" <<'PY'
import glob, json, os, statistics, sys
out, md, started, load0, load1, runs, mode, angle, ns, meshes, relax, build = sys.argv[1:13]
ns = ns.split(); meshes = [m.rsplit('.', 1)[0] for m in meshes.split()]
J = lambda p: json.load(open(p))
rows, timing, checks, targets, quality_goals = [], [], [], {}, []
fig = [('quality_mean', 'mean Q', True), ('quality_min', 'min Q', True),
       ('angle_min_deg', 'min angle', True), ('angle_mean_deg', 'mean smallest angle', True),
       ('angle_below_30_percent', '% < 30°', False), ('hausdorff_percent', 'Hausdorff %diag', False)]
for m in meshes:
    for n in ns:
        ours = [J(p) for p in sorted(glob.glob(f'{out}/json/ours_{m}_{n}_*.json'))]
        relaxed = [J(p) for p in sorted(glob.glob(f'{out}/json/relaxed_{m}_{n}_*.json'))]
        qual = [J(p) for p in sorted(glob.glob(f'{out}/json/quality_{m}_{n}_*.json'))]
        o = ours[0]
        c = J(f'{out}/json/cgalq_{m}_{n}.json'); cr = J(f'{out}/json/cgal_{m}_{n}.json')
        med = lambda runs_, k: statistics.median(r['ms'][k] for r in runs_)
        tri, smp = med(ours, 'triangulate'), med(ours, 'sample')
        ratio = lambda runs_: f"{med(runs_, 'triangulate'):.0f} ({100*med(runs_, 'triangulate')/med(runs_, 'sample'):.0f}%)" if runs_ else '-'
        rtri, qtri = ratio(relaxed), ratio(qual)
        timing.append(f"| {m} | {n} | {o['samples']} | {o['subdivided_vertices']} | {smp:.0f} | {tri:.0f} | "
                      f"{100*tri/smp:.0f}% | {rtri} | {qtri} | {med(ours, 'measure'):.0f} | {cr['ms']:.0f} |")
        variants = ([('ours', o)] + ([(f'ours, --relax {relax}', relaxed[0])] if relaxed else []) +
                    ([('ours, --remesh quality', qual[0])] if qual else []))
        if qual:
            q = qual[0]
            goals = [('mean Q ≥ CGAL', q['quality_mean'] >= c['quality_mean'], f"{q['quality_mean']:.3f} vs {c['quality_mean']:.3f}"),
                     ('% < 30° ≤ CGAL', q['angle_below_30_percent'] <= c['angle_below_30_percent'],
                      f"{q['angle_below_30_percent']:.1f} vs {c['angle_below_30_percent']:.1f}"),
                     ('Hausdorff ≤ CGAL', q['hausdorff_percent'] <= c['hausdorff_percent'],
                      f"{q['hausdorff_percent']:.3f} vs {c['hausdorff_percent']:.3f}"),
                     ('guarantees', q['meets_guarantees'], 'yes' if q['meets_guarantees'] else 'NO')]
            if m == 'fandisk' and n == '1000':
                goals += [('smallest angle ≥ 20°', q['angle_min_deg'] >= 20, f"{q['angle_min_deg']:.1f}°"),
                          ('Hausdorff ≤ 0.5%', q['hausdorff_percent'] <= 0.5, f"{q['hausdorff_percent']:.3f}%")]
            quality_goals.extend(f"| {m} | {n} | {g} | {'met' if ok else 'NOT MET'} | {v} |" for g, ok, v in goals)
        for who, q in variants + [('CGAL', c)]:
            i, u = q['input'], q['output']
            rows.append(f"| {m} | {n} | {who} | {u['vertices']} | {u['edges']} | {u['triangles']} | {u['boundary_loops']} | "
                        f"{i['euler_characteristic']} / {u['euler_characteristic']} | {i['genus']} / {u['genus']} | "
                        f"{'yes' if q['meets_guarantees'] else 'NO'} | {q['quality_min']:.3f} | "
                        f"{q['quality_mean']:.3f} | {q['angle_min_deg']:.1f} | {q['angle_mean_deg']:.1f} | "
                        f"{q['angle_below_30_percent']:.1f} | {q['hausdorff_percent']:.3f} |")
        for who, q in variants:
            for k, label, higher in fig:
                a, b = q[k], c[k]
                ok = a >= 0.9 * b if higher else a <= 1.1 * b + 1e-12
                checks.append(f"| {m} | {n} | {who} | {label} | {a:.3f} | {b:.3f} | {'ok' if ok else 'WORSE by more than 10%'} |")
            if m == 'fandisk' and n == '1000':
                targets[who] = [
                    ('mean Q ≥ 0.85', q['quality_mean'] >= 0.85, f"{q['quality_mean']:.3f}"),
                    ('smallest angle ≥ 20°', q['angle_min_deg'] >= 20, f"{q['angle_min_deg']:.1f}°"),
                    ('< 5% of triangles with an angle < 30°', q['angle_below_30_percent'] < 5,
                     f"{q['angle_below_30_percent']:.1f}%"),
                    ('Hausdorff ≤ 0.5% of the diagonal', q['hausdorff_percent'] <= 0.5,
                     f"{q['hausdorff_percent']:.3f}%")]
with open(md, 'w') as f:
    f.write(f"""# Triangulation of the samples

Generated by `bench/run_triangulation.sh` on {started} (load average before {load0}, after {load1});
{runs} timed runs per case (seed 0), medians. Command:

```sh
BLUENOISE_BUILD={build} bench/run_triangulation.sh /tmp/bluenoise-bench/triangulation
```

Ours: `bluenoise-remesh sample MESH -n N --seed 0 --threads 2` (sample_file with
`triangulate = true`, default options: feature angle {angle}°; the vertices are the samples), and
the same with `--relax {relax}` (`bluenoise sample --relax {relax}`: {relax} passes of tangential
relaxation of the smooth vertices along the surface, creases, boundaries and corners fixed), and
`--remesh quality` (docs/remesh.md, "Modes": creases sampled at the smooth spacing, feature
samples on the crease line, 5 relaxation passes). CGAL: CGAL 5.5
`isotropic_remeshing` (5 iterations, mode `{mode}`: sharp edges at the same {angle}° detected by
`detect_sharp_edges`, plus the borders, constrained; corners fixed; see
`bench/peers/cgal/cgal_remesh.cpp`), target edge length searched until the vertex count is within
1% of ours (of the `--remesh quality` run when there is one, else of the default run). Both remeshes are measured by the same `measure_remesh()` (`bluenoise-remesh
measure`) against the repaired input; Hausdorff is two-sided, on 100,000 points per surface plus
the vertices.

## Time: triangulation stage against the sampling stage (target ≤ 50%)

| mesh | N | samples | M_sub vertices | sample ms | triangulate ms | ratio | triangulate ms with --relax (ratio) | with --remesh quality (ratio) | measure ms | CGAL ms (kept run) |
|---|---|---|---|---|---|---|---|---|---|---|
""" + "\n".join(timing) + """

## Topology and quality

Euler characteristic and genus as input / output. "guarantees": closed or same boundary loops,
manifold, consistently oriented like the input, no duplicate or degenerate triangle, same genus.

| mesh | N | tool | V | E | F | boundary loops | χ in / out | genus in / out | guarantees | min Q | mean Q | min angle ° | mean smallest angle ° | % < 30° | Hausdorff % diag |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
""" + "\n".join(rows) + """

## `--remesh quality` against CGAL at the same vertex count

| mesh | N | target | verdict | ours vs CGAL |
|---|---|---|---|---|
""" + "\n".join(quality_goals) + """

## FANDISK at N = 1,000: the quality targets

| target | """ + " | ".join(f"{w}: met | {w}" for w in targets) + """ |
|---|""" + "---|---|" * len(targets) + """
""" + "\n".join("| " + rows_[0][0] + " | " + " | ".join(f"{'yes' if ok else 'NO'} | {v}" for _, ok, v in rows_) + " |"
               for rows_ in zip(*targets.values())) + """

## Not worse than CGAL by more than 10%

| mesh | N | ours | figure | ours | CGAL | verdict |
|---|---|---|---|---|---|---|
""" + "\n".join(checks) + "\n")
print(md)
PY
