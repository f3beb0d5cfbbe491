#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# All service benchmarks in one go, then bench/results/service.md:
#   run_service_throughput.sh  500 jobs, max_concurrent_jobs 1 then 2          (~5 min here)
#   run_service_overhead.sh    service vs library per job, ABBA + fsync round  (~10 min)
#   run_service_paced.sh       100 jobs at 3 jobs/s, max_concurrent_jobs 2     (~40 s)
#   run_service_soak.sh        2000 cube jobs, RSS and fds                     (~3 min)
#
#   bench/run_service.sh [STEP...]      (default: throughput overhead paced soak)
#
# The binaries are copied to $SVC_OUT/bin first (their SHA-256 goes into the results), so a
# rebuild by someone else during the runs cannot mix two builds. Environment: see
# bench_common.sh, service_common.sh and each script.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"
source "$bench_here/service_common.sh"

steps=("$@")
((${#steps[@]})) || steps=(throughput overhead paced soak)
bench_require_bin
svc_require_direct
mkdir -p "$SVC_OUT/bin"
cp "$BN_BIN" "$SVC_OUT/bin/bluenoise"
cp "$BN_DIRECT" "$SVC_OUT/bin/bluenoise-direct"
export BLUENOISE_BIN="$SVC_OUT/bin/bluenoise" BLUENOISE_DIRECT="$SVC_OUT/bin/bluenoise-direct" SVC_OUT
(cd "$SVC_OUT/bin" && sha256sum bluenoise bluenoise-direct >SHA256SUMS)
{
  echo "started $(date -Iseconds)"
  echo "nproc $(nproc)"
  echo "loadavg_before $(bench_loadavg)"
  echo "git $(git -C "$bench_repo" rev-parse --short HEAD) $(git -C "$bench_repo" status --porcelain --untracked-files=no | wc -l) modified tracked files"
  echo "copied from $BN_BIN and $BN_DIRECT"
} >"$SVC_OUT/driver.txt"
for s in "${steps[@]}"; do
  bench_say "=== $s ==="
  "$bench_here/run_service_$s.sh"
done
echo "loadavg_after $(bench_loadavg)" >>"$SVC_OUT/driver.txt"
echo "finished $(date -Iseconds)" >>"$SVC_OUT/driver.txt"
svc_render >/dev/null
bench_say "wrote $BN_RESULTS/service.md"
