#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Per-job overhead of `bluenoise serve` (max_concurrent_jobs 1) over calling the library directly
# (bench/direct_main.cpp: sample_file + samples_ply_bytes + write) for the same job files in the
# same order. Rounds run in the order OVERHEAD_ORDER (default ABBA: direct service service direct)
# so that a drift of the shared machine's load cancels; then, with OVERHEAD_FSYNC=1, one more
# direct round that writes durably (temp file, fsync, rename, directory fsync) like the service.
#
#   bench/run_service_overhead.sh [OUTDIR]     (default $SVC_OUT/overhead)
#
# Environment: see bench_common.sh and service_common.sh; OVERHEAD_JOBS (500), SVC_N (1000),
# SVC_MESHES (socket.off,fandisk.obj), OVERHEAD_ORDER ("direct service service direct"),
# OVERHEAD_FSYNC (1).
# Writes OUTDIR/summary.json, OUTDIR/round<K>-<kind>/... and re-renders bench/results/service.md.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"
source "$bench_here/service_common.sh"

outdir="${1:-$SVC_OUT/overhead}"
jobs="${OVERHEAD_JOBS:-500}"
n="${SVC_N:-1000}"
meshes="${SVC_MESHES:-socket.off,fandisk.obj}"
read -r -a order <<<"${OVERHEAD_ORDER:-direct service service direct}"
add_fsync="${OVERHEAD_FSYNC:-1}"
((add_fsync)) && order+=(direct-fsync)
bench_require_bin
svc_require_direct
svc_install_trap
rm -rf "$outdir"
mkdir -p "$outdir" "$BN_RESULTS"
outdir="$(cd "$outdir" && pwd)"

python3 "$SVC_UTIL" jobs "$outdir/jobs" "$jobs" "$meshes" "$n"
python3 "$SVC_UTIL" fsyncprobe "$outdir/probe" 200 "$outdir/fsync_before.json"
summaries=()
first_service="" first_direct=""
k=0
for kind in "${order[@]}"; do
  k=$((k + 1))
  run="$outdir/round$k-$kind"
  mkdir -p "$run/out"
  lb="$(bench_loadavg)"
  case "$kind" in
    service)
      mkdir -p "$run/spool/inbox"
      svc_write_config "$run/config.json" 1 "$BN_THREADS"
      python3 "$SVC_UTIL" submit "$run/spool" "$outdir/jobs"
      svc_start "$run/spool" "$run/config.json" "$BN_MESHES" "$run/out" "$run/serve.log"
      svc_wait_terminal "$run/spool" "$jobs" "$SVC_RUN_TIMEOUT"
      t0="$SVC_T0_NS" t1="$SVC_T1_NS" wait_status="$SVC_WAIT"
      svc_stop
      la="$(bench_loadavg)"
      python3 "$SVC_UTIL" analyze "$run/spool" "$run/serve.log" "$outdir/jobs" "$t0" "$t1" \
        "$wait_status" "$SVC_RC" "$run/summary.json" kind=service round="$k" concurrency=1 \
        threads="$BN_THREADS" load_before="$lb" load_after="$la"
      [[ -z "$first_service" ]] && first_service="$run/out"
      ;;
    direct | direct-fsync)
      flag=()
      [[ "$kind" == direct-fsync ]] && flag=(--fsync)
      bench_say "round $k: $kind, $jobs jobs"
      rc=0
      timeout "$SVC_RUN_TIMEOUT" "$BN_DIRECT" "$outdir/jobs" --input-root "$BN_MESHES" \
        --output-root "$run/out" --threads "$BN_THREADS" "${flag[@]}" --tsv "$run/direct.tsv" \
        2>"$run/direct.stderr" || rc=$?
      la="$(bench_loadavg)"
      ((rc != 0)) && bench_say "bluenoise-direct failed ($rc): $(tail -1 "$run/direct.stderr")"
      python3 "$SVC_UTIL" direct "$run/direct.tsv" "$run/direct.stderr" "$run/summary.json" \
        kind=direct round="$k" rc="$rc" fsync="$([[ "$kind" == direct-fsync ]] && echo true || echo false)" \
        load_before="$lb" load_after="$la"
      [[ -z "$first_direct" && "$kind" == direct ]] && first_direct="$run/out"
      ;;
    *) bench_say "unknown round kind '$kind'"; exit 64 ;;
  esac
  summaries+=("$run/summary.json")
