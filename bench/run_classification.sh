#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Class shares, crease precision/recall and count error for every shared mesh and the generated
# known-answer shapes, with the default options (bench/classification_main.cpp explains the
# columns). Writes bench/results/classification.md. Also the count calibration: the count_err
# column of the smooth meshes (area term) and the CAD parts (simulated crease term) shows how
# well the count model of core/include/bluenoise/radius.h predicts the first pass (passes = 1
# when it lands within 3%).
#   [BENCH_OUT=NAME.md] bench/run_classification.sh [N...]   (default: 1000 2000 20000; armadillo
#   skips 20000; NAME.md: the result file, default classification.md)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bench_common.sh"
tool="${BLUENOISE_CLASSIFICATION:-$bench_build/bench/bluenoise-classification}"
[[ -x "$tool" ]] || { bench_say "build bluenoise-classification first"; exit 66; }
counts=("${@:-1000 2000 20000}")
read -r -a counts <<<"${counts[*]}"
out="$BN_RESULTS/${BENCH_OUT:-classification.md}"
tsv="$(mktemp)"
smooth=(spot.obj bunny.off armadillo.obj TinyTorus.obj eight.off 3holes.off nefertiti.off camelhead.off)
cad=(fandisk.obj fandisk_quads.off socket.off part.off chamfer-cube.off rocker-arm.obj)
shapes=(sphere torus coarse-sphere coarse-torus blob cube bracket plate2 cube-noise:0.001 bracket-noise:0.001)
first=--header
for m in "${smooth[@]}" "${cad[@]}" beetle.obj; do
  ns=("${counts[@]}")
  [[ $m == armadillo.obj ]] && ns=("${ns[@]/20000/}")
  timeout "$BN_TIMEOUT" "$tool" $first "$BN_MESHES/$m" ${ns[*]} --threads "$BN_THREADS" >>"$tsv" || bench_say "$m failed"
  first=
done
for s in "${shapes[@]}"; do
  timeout "$BN_TIMEOUT" "$tool" "$s" ${counts[*]} --threads "$BN_THREADS" >>"$tsv" || bench_say "$s failed"
done
{
  echo "# Classification and counts (default options)"
  echo
  echo "Command: \`bench/run_classification.sh ${counts[*]}\` on $(date -u +%F), commit $(git -C "$bench_repo" rev-parse --short HEAD),"
  echo "load average $(bench_loadavg) (shared 2-core machine: times are indicative only)."
  echo "Shares exclude samples on open boundaries (column boundary); precision: sharp/corner samples"
  echo "within 0.1 spacing of an input edge of dihedral >= 30 deg; recall: crease points within 0.5"
  echo "spacing of one; max_gap in spacing units (spacing = sqrt(area / N))."
  echo
  echo '```'
  column -t -s $'\t' "$tsv"
  echo '```'
} >"$out"
rm -f "$tsv"
bench_say "wrote $out"
