#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs a job array on this machine the way Kubernetes or Slurm would: one `run-one` per index
# of DIR/manifest.txt, alternating JOB_COMPLETION_INDEX (Kubernetes) and SLURM_ARRAY_TASK_ID
# (Slurm), with DIR/meshes as the input root and DIR/outputs as the output root. Every index
# runs, also after a failing one; the exit status is non-zero if any task failed.
#
#   bash docker/array/run-array-locally.sh [BINARY [DIR]]
#
# Without DIR it prepares the worked example in out/array/: this folder's manifest.txt, the
# demo jobs of config/demo/ in jobs/ and generated shapes in meshes/.
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${1:-$root/build/service/bluenoise}"
work="${2:-}"
if [ -z "$work" ]; then
  set -e
  work="$root/out/array"
  rm -rf "$work" && mkdir -p "$work/meshes" "$work/jobs" "$work/outputs"
  cp "$here/manifest.txt" "$work/"
  for shape in bracket cube torus; do "$bin" generate "$shape" -o "$work/meshes/$shape.ply" 2>/dev/null; done
  cp "$root/config/demo/bracket-2000.json" "$root/config/demo/cube-500.json" \
    "$root/config/demo/torus-1500.json" "$work/jobs/"
  set +e
fi
n=$(grep -cv '^\s*\(#\|$\)' "$work/manifest.txt")
failed=0
for ((i = 0; i < n; i++)); do
  if ((i % 2 == 0)); then var=JOB_COMPLETION_INDEX; else var=SLURM_ARRAY_TASK_ID; fi
  env -u SLURM_JOB_ID -u KUBERNETES_SERVICE_HOST -u JOB_COMPLETION_INDEX -u SLURM_ARRAY_TASK_ID \
    "$var=$i" "$bin" run-one --manifest "$work/manifest.txt" --input-root "$work/meshes" \
    --output-root "$work/outputs" 2>>"$work/run-one.log"
  status=$?
  echo "task $i ($var): exit $status"
  [ "$status" -eq 0 ] || failed=$((failed + 1))
done
ls "$work/outputs"/*.result.json
echo "$n tasks, $failed failed (log: $work/run-one.log)"
[ "$failed" -eq 0 ]
