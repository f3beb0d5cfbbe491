#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds docker/Dockerfile with podman and checks the running container.
#
# Usage (as root): scripts/container-test.sh       Environment: BLUENOISE_IMAGE (default
# localhost/bluenoise:ci), BLUENOISE_PODMAN_CACHE (default build-podman/, scratch files),
# BLUENOISE_NO_BUILD=1 (check an image built before instead of building).
#
# First scripts/podman-setup.sh (host settings, local base images; skipped when done), then
# `podman build --format docker --pull=never` (docker format: OCI drops the HEALTHCHECK), then:
# the image's user, volume and health check; uid 10001 under tini as PID 1; a job to done/ on a
# named volume and on a bind mount, with schema-valid results and their sha256; the HEALTHCHECK
# (`podman healthcheck run`: without systemd podman schedules none); `podman stop` drains a
# running job and exits 0; a root-owned spool exits 73; `--user 0` exits 64.
# Every check prints PASS or FAIL; the exit status is non-zero if any failed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
image="${BLUENOISE_IMAGE:-localhost/bluenoise:ci}"
cache="$(realpath -m "${BLUENOISE_PODMAN_CACHE:-$root/build-podman}")"
work="$cache/run"
name=bluenoise-ci
volume=bluenoise-ci-spool
started=$SECONDS

# shellcheck source=scripts/check-lib.sh
source "$root/scripts/check-lib.sh"
finished=""
cleanup() {
  podman rm -f -t 0 "$name" "$name-bind" >/dev/null 2>&1 || true
  podman volume rm -f "$volume" >/dev/null 2>&1 || true
  if [ -z "$finished" ]; then
    echo "FAIL: the script stopped early (see the error above)"
    echo "$passed passed, $((failed + 1)) failed"
  fi
}
trap cleanup EXIT
trap "exit 130" INT TERM
[ "$(id -u)" -eq 0 ] || { echo "FAIL: must run as root (rootful podman)"; exit 1; }

bash "$root/scripts/podman-setup.sh"
echo "== podman build --format docker --pull=never -f docker/Dockerfile -t $image ."
build_started=$SECONDS
if [ -n "${BLUENOISE_NO_BUILD:-}" ] && podman image exists "$image"; then
  echo "BLUENOISE_NO_BUILD: checking $image as it is"  # re-running the checks only
else
  podman build --format docker --pull=never -f "$root/docker/Dockerfile" -t "$image" "$root" \
    >"$cache/build.log" 2>&1 || { tail -30 "$cache/build.log"; exit 1; }
fi
echo "podman build: $((SECONDS - build_started)) s, image $(podman image inspect --format \
  '{{.Size}}' "$image" | awk '{ printf "%.0f MB", $1 / 1e6 }')"
check "the build prints no useradd warning" eval '! grep -q "useradd warning" "$cache/build.log"'

inspect() { podman image inspect --format "$1" "$image"; }
check "image USER is 10001:10001" [ "$(inspect '{{.Config.User}}')" = "10001:10001" ]
check "image VOLUME is /spool" eval '[[ "$(inspect "{{.Config.Volumes}}")" == *"/spool"* ]]'
check "image STOPSIGNAL is SIGTERM" [ "$(inspect '{{.Config.StopSignal}}')" = "SIGTERM" ]
check "image ENTRYPOINT is tini -- bluenoise" \
  [ "$(inspect '{{join .Config.Entrypoint " "}}')" = "/usr/bin/tini -- /usr/local/bin/bluenoise" ]
check "image keeps the HEALTHCHECK (docker format)" \
  eval '[[ "$(inspect "{{.Config.Healthcheck}}")" == *"healthcheck --spool /spool"* ]]'
ldd_out="$(podman run --rm --entrypoint ldd "$image" /usr/local/bin/bluenoise 2>&1)" || true
check "ldd finds every shared library of the binary in the image" \
  eval '[ -n "$ldd_out" ] && ! grep -q "not found" <<<"$ldd_out"'
