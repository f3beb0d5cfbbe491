# SPDX-License-Identifier: MIT
# Shared helpers for the bench/run_*.sh drivers. Source it; it does not run anything itself.
#
# Environment (all optional):
#   BLUENOISE_BUILD    build directory                 (default <repo>/build)
#   BLUENOISE_BIN      the bluenoise CLI               (default $BLUENOISE_BUILD/service/bluenoise)
#   BLUENOISE_QUALITY  the quality tool                (default $BLUENOISE_BUILD/bench/bluenoise-quality)
#   BLUENOISE_REFINE   the refine tool                 (default $BLUENOISE_BUILD/bench/bluenoise-refine)
#   BLUENOISE_MESHES   the shared meshes               (default <repo>/../shared/meshes)
#   BENCH_THREADS      --threads passed to bluenoise   (default 2: at most 2 cores)
#   BENCH_TIMEOUT      seconds per command             (default 1800)
#   BENCH_RESULTS      where the Markdown results go   (default <repo>/bench/results)

bench_here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bench_repo="$(cd "$bench_here/.." && pwd)"
bench_build="${BLUENOISE_BUILD:-$bench_repo/build}"
BN_BIN="${BLUENOISE_BIN:-$bench_build/service/bluenoise}"
BN_QUALITY="${BLUENOISE_QUALITY:-$bench_build/bench/bluenoise-quality}"
BN_REFINE="${BLUENOISE_REFINE:-$bench_build/bench/bluenoise-refine}"
BN_MESHES="$(realpath -m "${BLUENOISE_MESHES:-$bench_repo/../shared/meshes}")"
BN_THREADS="${BENCH_THREADS:-2}"
BN_TIMEOUT="${BENCH_TIMEOUT:-1800}"
BN_RESULTS="${BENCH_RESULTS:-$bench_here/results}"
BN_UTIL="$bench_here/bench_util.py"

bench_say() { echo "[$(basename "$0")] $*" >&2; }

bench_require_bin() {
  if [[ ! -x "$BN_BIN" ]]; then
    bench_say "bluenoise binary not found at $BN_BIN (build with: ninja -C $bench_build -j2, or set BLUENOISE_BIN)"
    exit 66
  fi
}

bench_loadavg() { cut -d' ' -f1-3 /proc/loadavg; }

# bench_run TSV CASE RUN LOG REPORT -- COMMAND...
# Runs COMMAND once under `timeout`, measures its wall time with date +%s%N and its maximum
# RSS with /usr/bin/time (when installed), and appends one tab-separated line
#   case run rc wall_ms maxrss_kb report log command
# to TSV. Never fails: a failed command is a line with its non-zero rc.
bench_run() {
  local tsv="$1" case="$2" run="$3" log="$4" report="$5"
  shift 6
  local rssf="$log.maxrss" rc=0 t0 t1 rss=""
  rm -f "$rssf"
  [[ -n "$report" ]] && rm -f "$report"
  t0=$(date +%s%N)
  if [[ -x /usr/bin/time ]]; then
    timeout "$BN_TIMEOUT" /usr/bin/time -f '%M' -o "$rssf" "$@" >"$log" 2>&1 || rc=$?
  else
    timeout "$BN_TIMEOUT" "$@" >"$log" 2>&1 || rc=$?
  fi
  t1=$(date +%s%N)
  if [[ -s "$rssf" ]]; then rss="$(grep -E '^[0-9]+$' "$rssf" | tail -1 || true)"; fi
  local wall
  wall="$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", (b - a) / 1e6 }')"
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$case" "$run" "$rc" "$wall" "$rss" "$report" "$log" "$*" >>"$tsv"
  if ((rc != 0)); then
    bench_say "FAILED ($rc): $case run $run: $* (log: $log)"
  fi
  return 0
}
