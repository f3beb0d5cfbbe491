#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The paper's evaluation (Peyrot, Payan & Antonini 2013, Figures 2 and 3), reproduced in ONE
# invocation, plus the same measures for the peer samplers:
#  1. a reference: maximal Poisson-disk on a flat square (ours, --uniform), PAPER_RUNS sets;
#  2. FANDISK, ROCKER ARM and SOCKET at N = PAPER_N (1000), PAPER_RUNS (8) seeds each, with
#     classification (default) and without (--uniform); --mesh-out for the first seed when
#     `bluenoise sample --help` offers it (Figure 2);
#  3. Open3D 0.16 (PAPER_RUNS seeds) and MeshLab 2020.09 (exact N; deterministic, one set) on the
#     same meshes and N, through bench/peers (packages installed there if missing);
#  4. `bluenoise analyze` on every group of sets (spectrum averaged over the group); Figure 3 is
#     the classified analysis with the uniform one and the planar reference overlaid.
#
#   bench/run_paper_eval.sh [OUTDIR]        (default /tmp/bluenoise-bench/paper)
#
# Environment: see bench_common.sh; PAPER_N (1000), PAPER_RUNS (8), PAPER_SKIP_PEERS=1,
# PAPER_ANALYZE_ONLY=1 (sample nothing: re-run step 4 and the tables on OUTDIR's sets).
# Writes OUTDIR/{sets,analysis,plots,logs}/, bench/results/paper/<mesh>/*.svg and the
# generated part of bench/results/paper_eval.md (between the GENERATED markers).
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"

outdir="${1:-/tmp/bluenoise-bench/paper}"
n="${PAPER_N:-1000}"
runs="${PAPER_RUNS:-8}"
bench_require_bin
mkdir -p "$outdir"/{sets,analysis,plots,logs,reports,meshes} "$BN_RESULTS/paper"
outdir="$(cd "$outdir" && pwd)"
times="$outdir/times.tsv"   # tool mesh mode run ms count
analyze_only="${PAPER_ANALYZE_ONLY:-0}"
[[ $analyze_only == 1 ]] || : >"$times"
started="$(date -Iseconds)"
load_before="$(bench_loadavg)"

declare -A mesh_path=([fandisk]="$BN_MESHES/fandisk.obj" [rocker-arm]="$BN_MESHES/rocker-arm.obj"
                      [socket]="$BN_MESHES/socket.off" [plane]="$outdir/meshes/plane.off")
meshes=(fandisk rocker-arm socket)

# A flat unit square, 40 x 40 quads (the reference for the "ideal" curves).
python3 - "$outdir/meshes/plane.off" <<'PY'
import sys
k = 40
with open(sys.argv[1], "w") as f:
    f.write("OFF\n%d %d 0\n" % ((k + 1) ** 2, 2 * k * k))
    for j in range(k + 1):
        for i in range(k + 1):
            f.write("%g %g 0\n" % (i / k, j / k))
    v = lambda i, j: j * (k + 1) + i
    for j in range(k):
        for i in range(k):
            f.write("3 %d %d %d\n3 %d %d %d\n" % (v(i, j), v(i + 1, j), v(i + 1, j + 1),
                                                  v(i, j), v(i + 1, j + 1), v(i, j + 1)))
PY

mesh_out=0
"$BN_BIN" sample --help 2>&1 | grep -q -- '--mesh-out' && mesh_out=1
bench_say "sample --mesh-out available: $mesh_out"

# ours MESH MODE: PAPER_RUNS seeds; MODE classified|uniform
ours() {
  local m="$1" mode="$2" flag=() i
  [[ $mode == uniform ]] && flag=(--uniform)
  for ((i = 1; i <= runs; i++)); do
    local out="$outdir/sets/ours_${m}_${mode}_$i.ply" rep="$outdir/reports/ours_${m}_${mode}_$i.json"
    local extra=()
    if ((mesh_out)) && [[ $i == 1 ]]; then extra=(--mesh-out "$outdir/sets/ours_${m}_${mode}_1_mesh.ply"); fi
    bench_say "ours $mode $m N=$n seed $i"
    if "$BN_BIN" sample "${mesh_path[$m]}" -n "$n" -o "$out" --seed "$i" "${flag[@]}" "${extra[@]}" \
        --threads "$BN_THREADS" --report "$rep" >"$outdir/logs/ours_${m}_${mode}_$i.log" 2>&1; then
      python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print("\t".join(["ours", sys.argv[2], sys.argv[3], sys.argv[4], str(r["timings_ms"]["total"]), str(r["samples"]["count"] if isinstance(r["samples"], dict) else r["samples"])]))' \
        "$rep" "$m" "$mode" "$i" >>"$times"
    else
      bench_say "ours FAILED on $m $mode seed $i (see $outdir/logs/ours_${m}_${mode}_$i.log)"
    fi
  done
}

