# SPDX-License-Identifier: MIT
# Shared helpers for the bench/run_service_*.sh drivers (on top of bench_common.sh). Source it
# after bench_common.sh; it does not run anything itself.
#
# Environment (all optional, besides bench_common.sh's):
#   BLUENOISE_DIRECT   the direct-library tool (default $BLUENOISE_BUILD/bench/bluenoise-direct)
#   SVC_RUN_TIMEOUT    seconds one serve run may take before it is stopped (default 1800)
#   SVC_POLL_S         how often done/ is counted while waiting (default 0.02)
#   SVC_OUT            base folder of all service results (default /tmp/bluenoise-bench/service)
#
# One server at a time: svc_start sets SVC_PID; svc_stop (and the EXIT trap that
# svc_install_trap sets) sends it SIGTERM, waits for the drain, then SIGKILL if needed.

BN_DIRECT="${BLUENOISE_DIRECT:-$bench_build/bench/bluenoise-direct}"
SVC_RUN_TIMEOUT="${SVC_RUN_TIMEOUT:-1800}"
SVC_POLL_S="${SVC_POLL_S:-0.02}"
SVC_OUT="${SVC_OUT:-/tmp/bluenoise-bench/service}"
SVC_UTIL="$bench_here/service_util.py"
SVC_PID=""

# svc_write_config FILE MAX_CONCURRENT THREADS
svc_write_config() {
  cat >"$1" <<EOF
{"max_concurrent_jobs": $2, "threads": $3, "log_format": "json", "heartbeat_interval_s": 0.5,
 "rescan_interval_s": 1, "min_free_bytes": 0}
EOF
}

# The service refuses to run as root unless told (--allow-root); benchmarks often run as root.
SVC_ROOT_FLAG=(); [[ "$(id -u)" -eq 0 ]] && SVC_ROOT_FLAG=(--allow-root)

# svc_start SPOOL CONFIG INPUT_ROOT OUTPUT_ROOT LOG: starts `bluenoise serve` in the background
# (stderr, the JSON log, to LOG); sets SVC_PID and SVC_T0_NS (date +%s%N just before the start).
svc_start() {
  local spool="$1" cfg="$2" in="$3" out="$4" log="$5"
  SVC_T0_NS=$(date +%s%N)
  "$BN_BIN" serve --spool "$spool" --config "$cfg" --input-root "$in" --output-root "$out" \
    "${SVC_ROOT_FLAG[@]}" >"$log.stdout" 2>"$log" &
  SVC_PID=$!
  bench_say "serve started (pid $SVC_PID): spool $spool, config $(tr -d '\n' <"$cfg")"
}

# svc_stop: SIGTERM, up to 15 s for the drain, then SIGKILL. Returns serve's exit code
# (137 when it had to be killed); sets SVC_RC.
svc_stop() {
  SVC_RC=0
  [[ -z "$SVC_PID" ]] && return 0
  if kill -0 "$SVC_PID" 2>/dev/null; then
    kill -TERM "$SVC_PID" 2>/dev/null || true
    local i
    for ((i = 0; i < 150; i++)); do
      kill -0 "$SVC_PID" 2>/dev/null || break
      sleep 0.1
    done
    if kill -0 "$SVC_PID" 2>/dev/null; then
      bench_say "serve (pid $SVC_PID) did not exit 15 s after SIGTERM: SIGKILL"
      kill -KILL "$SVC_PID" 2>/dev/null || true
    fi
  fi
  wait "$SVC_PID" 2>/dev/null || SVC_RC=$?
  SVC_PID=""
  return 0
}

svc_install_trap() {
  trap 'svc_stop' EXIT
  trap 'exit 130' INT TERM
}

# svc_now_ns: wall clock in ns without forking (bash 5's EPOCHREALTIME has microseconds).
svc_now_ns() {
  local t=$EPOCHREALTIME
  echo "${t/./}000"
}

# svc_terminal_count SPOOL: job files in done/ + failed/ + rejected/. Counted with a bash glob,
# not find | wc: the waits below poll it many times a second, and forking two processes per poll
# took CPU from the service being measured on this 2-core machine.
svc_terminal_count() {
  local -a files
  local old_nullglob
  old_nullglob=$(shopt -p nullglob)
  shopt -s nullglob
  files=("$1"/done/*.json "$1"/failed/*.json "$1"/rejected/*.json)
  eval "$old_nullglob"
  echo "${#files[@]}"
}

# svc_wait_terminal SPOOL COUNT TIMEOUT_S: polls until COUNT job files are in a terminal folder,
# the server died, or the timeout passed. Sets SVC_T1_NS (date +%s%N when the count was seen)
# and SVC_WAIT ("ok", "timeout" or "server_exited"). Only bash builtins run in the loop (the
# count, printf %(...)T, read -t as the sleep), so the wait costs the service no CPU.
svc_wait_terminal() {
  local spool="$1" want="$2" timeout_s="$3" deadline n
  local -a files
  local sleep_fd
  deadline=$((SECONDS + timeout_s))
  SVC_WAIT="ok"
  exec {sleep_fd}<> <(:)  # an fd that never has data: `read -t` on it is a builtin sleep
  shopt -s nullglob
  while :; do
    files=("$spool"/done/*.json "$spool"/failed/*.json "$spool"/rejected/*.json)
    n=${#files[@]}
    if ((n >= want)); then SVC_T1_NS=$(svc_now_ns); break; fi
    if [[ -n "$SVC_PID" ]] && ! kill -0 "$SVC_PID" 2>/dev/null; then
      SVC_WAIT="server_exited"; SVC_T1_NS=$(svc_now_ns)
      bench_say "serve exited early with $n/$want jobs settled"
      break
    fi
    if ((SECONDS > deadline)); then
      SVC_WAIT="timeout"; SVC_T1_NS=$(svc_now_ns)
      bench_say "timeout after ${timeout_s} s with $n/$want jobs settled"
      break
    fi
    read -r -t "$SVC_POLL_S" -u "$sleep_fd" || true
  done
  shopt -u nullglob
  exec {sleep_fd}>&-
  return 0
}

svc_require_direct() {
  if [[ ! -x "$BN_DIRECT" ]]; then
    bench_say "bluenoise-direct not found at $BN_DIRECT (build with: ninja -C $bench_build -j2, BLUENOISE_BUILD_BENCH=ON; or set BLUENOISE_DIRECT)"
    exit 66
  fi
}

# svc_render: rewrites bench/results/service.md from every summary under SVC_OUT.
svc_render() {
  python3 "$SVC_UTIL" render "$SVC_OUT" "$BN_RESULTS/service.md" "$bench_repo"
}

# svc_proc_cpu_s PID: user + system CPU seconds of the process so far (all its threads), or "".
svc_proc_cpu_s() {
  [[ -r "/proc/$1/stat" ]] || { echo ""; return 0; }
  awk -v hz="$(getconf CLK_TCK)" '{ sub(/^.*\) /, ""); printf "%.3f", ($12 + $13) / hz }' "/proc/$1/stat"
}
