#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The job array on a real Slurm 22.05 (single node, scripts/slurm-cluster.sh), as root:
#
#   sudo bash scripts/slurm-test.sh [BINARY]        (default build/service/bluenoise)
#
# Submits docker/array/slurm-array.sh over a manifest of 42 jobs (36 good, 2 long ones, a file
# that is not a job, a bad job, a missing mesh, a timeout) with --cpus-per-task=1 and
# `threads: 1` in BLUENOISE_CONFIG. While it runs: SIGTERM to one running task (preemption:
# run-one exits 75, the task requeues itself; its log keeps both runs), and `scancel` of
# another, then `scontrol requeue` of it (not requeued by itself). Then checks every task's
# state and exit code, every result against config/result.schema.json and every output's
# sha256; submits the array again (every task exits with its committed outcome, nothing runs,
# no result changes); and runs two arrays over one manifest into one fresh output root at
# once, one task of each at a time (each job runs once, both arrays end with the same exit
# codes). The daemons are stopped
# on exit, always. Work files in build-slurm/ (BLUENOISE_SLURM_DIR).
set -euo pipefail

main() {
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  export BLUENOISE
  BLUENOISE="$(realpath "${1:-$root/build/service/bluenoise}")"
  work="$(realpath -m "${BLUENOISE_SLURM_DIR:-$root/build-slurm}")"
  array_script="$root/docker/array/slurm-array.sh"
  started=$SECONDS
  # shellcheck source=scripts/check-lib.sh
  source "$root/scripts/check-lib.sh"
  [ "$(id -u)" -eq 0 ] || { echo "FAIL: must run as root"; exit 1; }
  [ -x "$BLUENOISE" ] || { echo "FAIL: no binary at $BLUENOISE"; exit 1; }
  bash "$root/scripts/install-deps.sh" test-packages.txt
  finished=""
  trap cleanup EXIT
  trap "exit 130" INT TERM
  eval "$(bash "$root/scripts/slurm-cluster.sh" start "$work/cluster")"
  echo "cluster up after $((SECONDS - started)) s"

  make_array "$work/array"
  export BLUENOISE_CONFIG="$work/array/run-one.json"
  sbatch_opts=(--cpus-per-task=1 --mem=1G)

  echo "== array A: $n tasks over $work/array/manifest.txt"
  A="$(bash "$array_script" "$work/array" "${sbatch_opts[@]}")"
  # index 0 and 1 are the long jobs: both start at once (2 CPUs), and are stopped at once.
  check "tasks ${A}_0 and ${A}_1 start their jobs" \
    wait_for 120 eval 'log_has "$A" 0 "\"event\":\"job_started\"" && log_has "$A" 1 "\"event\":\"job_started\""'
  # (scancel --signal may deliver the signal, yet report "Job can not be altered now" and
  # retry for as long as the requeued task waits: the checks below are what counts)
  timeout 5 scancel --signal=TERM --full "${A}_0" &
  scancel "${A}_1" || true
  wait $! || true
  check "after SIGTERM task ${A}_0 requeues itself (exit 75)" \
    wait_for 60 log_has "$A" 0 "task ${A}_0: requeued"
  check "after scancel task ${A}_1 is CANCELLED, not requeued" \
    wait_for 60 eval '[ "$(job_field "${A}_1" JobState)" = CANCELLED ]'
  scontrol requeue "${A}_1"
  wait_array "$A"
  check_array "$A" "array A"
  for i in 0 1; do
    check "task ${A}_$i ran twice (Restarts=$(job_field "${A}_$i" Restarts))" \
      [ "$(job_field "${A}_$i" Restarts)" -ge 1 ]
    check "task ${A}_$i's log kept the first run (--open-mode=append)" \
      eval '[ "$(grep -c "^task ${A}_$i on " "$(log_of "$A" "$i")")" -ge 2 ]'
  done
  check_results "$work/array/outputs"

  echo "== array B: the same array again (idempotent)"
  (cd "$work/array/outputs" && sha256sum -- *.result.json) >"$work/results.sha256"
  B="$(bash "$array_script" "$work/array" "${sbatch_opts[@]}")"
  wait_array "$B"
  check_array "$B" "array B"
  check "array B ran no job (every task found its committed result)" \
    eval '! grep -l "\"event\":\"job_started\"" "$work"/array/logs/bluenoise-"${B}"_*.log'
  check "no result changed" \
    eval '(cd "$work/array/outputs" && sha256sum --quiet -c "$work/results.sha256")'

  echo "== arrays C and D at once over one manifest, one fresh output root"
  rm -rf "$work/array/outputs" "$work/array/logs"
  # %1: one task of each at a time, so that the two run side by side, in step.
  C="$(bash "$array_script" "$work/array" "${sbatch_opts[@]}" --array="0-$((n - 1))%1")"
  D="$(bash "$array_script" "$work/array" "${sbatch_opts[@]}" --array="0-$((n - 1))%1")"
  check "arrays $C and $D run at the same time" \
    wait_for 60 eval '[ -n "$(squeue -h -j "$C" -t RUNNING -o %i)" ] && [ -n "$(squeue -h -j "$D" -t RUNNING -o %i)" ]'

  wait_array "$C"
  wait_array "$D"
  check_array "$C" "array C"
  check_array "$D" "array D"
  check "every job ran exactly once in C and D together" once_each "$C" "$D"
  check_results "$work/array/outputs"

  finished=1
  echo "slurm-test: $((SECONDS - started)) s; work files in $work/"
  echo "$passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}

cleanup() {
  bash "$root/scripts/slurm-cluster.sh" stop "$work/cluster" || true
  if [ -z "$finished" ]; then
    echo "FAIL: the script stopped early (see the error above)"
    echo "$passed passed, $((failed + 1)) failed"
  fi
}

log_of() { echo "$work/array/logs/bluenoise-$1_$2.log"; }
log_has() { grep -q -- "$3" "$(log_of "$1" "$2")" 2>/dev/null; }
job_field() {  # job_field JOB FIELD: FIELD=value of `scontrol show job`
  scontrol -o show job "$1" 2>/dev/null | tr ' ' '\n' | sed -n "s/^$2=//p" | head -1
}
# wait_array JOB: until no task is pending or running; a task requeued by itself or by
# scontrol waits for its BeginTime (Slurm delays requeued jobs), released here at once.
wait_array() {
  local deadline=$((SECONDS + 600)) t
  while [ -n "$(squeue -h -j "$1" -o %i 2>/dev/null)" ]; do
    [ $SECONDS -lt $deadline ] || { fail "array $1 still running after 600 s"; return; }
    for t in $(squeue -h -j "$1" -t PENDING -o '%i %r' | awk '$2 == "BeginTime" { print $1 }'); do
      scontrol update JobId="$t" StartTime=now || true
    done
    sleep 0.5
  done
}
# check_array JOB NAME: each task's JobState and exit code are the manifest's expectations.
check_array() {
  local i id expect state code wrong=""
  while read -r i id expect _; do
    state="$(job_field "$1_$i" JobState)"
    code="$(job_field "$1_$i" ExitCode)"
    if [ "$expect" = 0 ]; then
      [ "$state" = COMPLETED ] && [ "$code" = 0:0 ] || wrong+=" $i:$id:$state:$code"
    else
      [ "$state" = FAILED ] && [ "$code" = "$expect:0" ] || wrong+=" $i:$id:$state:$code(want $expect)"
    fi
  done <"$work/array/expected.txt"
  check "$2: every task has its expected state and exit code${wrong:+ (wrong:$wrong)}" [ -z "$wrong" ]
}
# check_results DIR: one result per job, with the expected status/error code, valid against
# the schema, every output with the result's size and sha256.
check_results() {
  local files
  files=("$1"/*.result.json)
  check "one result per job (${#files[@]} of $n)" [ "${#files[@]}" -eq "$n" ]
  check "every result matches config/result.schema.json" eval \
    'python3 "$root/tests/validate_json_schema.py" "$root/config/result.schema.json" "${files[@]}" >"$work/schema.out" || { grep -v ^VALID "$work/schema.out"; false; }'
  check "every result has its expected status, every output its sha256 and size" \
    python3 - "$1" "$work/array/expected.txt" <<'PY'
import hashlib, json, os, sys
out, expected = sys.argv[1], sys.argv[2]
bad = []
for line in open(expected):
    index, job_id, code, status = line.split()
    r = json.load(open(os.path.join(out, job_id + ".result.json")))
    got = r["status"] if r["status"] == "succeeded" else r["error"]["code"]
    if got != status or r["job_id"] != job_id:
        bad.append(f"{job_id}: {got}, want {status}")
    for o in r.get("outputs") or []:
        data = open(os.path.join(out, o["path"]), "rb").read()
        if hashlib.sha256(data).hexdigest() != o["sha256"] or len(data) != o["bytes"]:
            bad.append(f"{job_id}: {o['path']} does not match its sha256/bytes")
    if status == "succeeded" and not r.get("outputs"):
        bad.append(f"{job_id}: no outputs")
for b in bad:
    print(b)
sys.exit(1 if bad else 0)
PY
}
# once_each JOB...: every job id has exactly one job_committed or job_failed line in the logs
# of these arrays (the other array's task waited on the job lock, then found the result).
once_each() {
  local id runs logs=() j bad=""
  for j in "$@"; do logs+=("$work"/array/logs/bluenoise-"$j"_*.log); done
  while read -r _ id _ _; do
    runs=$(cat "${logs[@]}" | grep -c "\"event\":\"job_\(committed\|failed\)\",\"job\":\"$id.json\"" || true)
    [ "$runs" -eq 1 ] || bad+=" $id:$runs"
  done <"$work/array/expected.txt"
  [ -z "$bad" ] || echo "  runs per job:$bad"
  [ -z "$bad" ]
}

# make_array DIR: meshes/, jobs/, manifest.txt, expected.txt ("index job_id exit status").
make_array() {
  local dir="$1" i=0 shape seed
  rm -rf "$dir"
  mkdir -p "$dir/meshes" "$dir/jobs"
  for shape in cube sphere torus bracket; do
    "$BLUENOISE" generate "$shape" -o "$dir/meshes/$shape.ply" 2>/dev/null
  done
  echo '{"threads": 1, "log_format": "json", "min_free_bytes": 0}' >"$dir/run-one.json"
  job() {  # job ID MESH N SEED EXIT STATUS [EXTRA JSON]
    printf '{"schema_version": 1, "job_id": "%s", "input": {"mesh": "%s"},
  "sampling": {"target_samples": %s, "seed": %s}, "outputs": {"samples": "%s/samples.ply"}%s}\n' \
      "$1" "$2" "$3" "$4" "$1" "${7:-}" >"$dir/jobs/$1.json"
    echo "jobs/$1.json" >>"$dir/manifest.txt"
    echo "$i $1 $5 $6" >>"$dir/expected.txt"
    i=$((i + 1))
  }
  echo "# generated by scripts/slurm-test.sh" >"$dir/manifest.txt"
  : >"$dir/expected.txt"
  job long-0 sphere.ply 30000 1 0 succeeded
  job long-1 sphere.ply 30000 2 0 succeeded
  for seed in $(seq 1 9); do
    for shape in cube sphere torus bracket; do
      job "$shape-$seed" "$shape.ply" $((100 + 20 * seed)) "$seed" 0 succeeded
    done
  done
  job no-mesh missing.ply 100 1 66 input_missing
  job wrong-type cube.ply '"100"' 1 65 bad_job
  job too-slow sphere.ply 50000 1 124 timeout ', "limits": {"timeout_s": 0.05}'
  echo 'not a job' >"$dir/jobs/not-json.json"
  echo "jobs/not-json.json" >>"$dir/manifest.txt"
  echo "$i not-json 65 not_a_job" >>"$dir/expected.txt"
  n=$((i + 1))
}

main "$@"
exit  # nothing after main is read, even if this file is edited while it runs