if [[ $analyze_only != 1 ]]; then
ours plane uniform
for m in "${meshes[@]}"; do
  ours "$m" classified
  ours "$m" uniform
done
fi

# --- peers ---------------------------------------------------------------------------------
peers_state="not run (PAPER_SKIP_PEERS=1)"
[[ $analyze_only == 1 && -f "$outdir/peers_state.txt" ]] && peers_state="$(cat "$outdir/peers_state.txt")"
if [[ "${PAPER_SKIP_PEERS:-0}" != 1 && $analyze_only != 1 ]]; then
  peers_state="run"
  missing=()
  for p in libopen3d-dev meshlab xvfb xauth; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  if ((${#missing[@]})); then
    bench_say "installing ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" \
      >"$outdir/logs/apt.log" 2>&1 || peers_state="package installation failed (logs/apt.log)"
  fi
  pbuild="${BUILD_DIR:-/tmp/bluenoise-peers-build}"
  if ! { cmake -S "$bench_here/peers" -B "$pbuild" -DCMAKE_BUILD_TYPE=Release >"$outdir/logs/peers_cmake.log" 2>&1 &&
         cmake --build "$pbuild" -j2 >>"$outdir/logs/peers_cmake.log" 2>&1; }; then
    bench_say "open3d_poisson did not build (logs/peers_cmake.log)"
  fi
  # Open3D 0.16's OFF reader wants "OFF" alone on the first line (socket.off has the counts
  # there too): give it the same mesh with the header split, as bench/peers/README.md says.
  python3 - "$BN_MESHES/socket.off" "$outdir/meshes/socket_split_header.off" <<'PY'
import sys
lines = open(sys.argv[1]).read().split("\n", 1)
head = lines[0].split()
with open(sys.argv[2], "w") as f:
    f.write("OFF\n" + " ".join(head[1:]) + "\n" + lines[1] if head[0] == "OFF" and len(head) > 1
            else lines[0] + "\n" + lines[1])
PY
  for m in "${meshes[@]}"; do
    o3d_in="${mesh_path[$m]}"
    [[ $m == socket ]] && o3d_in="$outdir/meshes/socket_split_header.off"
    for ((i = 1; i <= runs; i++)); do
      out="$outdir/sets/open3d_${m}_$i.ply"
      bench_say "open3d $m N=$n seed $i"
      if line="$(timeout 900 "$pbuild/open3d_poisson" "$o3d_in" "$n" "$out" 1 "$i" 2>"$outdir/logs/open3d_${m}_$i.log")"; then
        python3 -c 'import json,sys; r=json.loads(sys.argv[1]); print("\t".join(["open3d", sys.argv[2], "single", sys.argv[3], str(r["median_ms"]), str(r["count"])]))' \
          "$(echo "$line" | tail -1)" "$m" "$i" >>"$times"
      else
        bench_say "open3d FAILED on $m seed $i: $(echo "$line" | tail -1)"
        rm -f "$out"
      fi
    done
    out="$outdir/sets/meshlab_${m}_1.ply"
    bench_say "meshlab exact $m N=$n"
    if line="$(timeout 900 bash "$bench_here/peers/meshlab_poisson.sh" "${mesh_path[$m]}" "$n" "$out" exact 3 2>"$outdir/logs/meshlab_$m.log")"; then
      python3 -c 'import json,sys; r=json.loads(sys.argv[1]); print("\t".join(["meshlab", sys.argv[2], "exact", "1", str(r["ms"]), str(r["count"])]))' \
        "$(echo "$line" | tail -1)" "$m" >>"$times"
    else
      bench_say "meshlab FAILED on $m: $(echo "$line" | tail -1)"
      rm -f "$out"
    fi
  done
fi

[[ $analyze_only == 1 ]] || echo "$peers_state" >"$outdir/peers_state.txt"

# Remeshes for Figure 2 (seed 1, with classification) when `sample --mesh-out` exists and the
# sets were made without it: the same seed gives the same samples.
if ((mesh_out)); then
  for m in "${meshes[@]}"; do
    rm_out="$outdir/sets/ours_${m}_classified_1_mesh.ply"
    [[ -f $rm_out ]] && continue
    bench_say "remesh $m N=$n seed 1"
    "$BN_BIN" sample "${mesh_path[$m]}" -n "$n" -o "$outdir/sets/remesh_samples_$m.ply" --seed 1       --mesh-out "$rm_out" --threads "$BN_THREADS" >"$outdir/logs/remesh_$m.log" 2>&1 ||
      bench_say "remesh FAILED on $m (logs/remesh_$m.log)"
  done
fi

# --- analysis ----------------------------------------------------------------------------------
# analyze NAME MESH LABEL [analyze flags...] -- SETS...
analyze() {
  local name="$1" m="$2" label="$3"; shift 3
  local flags=()
  while [[ $1 != -- ]]; do flags+=("$1"); shift; done
  shift
  local sets=()
  for s in "$@"; do [[ -f $s ]] && sets+=("$s"); done
  if ((${#sets[@]} == 0)); then bench_say "no sets for $name"; return 0; fi
  bench_say "analyze $name (${#sets[@]} sets)"
  "$BN_BIN" analyze "${mesh_path[$m]}" "${sets[@]}" --json "$outdir/analysis/$name.json" \
    --plots "$outdir/plots/$name" --label "$label" --threads "$BN_THREADS" "${flags[@]}" \
    >"$outdir/logs/analyze_$name.log" 2>&1 || bench_say "analyze FAILED on $name (logs/analyze_$name.log)"
}
sets_of() { local p="$1" i; for ((i = 1; i <= runs; i++)); do echo "$outdir/sets/${p}_$i.ply"; done; }

mapfile -t s < <(sets_of ours_plane_uniform)
analyze plane_reference plane "planar Poisson disk" -- "${s[@]}"
ref="$outdir/analysis/plane_reference.json"
for m in "${meshes[@]}"; do
  mapfile -t s < <(sets_of "ours_${m}_uniform")
  analyze "ours_${m}_uniform" "$m" "without classification" -- "${s[@]}"
  mapfile -t s < <(sets_of "ours_${m}_classified")
  extra=()
  [[ -f "$outdir/sets/ours_${m}_classified_1_mesh.ply" ]] && extra=(--mesh "$outdir/sets/ours_${m}_classified_1_mesh.ply")
  analyze "ours_${m}_classified" "$m" "with classification" "${extra[@]}" \
    --overlay "without classification=$outdir/analysis/ours_${m}_uniform.json" \
    --overlay "planar Poisson disk (ideal)=$ref" -- "${s[@]}"
  mapfile -t s < <(sets_of "open3d_${m}")
  analyze "open3d_$m" "$m" "Open3D 0.16" --overlay "planar Poisson disk (ideal)=$ref" -- "${s[@]}"
  analyze "meshlab_$m" "$m" "MeshLab 2020.09" --overlay "planar Poisson disk (ideal)=$ref" -- \
    "$outdir/sets/meshlab_${m}_1.ply"
  # Committed pictures: Figure 3 (classified with overlays), Figure 2 (samples, remesh), and the
  # peers' sample pictures.
  dest="$BN_RESULTS/paper/$m"
  mkdir -p "$dest"
  rm -f "$dest"/*.svg
  for f in raps anisotropy pcf nn_histogram samples remesh; do
    [[ -f "$outdir/plots/ours_${m}_classified/$f.svg" ]] && cp "$outdir/plots/ours_${m}_classified/$f.svg" "$dest/$f.svg"
  done
  [[ -f "$outdir/plots/ours_${m}_uniform/samples.svg" ]] && cp "$outdir/plots/ours_${m}_uniform/samples.svg" "$dest/samples_uniform.svg"
  for t in open3d meshlab; do
    # The peers' sample pictures only for FANDISK (to keep the committed pictures small).
    [[ $m == fandisk && -f "$outdir/plots/${t}_$m/samples.svg" ]] && cp "$outdir/plots/${t}_$m/samples.svg" "$dest/samples_$t.svg"
    [[ -f "$outdir/plots/${t}_$m/raps.svg" ]] && cp "$outdir/plots/${t}_$m/raps.svg" "$dest/raps_$t.svg"
  done
done
mkdir -p "$BN_RESULTS/paper/plane"
for f in raps anisotropy pcf samples; do
  [[ -f "$outdir/plots/plane_reference/$f.svg" ]] && cp "$outdir/plots/plane_reference/$f.svg" "$BN_RESULTS/paper/plane/$f.svg"
done
load_after="$(bench_loadavg)"

python3 "$bench_here/paper_eval.py" "$outdir" "$BN_RESULTS/paper_eval.md" "$n" "$runs" "$started" \
  "$load_before" "$load_after" "$BN_BIN" "$mesh_out" "$peers_state" "$bench_repo"
bench_say "wrote $BN_RESULTS/paper_eval.md"