done

python3 "$SVC_UTIL" fsyncprobe "$outdir/probe" 200 "$outdir/fsync_after.json"

# Syscalls per job (untimed): serve under `strace -f -c` on the first OVERHEAD_STRACE_JOBS jobs.
strace_jobs="${OVERHEAD_STRACE_JOBS:-20}"
strace_json=""
if command -v strace >/dev/null && ((strace_jobs > 0)); then
  run="$outdir/strace"
  mkdir -p "$run/spool/inbox" "$run/out" "$run/jobs"
  for f in $(ls "$outdir/jobs" | head -n "$strace_jobs"); do cp "$outdir/jobs/$f" "$run/jobs/"; done
  svc_write_config "$run/config.json" 1 "$BN_THREADS"
  python3 "$SVC_UTIL" submit "$run/spool" "$run/jobs"
  strace -f -c -o "$run/strace.txt" -e trace=fsync,fdatasync,rename,renameat2,mkdir,openat,statfs,getdents64,unlinkat,write,read \
    "$BN_BIN" serve --spool "$run/spool" --config "$run/config.json" --input-root "$BN_MESHES" \
    --output-root "$run/out" "${SVC_ROOT_FLAG[@]}" 2>"$run/serve.log" &
  strace_pid=$!
  SVC_PID=""
  for ((i = 0; i < 50; i++)); do SVC_PID="$(pgrep -P "$strace_pid" || true)"; [[ -n "$SVC_PID" ]] && break; sleep 0.1; done
  svc_wait_terminal "$run/spool" "$strace_jobs" 600
  svc_stop            # SIGTERM to bluenoise (the tracee); strace then prints its table and exits
  wait "$strace_pid" || true
  python3 "$SVC_UTIL" stracecounts "$run/strace.txt" "$strace_jobs" "$run/summary.json"
  strace_json="$run/summary.json"
fi

identical="not checked"
if [[ -n "$first_service" && -n "$first_direct" ]]; then
  same=0 differ=0
  for f in "$outdir"/jobs/*.json; do
    id="$(basename "$f" .json)"
    if cmp -s "$first_service/$id/samples.ply" "$first_direct/$id/samples.ply"; then
      same=$((same + 1))
    else
      differ=$((differ + 1))
    fi
  done
  if ((differ == 0)); then identical="yes, $same of $same"; else identical="NO: $differ of $((same + differ)) differ"; fi
fi

python3 "$SVC_UTIL" combine "$outdir/summary.json" rounds "$(IFS=,; echo "${summaries[*]}")" \
  jobs="$jobs" n="$n" meshes="$meshes" threads="$BN_THREADS" outputs_identical="$identical" \
  fsync_before="$(cat "$outdir/fsync_before.json")" fsync_after="$(cat "$outdir/fsync_after.json")" \
  strace="$([[ -n "$strace_json" ]] && cat "$strace_json" || echo null)" \
  command_service="$BN_BIN serve --spool SPOOL --config CONFIG.json (max_concurrent_jobs 1, threads $BN_THREADS) --input-root $BN_MESHES --output-root OUT" \
  command_direct="$BN_DIRECT JOBS_DIR --input-root $BN_MESHES --output-root OUT --threads $BN_THREADS --tsv TSV [--fsync]"
svc_render >/dev/null
bench_say "wrote $outdir/summary.json and $BN_RESULTS/service.md"
