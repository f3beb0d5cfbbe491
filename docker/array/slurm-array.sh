#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A Slurm job array: one task per job file of a manifest, each `bluenoise run-one --manifest`.
#
#   bash docker/array/slurm-array.sh DIR [SBATCH OPTION...]      # submits; prints the job id
#
# DIR holds manifest.txt (job files relative to it, e.g. jobs/...), meshes/ (the input root)
# and receives outputs/ (results <job_id>.result.json next to the samples) and logs/ (one log
# per task, bluenoise-<array job id>_<index>.log, appended to across requeues). Run this way
# (not under Slurm) the script creates logs/, counts the manifest's jobs N and submits itself
# with `sbatch --array=0-(N-1) --chdir=DIR`; options after DIR go to sbatch (e.g.
# --cpus-per-task=1 --mem=1G, or --array=3 to run one index again). BLUENOISE names the binary
# (default: bluenoise on PATH), BLUENOISE_CONFIG a service configuration for run-one's
# --config (threads, limits, log format); sbatch exports both to the tasks.
#
# Each task runs line SLURM_ARRAY_TASK_ID. A task requeued after it committed exits at once
# with the committed outcome. Exit 75 (SIGTERM at preemption, disk full, another run holding
# the job) means "run me again": the task requeues itself with `scontrol requeue` (unless it
# was cancelled or timed out), at most BLUENOISE_MAX_REQUEUES times (default 3; Slurm starts a
# requeued task after a delay, BeginTime). Other codes are final (config/README.md).
#SBATCH --job-name=bluenoise
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail

if [ -z "${SLURM_JOB_ID:-}" ]; then  # submitting
  [ $# -ge 1 ] || { echo "usage: $0 DIR [SBATCH OPTION...]" >&2; exit 64; }
  dir="$(cd "$1" && pwd)"
  shift
  [ -f "$dir/manifest.txt" ] || { echo "$0: no $dir/manifest.txt" >&2; exit 66; }
  n=$(grep -cv '^[[:space:]]*\(#\|$\)' "$dir/manifest.txt" || true)
  [ "$n" -gt 0 ] || { echo "$0: $dir/manifest.txt lists no jobs" >&2; exit 65; }
  mkdir -p "$dir/logs" "$dir/outputs"
  exec sbatch --parsable --array="0-$((n - 1))" --chdir="$dir" \
    --output="$dir/logs/bluenoise-%A_%a.log" "$@" "$(realpath "${BASH_SOURCE[0]}")" "$dir"
fi

# A task. Slurm runs a copy of this script, so DIR comes from the argument (or the submit dir).
dir="${1:-$SLURM_SUBMIT_DIR}"
task="${SLURM_ARRAY_JOB_ID:-$SLURM_JOB_ID}_${SLURM_ARRAY_TASK_ID:-}"
echo "task $task on $(hostname) (restart ${SLURM_RESTART_COUNT:-0})" >&2
# SIGTERM (scancel --signal=TERM, preemption) reaches run-one too, which stops and exits 75;
# the trap keeps this shell alive to requeue the task.
trap 'echo "task $task: SIGTERM" >&2' TERM
status=0
config=()
[ -z "${BLUENOISE_CONFIG:-}" ] || config=(--config "$BLUENOISE_CONFIG")
"${BLUENOISE:-bluenoise}" run-one --manifest "$dir/manifest.txt" --input-root "$dir/meshes" \
  --output-root "$dir/outputs" "${config[@]}" &
wait $! || status=$?
while kill -0 $! 2>/dev/null; do wait $! || status=$?; done  # wait returned for the trap
echo "task $task: exit $status" >&2
# Requeued only while Slurm still counts the task as running: not after scancel (CANCELLED),
# the time limit (TIMEOUT) or a preemption Slurm handles itself.
state="$(scontrol -o show job "$SLURM_JOB_ID" 2>/dev/null | grep -o 'JobState=[A-Z_]*' || true)"
if [ "$status" -eq 75 ] && [ "$state" = JobState=RUNNING ] &&
  [ "${SLURM_RESTART_COUNT:-0}" -lt "${BLUENOISE_MAX_REQUEUES:-3}" ]; then
  echo "task $task: requeued" >&2
  scontrol requeue "$SLURM_JOB_ID"
fi
exit "$status"
