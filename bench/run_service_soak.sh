#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Nothing grows without bound: SOAK_JOBS (2000) small jobs (the generated cube, N = SOAK_N = 100,
# distinct seeds) through one `bluenoise serve` (max_concurrent_jobs SOAK_CONCURRENCY = 2), fed in
# batches of SOAK_BATCH (200) whenever fewer than SOAK_LOW (100) wait in the inbox, so the service
# never idles. Records VmRSS, VmHWM, RssAnon, open fds and threads of the serve process when the
# number of settled jobs reaches each of SOAK_MARKS (200,1000,2000) and every SOAK_EVERY (10).
# Target: RSS after 2000 within 10 % of RSS after 200.
#
#   bench/run_service_soak.sh [OUTDIR]     (default $SVC_OUT/soak)
#
# Environment: see bench_common.sh and service_common.sh.
# Writes OUTDIR/summary.json, OUTDIR/{spool,out,in,serve.log,monitor.json} and re-renders
# bench/results/service.md.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"
source "$bench_here/service_common.sh"

outdir="${1:-$SVC_OUT/soak}"
jobs="${SOAK_JOBS:-2000}"
n="${SOAK_N:-100}"
c="${SOAK_CONCURRENCY:-2}"
batch="${SOAK_BATCH:-200}"
low="${SOAK_LOW:-100}"
marks="${SOAK_MARKS:-200,1000,2000}"
every="${SOAK_EVERY:-10}"
bench_require_bin
svc_install_trap
rm -rf "$outdir"
mkdir -p "$outdir/spool/inbox" "$outdir/out" "$outdir/in" "$BN_RESULTS"
outdir="$(cd "$outdir" && pwd)"

"$BN_BIN" generate cube -o "$outdir/in/cube.ply" 2>"$outdir/generate.log"
python3 "$SVC_UTIL" jobs "$outdir/jobs" "$jobs" cube.ply "$n" s
svc_write_config "$outdir/config.json" "$c" "$BN_THREADS"
lb="$(bench_loadavg)"
svc_start "$outdir/spool" "$outdir/config.json" "$outdir/in" "$outdir/out" "$outdir/serve.log"
mon_rc=0
python3 "$SVC_UTIL" soak "$outdir/spool" "$outdir/jobs" "$SVC_PID" "$outdir/monitor.json" \
  "$batch" "$low" "$marks" "$every" "$SVC_RUN_TIMEOUT" || mon_rc=$?
((mon_rc != 0)) && bench_say "the soak monitor failed ($mon_rc)"
svc_wait_terminal "$outdir/spool" "$jobs" 60
t0="$SVC_T0_NS" t1="$SVC_T1_NS" wait_status="$SVC_WAIT"
svc_stop
la="$(bench_loadavg)"
python3 "$SVC_UTIL" analyze "$outdir/spool" "$outdir/serve.log" "$outdir/jobs" "$t0" "$t1" "$wait_status" \
  "$SVC_RC" "$outdir/run.json" concurrency="$c" threads="$BN_THREADS"
python3 - "$outdir" <<'PY'
import json, sys
d = sys.argv[1]
run = json.load(open(d + "/run.json"))
run.pop("per_job", None)
json.dump({"run": run, "monitor": json.load(open(d + "/monitor.json"))}, open(d + "/parts.json", "w"))
PY
python3 "$SVC_UTIL" combine "$outdir/summary.json" parts "$outdir/parts.json" \
  jobs="$jobs" n="$n" concurrency="$c" threads="$BN_THREADS" batch="$batch" low="$low" every="$every" \
  marks="$marks" binary="$BN_BIN" load_before="$lb" load_after="$la"
python3 - "$outdir/summary.json" <<'PY'
import json, sys
p = sys.argv[1]
s = json.load(open(p))
part = s.pop("parts")[0]
s.update(part)
json.dump(s, open(p, "w"), indent=1)
PY
svc_render >/dev/null
bench_say "wrote $outdir/summary.json and $BN_RESULTS/service.md"
