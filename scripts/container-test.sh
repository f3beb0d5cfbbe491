#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Checks the contents of the Docker image (docker/Dockerfile) without a Docker engine.
#
# Usage (as root): scripts/container-test.sh [BINARY]   (default: build/service/bluenoise)
# Environment: BLUENOISE_CONTAINER_CACHE (default build-container/), DEBIAN_MIRROR,
# DEBIAN_SECURITY_MIRROR.
#
# It builds the final stage of docker/Dockerfile by hand: a debootstrap minbase bookworm root
# filesystem (the base of debian:bookworm-slim), then the stage's own RUN and COPY lines run in
# a chroot (so the runtime package list docker/runtime-packages.txt and the user creation are
# the Dockerfile's, not a copy), then the built binary where COPY --from=build puts it. That
# rootfs is cached under build-container/, keyed by the sha256 of the package list and of those
# instructions. It then runs the image's ENTRYPOINT + CMD as the image's USER, with tini as PID
# 1 of a new PID namespace and a fresh tmpfs mounted on the VOLUME (a mount of its own, like a
# Docker volume), drops a job, runs the HEALTHCHECK, stops it with the STOPSIGNAL and checks
# the drain, then checks that a spool the user cannot write is refused with exit 73.
# Every check prints PASS or FAIL; the exit status is non-zero if any failed.
# What it cannot check: the build stage and `docker build` itself, the engine's volume
# copy-up, the HEALTHCHECK timing options and the engine's stop grace period.
# shellcheck disable=SC2016  # the eval'd conditions are single-quoted on purpose: run later
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dockerfile="$root/docker/Dockerfile"
packages="$root/docker/runtime-packages.txt"
binary="$(realpath -m "${1:-$root/build/service/bluenoise}")"
mirror="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
cache="$(realpath -m "${BLUENOISE_CONTAINER_CACHE:-$root/build-container}")"
image_path="/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
started=$SECONDS

passed=0
failed=0
pass() { echo "PASS: $*"; passed=$((passed + 1)); }
fail() { echo "FAIL: $*"; failed=$((failed + 1)); }
check() {  # check DESCRIPTION COMMAND...: PASS if the command succeeds
  local what="$1"
  shift
  if "$@"; then pass "$what"; else fail "$what"; fi
}
die() {
  echo "FAIL: $*"
  echo "$passed passed, $((failed + 1)) failed"
  finished=1
  exit 1
}
# wait_for SECONDS COMMAND...: polls the command every 0.1 s until it succeeds or time is up.
wait_for() {
  local deadline=$((SECONDS + $1))
  shift
  until "$@"; do
    [ $SECONDS -lt $deadline ] || return 1
    sleep 0.1
  done
}

[ "$(id -u)" -eq 0 ] || die "must run as root (debootstrap, chroot, unshare)"
[ -x "$binary" ] || die "no binary at $binary (build it, or pass its path)"

