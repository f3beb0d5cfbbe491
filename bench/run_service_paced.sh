#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Queue wait under a steady arrival rate: `bluenoise serve` (max_concurrent_jobs PACED_CONCURRENCY,
# default 2) runs on an empty spool; PACED_JOBS (100) jobs, socket.off and fandisk.obj at N = 1000
# alternating with distinct seeds, are renamed into inbox/ one by one at PACED_RATE (3) jobs/s on
# an absolute schedule. Reports timings_ms.queue_wait p50/p95 and the enqueued -> commit latency.
#
#   bench/run_service_paced.sh [OUTDIR]     (default $SVC_OUT/paced)
#
# Environment: see bench_common.sh and service_common.sh; PACED_JOBS, PACED_RATE,
# PACED_CONCURRENCY, SVC_N, SVC_MESHES.
# Writes OUTDIR/summary.json, OUTDIR/{spool,out,serve.log,submit.json} and re-renders
# bench/results/service.md.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"
source "$bench_here/service_common.sh"

outdir="${1:-$SVC_OUT/paced}"
jobs="${PACED_JOBS:-100}"
rate="${PACED_RATE:-3}"
c="${PACED_CONCURRENCY:-2}"
n="${SVC_N:-1000}"
meshes="${SVC_MESHES:-socket.off,fandisk.obj}"
bench_require_bin
svc_install_trap
rm -rf "$outdir"
mkdir -p "$outdir/spool/inbox" "$outdir/out" "$BN_RESULTS"
outdir="$(cd "$outdir" && pwd)"

python3 "$SVC_UTIL" jobs "$outdir/jobs" "$jobs" "$meshes" "$n" p
svc_write_config "$outdir/config.json" "$c" "$BN_THREADS"
lb="$(bench_loadavg)"
svc_start "$outdir/spool" "$outdir/config.json" "$BN_MESHES" "$outdir/out" "$outdir/serve.log"
for ((i = 0; i < 100; i++)); do [[ -f "$outdir/spool/status.json" ]] && break; sleep 0.05; done
bench_say "submitting $jobs jobs at $rate jobs/s"
timeout "$SVC_RUN_TIMEOUT" python3 "$SVC_UTIL" paced "$outdir/spool" "$outdir/jobs" "$rate" "$outdir/submit.json"
svc_wait_terminal "$outdir/spool" "$jobs" "$SVC_RUN_TIMEOUT"
t0="$SVC_T0_NS" t1="$SVC_T1_NS" wait_status="$SVC_WAIT"
svc_stop
la="$(bench_loadavg)"
ref=null
if [[ -f "$SVC_OUT/throughput/summary.json" ]]; then
  ref="$(python3 -c 'import json,sys; s=json.load(open(sys.argv[1])); print(next((r["jobs_per_s"] for r in s["runs"] if r["concurrency"]==int(sys.argv[2])), "null"))' "$SVC_OUT/throughput/summary.json" "$c")"
fi
python3 "$SVC_UTIL" analyze "$outdir/spool" "$outdir/serve.log" "$outdir/jobs" "$t0" "$t1" "$wait_status" \
  "$SVC_RC" "$outdir/summary.json" concurrency="$c" threads="$BN_THREADS" rate="$rate" n="$n" \
  meshes="$meshes" load_before="$lb" load_after="$la" submit="$(cat "$outdir/submit.json")" \
  reference_jobs_per_s="$ref" \
  command="$BN_BIN serve --spool SPOOL --config CONFIG.json (max_concurrent_jobs $c, threads $BN_THREADS) --input-root $BN_MESHES --output-root OUT"
svc_render >/dev/null
bench_say "wrote $outdir/summary.json and $BN_RESULTS/service.md"
