#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Service throughput: SVC_JOBS (500) jobs, socket.off and fandisk.obj at N = 1000 alternating with
# distinct seeds, all renamed into inbox/ before `bluenoise serve` starts; one run with
# max_concurrent_jobs 1 and one with 2 (threads 2 both times, fresh spool each). Measures the wall
# time from the start of `serve` until all jobs are in done/, jobs/s, the 2-vs-1 ratio, and the
# per-job figures of the results (total, run, queue_wait).
#
#   bench/run_service_throughput.sh [OUTDIR]     (default $SVC_OUT/throughput)
#
# Environment: see bench_common.sh and service_common.sh; SVC_JOBS (500), SVC_N (1000),
# SVC_MESHES (socket.off,fandisk.obj), SVC_CONCURRENCY ("1 2").
# Writes OUTDIR/summary.json, OUTDIR/c<C>/{spool,out,serve.log,summary.json} and re-renders
# bench/results/service.md from everything under $SVC_OUT.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"
source "$bench_here/service_common.sh"

outdir="${1:-$SVC_OUT/throughput}"
jobs="${SVC_JOBS:-500}"
n="${SVC_N:-1000}"
meshes="${SVC_MESHES:-socket.off,fandisk.obj}"
read -r -a concs <<<"${SVC_CONCURRENCY:-1 2}"
bench_require_bin
svc_install_trap
rm -rf "$outdir"
mkdir -p "$outdir" "$BN_RESULTS"
outdir="$(cd "$outdir" && pwd)"

python3 "$SVC_UTIL" jobs "$outdir/jobs" "$jobs" "$meshes" "$n"
summaries=()
for c in "${concs[@]}"; do
  run="$outdir/c$c"
  mkdir -p "$run/spool/inbox" "$run/out"
  svc_write_config "$run/config.json" "$c" "$BN_THREADS"
  python3 "$SVC_UTIL" submit "$run/spool" "$outdir/jobs"
  bench_say "C=$c: $(find "$run/spool/inbox" -name '*.json' | wc -l) jobs in the inbox; starting serve"
  lb="$(bench_loadavg)"
  svc_start "$run/spool" "$run/config.json" "$BN_MESHES" "$run/out" "$run/serve.log"
  svc_wait_terminal "$run/spool" "$jobs" "$SVC_RUN_TIMEOUT"
  t0="$SVC_T0_NS" t1="$SVC_T1_NS" wait_status="$SVC_WAIT"
  cpu_s="$(svc_proc_cpu_s "$SVC_PID")"
  svc_stop
  la="$(bench_loadavg)"
  python3 "$SVC_UTIL" analyze "$run/spool" "$run/serve.log" "$outdir/jobs" "$t0" "$t1" "$wait_status" \
    "$SVC_RC" "$run/summary.json" concurrency="$c" threads="$BN_THREADS" load_before="$lb" load_after="$la" \
    proc_cpu_s="${cpu_s:-null}"
  summaries+=("$run/summary.json")
done

cmd="$BN_BIN serve --spool SPOOL --config CONFIG.json --input-root $BN_MESHES --output-root OUT"
python3 "$SVC_UTIL" combine "$outdir/summary.json" runs "$(IFS=,; echo "${summaries[*]}")" \
  jobs="$jobs" n="$n" meshes="$meshes" command="$cmd" poll_s="$SVC_POLL_S" threads="$BN_THREADS"
svc_render >/dev/null
bench_say "wrote $outdir/summary.json and $BN_RESULTS/service.md"