# --- The Dockerfile's final stage -----------------------------------------------------------
# Instructions one per line (continuations joined, comments dropped), from the last FROM on.
final_stage() {
  awk '
    /^[[:space:]]*#/ { next }
    { line = line $0 }
    /\\[[:space:]]*$/ { sub(/\\[[:space:]]*$/, "", line); next }
    { if (line ~ /[^[:space:]]/) print line; line = "" }
  ' "$dockerfile" | awk '/^FROM[[:space:]]/ { n = 0; delete lines; next } { lines[n++] = $0 }
                         END { for (i = 0; i < n; i++) print lines[i] }'
}
# The words of a JSON array of plain strings, one per line ("CMD [\"a\", \"b\"]" -> a, b).
json_words() {
  sed -e 's/^[^[]*\[//' -e 's/\][[:space:]]*$//' <<<"$1" | tr ',' '\n' |
    sed -e 's/^[[:space:]]*"//' -e 's/"[[:space:]]*$//'
}
mapfile -t stage < <(final_stage)
[ "${#stage[@]}" -gt 0 ] || die "no final stage in $dockerfile"
setup=()  # RUN / COPY-from-context / WORKDIR before the binary: the cached part
binary_dest="" user="root" workdir="/" volume="" stopsignal="" entrypoint=() cmd=() health=()
for instruction in "${stage[@]}"; do
  read -r keyword args <<<"$instruction"
  case "$keyword" in
    WORKDIR)
      workdir="$args"
      [ -n "$binary_dest" ] || setup+=("$instruction")
      ;;
    RUN | COPY)
      if [[ $keyword == COPY && $args == --from=build* ]]; then
        read -r _ _ binary_dest <<<"$args"
      elif [ -n "$binary_dest" ]; then
        die "Dockerfile: $keyword after COPY --from=build is not replayed by this script"
      elif [[ $keyword == RUN && $args == \[* ]]; then
        die "Dockerfile: exec-form RUN is not replayed by this script"
      else
        setup+=("$instruction")
      fi
      ;;
    USER) user="$args" ;;
    VOLUME) volume="$args" ;;
    STOPSIGNAL) stopsignal="$args" ;;
    ENTRYPOINT) mapfile -t entrypoint < <(json_words "$args") ;;
    CMD) mapfile -t cmd < <(json_words "$args") ;;
    HEALTHCHECK) mapfile -t health < <(json_words "${args#*CMD }") ;;
    LABEL | EXPOSE | ENV | ARG) die "Dockerfile: $keyword is not replayed by this script" ;;
    *) die "Dockerfile: unknown instruction $keyword" ;;
  esac
done
[ -n "$binary_dest" ] || die "Dockerfile: no COPY --from=build of the binary"
if [ "${#entrypoint[@]}" -eq 0 ] || [ "${#cmd[@]}" -eq 0 ] || [ "${#health[@]}" -eq 0 ]; then
  die "Dockerfile: ENTRYPOINT, CMD and HEALTHCHECK CMD must be JSON arrays"
fi
check "Dockerfile: USER is 10001:10001 (got '$user')" [ "$user" = "10001:10001" ]
check "Dockerfile: VOLUME is /spool (got '$volume')" [ "$volume" = "/spool" ]
check "Dockerfile: STOPSIGNAL is SIGTERM (got '$stopsignal')" [ "$stopsignal" = "SIGTERM" ]
check "Dockerfile: ENTRYPOINT is tini -- $binary_dest (got '${entrypoint[*]}')" \
  eval '[ "${entrypoint[*]}" = "/usr/bin/tini -- $binary_dest" ]'
check "Dockerfile: the package list is read from docker/runtime-packages.txt" \
  grep -q 'COPY docker/runtime-packages.txt' "$dockerfile"

# --- The cached rootfs: debootstrap + the setup instructions --------------------------------
key="$( (cat "$packages" && printf '%s\n' "${setup[@]}" "$mirror") | sha256sum | cut -c1-16)"
rootfs="$(realpath -m "$cache/rootfs-$key")"
pristine_spool="$cache/spool-$key"  # the image's /spool, the content of a new volume

mounted_under() { grep -q " $1[/ ]" /proc/mounts; }
unmount_under() {  # every mount below $1, deepest first
  local m
  awk -v r="$1" '$2 == r || index($2, r "/") == 1 { print $2 }' /proc/mounts | sort -r |
    while read -r m; do umount -l "$m" || true; done
}
service_pid="" tini_pid=""
# kill_container: SIGKILL to the namespace's PID 1 (the kernel then kills all in it) and to
# unshare (unshare --kill-child would not reach tini: chroot --userspec clears the death signal).
kill_container() {
  [ -z "$tini_pid" ] || kill -KILL "$tini_pid" 2>/dev/null || true
  [ -z "$service_pid" ] || kill -KILL "$service_pid" 2>/dev/null || true
}
finished=""
cleanup() {
  kill_container
  if [ -z "$finished" ]; then  # set -e stopped the script: still say so in the summary
    echo "FAIL: the script stopped early (see the error above)"
    echo "$passed passed, $((failed + 1)) failed"
  fi
  [ -z "${rootfs:-}" ] || unmount_under "$rootfs"
}
trap cleanup EXIT
trap "exit 130" INT TERM