check "no apt lists or .debs left in the image" \
  podman run --rm --entrypoint sh "$image" -c \
  '[ -z "$(ls -A /var/lib/apt/lists 2>/dev/null | grep -v lock | grep -v partial)" ] &&
   ! ls /var/cache/apt/archives/*.deb >/dev/null 2>&1'

rm -rf "$work"
mkdir -p "$work"
podman rm -f -t 0 "$name" "$name-bind" >/dev/null 2>&1 || true
podman volume rm -f "$volume" >/dev/null 2>&1 || true

# A producer writes a dot-file, then renames the complete job in (as the image's user).
drop_job() {  # drop_job CONTAINER ID MESH SAMPLING
  printf '{ "schema_version": 1, "job_id": "%s", "input": { "mesh": "%s" },
  "sampling": { %s }, "outputs": { "samples": "%s/samples.ply" } }\n' "$2" "$3" "$4" "$2" |
    podman exec -i "$1" sh -c "cat >/spool/inbox/.$2.tmp && mv /spool/inbox/.$2.tmp /spool/inbox/$2.json"
}
in_spool() { podman exec "$1" test -e "/spool/$2"; }
running() { [ "$(podman inspect --format '{{.State.Running}}' "$1" 2>/dev/null)" = true ]; }
# check_result CONTAINER ID: the result says succeeded, matches the schema and the sha256 of
# the samples it names.
check_result() {
  local dir="$work/$1-$2"
  mkdir -p "$dir"
  podman cp "$1:/spool/results/$2.json" "$dir/result.json"
  podman cp "$1:/spool/outputs/$2/samples.ply" "$dir/samples.ply"
  check "$1: $2's result says succeeded" \
    grep -Eq '"status"[[:space:]]*:[[:space:]]*"succeeded"' "$dir/result.json"
  check "$1: $2's result matches config/result.schema.json" \
    python3 "$root/tests/validate_json_schema.py" "$root/config/result.schema.json" "$dir/result.json"
  check "$1: $2's samples have the result's sha256" \
    python3 -c 'import hashlib, json, sys
r = json.load(open(sys.argv[1])); d = open(sys.argv[2], "rb").read()
sys.exit(0 if r["outputs"][0]["sha256"] == hashlib.sha256(d).hexdigest() else 1)' \
    "$dir/result.json" "$dir/samples.ply"
}
generate() {  # generate CONTAINER SHAPE...
  local c="$1" shape
  shift
  for shape in "$@"; do
    podman exec "$c" bluenoise generate "$shape" -o "/spool/inputs/$shape.ply" 2>/dev/null
  done
}

echo "== podman run -d --name $name -v $volume:/spool $image"
podman volume create "$volume" >/dev/null
podman run -d --name "$name" -v "$volume:/spool" "$image" >/dev/null
check "status.json says running" \
  wait_for 20 podman exec "$name" grep -q '"state": *"running"' /spool/status.json
check "PID 1 is tini" eval '[[ "$(podman exec "$name" cat /proc/1/cmdline | tr "\0" " ")" == "/usr/bin/tini -- /usr/local/bin/bluenoise serve "* ]]'
service_pid="$(podman exec "$name" cat /proc/1/task/1/children | awk '{ print $1 }')"
check "the service is tini's child and runs as uid 10001" \
  eval '[ -n "$service_pid" ] &&
    podman exec "$name" grep -Eq "^Uid:[[:space:]]+10001[[:space:]]" "/proc/$service_pid/status" &&
    [[ "$(podman exec "$name" cat "/proc/$service_pid/cmdline" | tr "\0" " ")" == "/usr/local/bin/bluenoise serve "* ]]'
check "a new named volume has the image's /spool (owned by 10001)" \
  [ "$(podman exec "$name" stat -c %u:%g /spool/inputs)" = "10001:10001" ]
check "podman healthcheck run exits 0" podman healthcheck run "$name"
check "the health status is healthy" \
  [ "$(podman inspect --format '{{.State.Health.Status}}' "$name")" = healthy ]
generate "$name" cube sphere
drop_job "$name" cube-300 cube.ply '"target_samples": 300, "seed": 1'
check "job cube-300 reaches done/ on the named volume" \
  wait_for 60 in_spool "$name" done/cube-300.json
check_result "$name" cube-300

# A job still running at `podman stop`: it finishes within the drain timeout (8 s) and is
# committed, or it is released back to inbox/. Its sampling stage takes ~1-3 s here.
drop_job "$name" sphere-drain sphere.ply \
  '"target_samples": 150000, "features": false, "subdivision": 4, "seed": 1'
sampling() { podman logs "$name" 2>&1 | grep -q '"job":"sphere-drain.json".*"stage":"classify"'; }
check "job sphere-drain is claimed and reaches dart throwing" wait_for 60 sampling
stop_started=$SECONDS
podman stop -t 10 "$name" >/dev/null
stop_s=$((SECONDS - stop_started))
check "podman stop returns before its 10 s grace ends (${stop_s} s: drained, not killed)" \
  [ "$stop_s" -lt 10 ]
check "the container exited 0" [ "$(podman inspect --format '{{.State.ExitCode}}' "$name")" = 0 ]
podman logs "$name" >"$work/service.log" 2>&1
check "the service logged draining on SIGTERM (forwarded by tini)" \
  grep -q '"event":"draining".*"signal":"Terminated"' "$work/service.log"
check "the running job was committed or released, not left claimed" \
  grep -q '"event":"job_\(committed\|released\)","job":"sphere-drain.json"' "$work/service.log"
check "tini did not warn that it is not PID 1" \
  eval '! grep -qi "not running as PID 1" "$work/service.log"'
volume_dir="$(podman volume inspect --format '{{.Mountpoint}}' "$volume")"
check "status.json says stopped" grep -q '"state": *"stopped"' "$volume_dir/status.json"
podman rm "$name" >/dev/null

echo "== a bind mount owned by 10001: podman run -v DIR:/spool"
bind="$work/bind-spool"
install -d -o 10001 -g 10001 "$bind" "$bind/inputs" "$bind/outputs"
podman run -d --name "$name-bind" -v "$bind:/spool" "$image" >/dev/null
wait_for 20 test -e "$bind/status.json" || true
generate "$name-bind" cube
drop_job "$name-bind" cube-bind cube.ply '"target_samples": 200, "seed": 2'
check "job cube-bind reaches done/ on the bind mount" wait_for 60 test -e "$bind/done/cube-bind.json"
check_result "$name-bind" cube-bind
check "its samples are owned by 10001 on the host" \
  [ "$(stat -c %u "$bind/outputs/cube-bind/samples.ply")" = 10001 ]
podman stop -t 10 "$name-bind" >/dev/null
check "the bind-mount container exits 0 on podman stop" \
  [ "$(podman inspect --format '{{.State.ExitCode}}' "$name-bind")" = 0 ]
podman rm "$name-bind" >/dev/null

echo "== a spool owned by root (mode 0755)"
rootspool="$work/root-spool"
install -d -o 0 -g 0 -m 0755 "$rootspool"
status=0
timeout 60 podman run --rm -v "$rootspool:/spool" "$image" 2>"$work/unwritable.log" || status=$?
check "the container exits 73 (got $status)" [ "$status" -eq 73 ]
check "it logs start_failed naming /spool" grep -q '"start_failed".*"/spool"' "$work/unwritable.log"

echo "== podman run --user 0 (no --allow-root)"
status=0
timeout 60 podman run --rm --user 0 -v "$rootspool:/spool" "$image" 2>"$work/root.log" || status=$?
check "the service refuses to run as root: exit 64 (got $status)" [ "$status" -eq 64 ]
check "it says why" grep -q 'refusing to run as root' "$work/root.log"
check "it created nothing in the spool" eval '[ -z "$(ls -A "$rootspool")" ]'

finished=1
echo "container-test: $((SECONDS - started)) s; logs in $work/"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
