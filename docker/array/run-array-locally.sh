#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs the worked array example on this machine the way Kubernetes or Slurm would: prepares
# meshes/ and jobs/ next to the manifest (generated shapes and the demo jobs), then one
# `run-one` per index, alternating JOB_COMPLETION_INDEX (Kubernetes) and SLURM_ARRAY_TASK_ID
# (Slurm). Usage: bash docker/array/run-array-locally.sh [path/to/bluenoise]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${1:-$root/build/service/bluenoise}"
work="$root/out/array"
rm -rf "$work" && mkdir -p "$work/meshes" "$work/jobs" "$work/outputs"
cp "$here/manifest.txt" "$work/"
for shape in bracket cube torus; do "$bin" generate "$shape" -o "$work/meshes/$shape.ply" 2>/dev/null; done
cp "$root/config/demo/bracket-2000.json" "$root/config/demo/cube-500.json" \
  "$root/config/demo/torus-1500.json" "$work/jobs/"
n=$(grep -cv '^\s*\(#\|$\)' "$work/manifest.txt")
for ((i = 0; i < n; i++)); do
  if ((i % 2 == 0)); then var=JOB_COMPLETION_INDEX; else var=SLURM_ARRAY_TASK_ID; fi
  env "$var=$i" "$bin" run-one --manifest "$work/manifest.txt" --input-root "$work/meshes" \
    --output-root "$work/outputs" 2>>"$work/run-one.log"
  echo "task $i ($var): exit $?"
done
ls "$work/outputs"/*.result.json
