# SPDX-License-Identifier: MIT
# Shared by the CI stage scripts (scripts/container-test.sh, scripts/slurm-test.sh), sourced:
# PASS/FAIL bookkeeping and polling.
passed=0
failed=0
pass() { echo "PASS: $*"; passed=$((passed + 1)); }
fail() { echo "FAIL: $*"; failed=$((failed + 1)); }
check() {  # check DESCRIPTION COMMAND...: PASS if the command succeeds
  local what="$1"
  shift
  if "$@"; then pass "$what"; else fail "$what"; fi
}
wait_for() {  # wait_for SECONDS COMMAND...: polls every 0.2 s until it succeeds or time is up
  local deadline=$((SECONDS + $1))
  shift
  until "$@"; do
    [ $SECONDS -lt $deadline ] || return 1
    sleep 0.2
  done
}