# run_step INSTRUCTION: one RUN / COPY / WORKDIR of the final stage, replayed in the chroot.
step_workdir=/
run_step() {
  local keyword args src dest
  read -r keyword args <<<"$1"
  case "$keyword" in
    WORKDIR)
      mkdir -p "$rootfs$args"
      step_workdir="$args"
      ;;
    COPY)
      read -r src dest <<<"$args"
      mkdir -p "$(dirname "$rootfs$dest")"
      cp -a "$root/$src" "$rootfs$dest"
      ;;
    RUN)
      echo "  RUN ${args:0:90}..."
      chroot "$rootfs" /usr/bin/env -i PATH="$image_path" HOME=/root /bin/sh -c \
        'cd "$1" && eval "$2"' sh "$step_workdir" "$args"
      ;;
  esac
}

build_rootfs() {
  command -v debootstrap >/dev/null || {
    echo "installing debootstrap"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
      --no-install-recommends debootstrap debian-archive-keyring >/dev/null
  }
  local old
  for old in "$cache"/rootfs-*; do  # stale keys, and a half-built one of this key
    [ -e "$old" ] || continue
    unmount_under "$old"
    mounted_under "$old" && die "$old still has mounts; not removing it"
    rm -rf "$old" "$cache/spool-${old##*/rootfs-}" "$old.ok"
  done
  mkdir -p "$cache/debs"
  echo "debootstrap --variant=minbase bookworm $rootfs $mirror (log: $cache/debootstrap.log)"
  debootstrap --variant=minbase --cache-dir="$cache/debs" bookworm "$rootfs" "$mirror" \
    >"$cache/debootstrap.log" 2>&1 ||
    die "debootstrap failed; see $cache/debootstrap.log"
  # The apt sources of debian:bookworm-slim (updates and security too).
  rm -f "$rootfs/etc/apt/sources.list"
  cat >"$rootfs/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: $mirror
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: ${DEBIAN_SECURITY_MIRROR:-http://deb.debian.org/debian-security}
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  cp /etc/resolv.conf "$rootfs/etc/resolv.conf"
  mount -t proc proc "$rootfs/proc"
  local step
  for step in "${setup[@]}"; do
    run_step "$step" >>"$cache/setup.log" 2>&1 || {
      tail -20 "$cache/setup.log"
      die "Dockerfile step failed in the chroot: $step"
    }
  done
  umount "$rootfs/proc"
  rm -rf "$pristine_spool"
  cp -a "$rootfs$volume" "$pristine_spool"
  touch "$rootfs.ok"
}

if [ -e "$rootfs.ok" ]; then
  echo "using the cached rootfs $rootfs"
else
  build_rootfs
fi
echo "rootfs ready after $((SECONDS - started)) s"

install -m 0755 "$binary" "$rootfs$binary_dest"
uid="${user%%:*}" gid="${user##*:}"
check "the image has user 'bluenoise' with UID/GID $uid:$gid" \
  [ "$(chroot "$rootfs" getent passwd bluenoise | cut -d: -f3,4)" = "$uid:$gid" ]
ldd_out="$(chroot "$rootfs" ldd "$binary_dest" 2>&1)" || true
check "ldd: every shared library of the binary is in the image" \
  eval '[ -n "$ldd_out" ] && ! grep -q "not found" <<<"$ldd_out"'
grep "not found" <<<"$ldd_out" || true
check "the binary runs in the image as $user (--version)" \
  chroot --userspec="$user" "$rootfs" "$binary_dest" --version

# --- Running the container ------------------------------------------------------------------
run="$cache/run"
rm -rf "$run"
mkdir -p "$run"
spool="$rootfs$volume"

# mount_volume MODE UID: a fresh tmpfs on the VOLUME, a filesystem of its own like a volume.
mount_volume() {
  ! mountpoint -q "$spool" || umount "$spool"
  mount -t tmpfs -o "size=512m,mode=$1,uid=$2,gid=$2" bluenoise-spool "$spool"
}
# start_container LOG: ENTRYPOINT + CMD as USER in WORKDIR, in a new PID namespace (tini is
# PID 1) with its own /proc, in the background; sets service_pid (the unshare process) and
# tini_pid (its child, the container's PID 1, as the host sees it).
start_container() {
  unshare --pid --fork --mount-proc="$rootfs/proc" \
    chroot --userspec="$user" "$rootfs" /usr/bin/env -i PATH="$image_path" HOME=/nonexistent \
    /bin/sh -c 'cd "$0" && exec "$@"' "$workdir" "${entrypoint[@]}" "${cmd[@]}" 2>"$1" &
  service_pid=$!
  tini_pid=""
  wait_for 10 eval '[ -n "$(first_child "$service_pid")" ] || exited "$service_pid"' || true
  tini_pid="$(first_child "$service_pid")"
}
# reap_container: the exit status of the container (unshare passes on tini's, tini the
# service's), killing it first if it is still running.
reap_container() {
  exited "$service_pid" || kill_container
  container_status=0
  wait "$service_pid" || container_status=$?
  service_pid="" tini_pid=""
}
children() { cat "/proc/$1/task/$1/children" 2>/dev/null || true; }
first_child() { local c; c="$(children "$1")"; echo "${c%% *}"; }
ns_pid() { awk '/^NSpid:/ { print $NF }' "/proc/$1/status"; }
uid_of() { awk '/^Uid:/ { print $2 }' "/proc/$1/status"; }
cmdline() { tr '\0' ' ' <"/proc/$1/cmdline"; }
state_is() { grep -Eq "\"state\"[[:space:]]*:[[:space:]]*\"$1\"" "$spool/status.json" 2>/dev/null; }
in_dir() { [ -e "$spool/$1/$2" ]; }
exited() { ! kill -0 "$1" 2>/dev/null; }
# drop_job NAME MESH SAMPLING: a producer writes a dot-file, then renames the complete job in.
drop_job() {
  cat >"$spool/inbox/.$1.tmp" <<EOF
{ "schema_version": 1, "job_id": "$1", "input": { "mesh": "$2" },
  "sampling": { $3 }, "outputs": { "samples": "$1/samples.ply" } }
EOF
  chown "$user" "$spool/inbox/.$1.tmp"
  mv "$spool/inbox/.$1.tmp" "$spool/inbox/$1.json"
}

echo "== the service as the image runs it: ${entrypoint[*]} ${cmd[*]}"
mount_volume 0750 "$uid"
cp -a "$pristine_spool/." "$spool/"
chown "$user" "$spool"
for shape in cube sphere; do
  check "bluenoise generate $shape, as $user, into $volume/inputs" \
    chroot --userspec="$user" "$rootfs" "$binary_dest" generate "$shape" \
    -o "$volume/inputs/$shape.ply"
done
start_container "$run/service.log"
wait_for 10 eval '[ -n "$(first_child "${tini_pid:-0}")" ]' || true
bluenoise_pid="$(first_child "${tini_pid:-0}")"
if [ -n "$tini_pid" ] && [ -n "$bluenoise_pid" ]; then
  check "PID 1 of the container is tini ($(cmdline "$tini_pid"))" \
    eval '[ "$(ns_pid "$tini_pid")" = 1 ] && [[ "$(cmdline "$tini_pid")" == "${entrypoint[0]} "* ]]'
  check "the service is tini's child, runs as UID $uid, in the rootfs" \
    eval '[[ "$(cmdline "$bluenoise_pid")" == "${entrypoint[2]} ${cmd[*]} " ]] &&
      [ "$(uid_of "$bluenoise_pid")" = "$uid" ] &&
      [ "$(readlink "/proc/$bluenoise_pid/root")" = "$rootfs" ]'
else
  fail "the container's processes (tini=$tini_pid, bluenoise=$bluenoise_pid) did not start"
fi
check "status.json says running" wait_for 20 state_is running
health_status=0
health_out="$(chroot --userspec="$user" "$rootfs" "${health[@]}" 2>&1)" || health_status=$?
check "the HEALTHCHECK command exits 0 (got $health_status: $health_out)" [ "$health_status" -eq 0 ]

check "job cube-300 renamed into inbox/" drop_job cube-300 cube.ply '"target_samples": 300, "seed": 1'
# Waits end early if the container died (its log is then the thing to read).
wait_for 60 eval 'in_dir "done" cube-300.json || exited "$service_pid"' || true
check "job cube-300 reaches done/ within 60 s" in_dir "done" cube-300.json
check "its result says succeeded" \
  grep -Eq '"status"[[:space:]]*:[[:space:]]*"succeeded"' "$spool/results/cube-300.json"
check "its samples are in the output root, owned by UID $uid" \
  eval '[ -s "$spool/outputs/cube-300/samples.ply" ] &&
    [ "$(stat -c %u "$spool/outputs/cube-300/samples.ply")" = "$uid" ]'
if command -v python3 >/dev/null && python3 -c 'import jsonschema' 2>/dev/null; then
  check "the result validates against config/result.schema.json" \
    python3 "$root/tests/validate_json_schema.py" "$root/config/result.schema.json" \
    "$spool/results/cube-300.json"
else
  echo "SKIP: result schema validation (python3-jsonschema is not installed)"
fi

# A job still running at SIGTERM: it finishes within the drain timeout or is released. Its
# time is in dart throwing (~4 s here), which polls the cancel flag; subdivision and
# classification do not, so SIGTERM is sent once those are over (their log lines).
check "job sphere-drain renamed into inbox/" drop_job sphere-drain sphere.ply \
  '"target_samples": 1000000, "features": false, "subdivision": 5, "seed": 1'
claimed() { compgen -G "$spool/claimed/*/sphere-drain.json" >/dev/null; }
sampling() { grep -q '"job":"sphere-drain.json".*"stage":"classify"' "$run/service.log"; }
wait_for 60 eval '(claimed && sampling) || exited "$service_pid"' || true
check "job sphere-drain is claimed and reaches dart throwing" eval 'claimed && sampling'
drain_timeout_s=8  # config/service.json: the image's CMD has no --config
kill -s "${stopsignal#SIG}" "${tini_pid:-$service_pid}" 2>/dev/null || true  # docker stop
check "after $stopsignal to tini the service exits within drain_timeout_s + 4 s" \
  wait_for $((drain_timeout_s + 4)) exited "$service_pid"
reap_container
check "its exit status (through tini and unshare) is 0 (got $container_status)" \
  [ "$container_status" -eq 0 ]
check "status.json says stopped" state_is stopped
check "tini forwarded SIGTERM: the service logged 'draining'" \
  grep -q '"event":"draining".*"signal":"Terminated"' "$run/service.log"
drained="$(grep -o '"event":"job_\(committed\|released\)","job":"sphere-drain.json"' \
  "$run/service.log" || true)"
check "the running job was drained (${drained:-neither committed nor released}): in done/ or back in inbox/, not left claimed" \
  eval '(in_dir "done" sphere-drain.json || in_dir inbox sphere-drain.json) && ! claimed'
check "the log has the 'stopped' event" grep -q '"stopped"' "$run/service.log"
check "tini did not warn that it is not PID 1" eval '! grep -qi "not running as PID 1" "$run/service.log"'

echo "== a spool volume the user cannot write (owned by root, mode 0755)"
mount_volume 0755 0
start_container "$run/unwritable.log"
check "the service exits within 15 s" wait_for 15 exited "$service_pid"
reap_container
check "its exit status is 73 (got $container_status)" [ "$container_status" -eq 73 ]
check "it logs start_failed naming the spool: $(head -c 300 "$run/unwritable.log")" \
  grep -q '"start_failed".*"/spool"' "$run/unwritable.log"
umount "$spool"

echo "== the same image started as root (docker run --user 0) without --allow-root"
mount_volume 0755 0
root_status=0
chroot "$rootfs" /usr/bin/env -i PATH="$image_path" "$binary_dest" serve --spool "$volume" \
  2>"$run/root.log" || root_status=$?
check "the service refuses to run as root: exit 64 (got $root_status)" [ "$root_status" -eq 64 ]
check "it says why: $(head -c 300 "$run/root.log")" grep -q 'refusing to run as root' "$run/root.log"
check "it created nothing in the spool" eval '[ -z "$(ls -A "$spool")" ]'
umount "$spool"

finished=1
echo "container-test: $((SECONDS - started)) s; logs in $run/"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
