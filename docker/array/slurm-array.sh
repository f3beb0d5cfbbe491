#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A Slurm job array: one task per job file of the manifest. Slurm sets SLURM_ARRAY_TASK_ID;
# `bluenoise run-one --manifest` picks that line (0-based, so use --array=0-(N-1)).
#
#   sbatch --array=0-2 slurm-array.sh          # N = 3 jobs in manifest.txt
#
# A task that is requeued after it committed exits 0 at once (the result exists). Exit code 75
# (disk full, SIGTERM at preemption) means "run me again".
#SBATCH --job-name=bluenoise
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --output=logs/bluenoise-%A_%a.log
#SBATCH --requeue
set -euo pipefail
here="${SLURM_SUBMIT_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)}"
exec "${BLUENOISE:-bluenoise}" run-one --manifest "$here/manifest.txt" \
  --input-root "$here/meshes" --output-root "$here/outputs"
