#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Run the peer Poisson-disk samplers (Open3D 0.16, MeshLab 2020.09) on the benchmark
# inputs and record timings and point sets.
#
#   run_peers.sh OUTDIR [repeats=5]
#
# repeats is for Open3D (timed in-process); MeshLab runs MESHLAB_REPEATS (default 3)
# times per mode.  Environment: BUILD_DIR (default /tmp/bluenoise-peers-build),
# BLUENOISE_MESHES (default <repo>/../shared/meshes), TOOL_TIMEOUT (s, default 900).
#
# Writes OUTDIR/<tool>_<mesh>_<N>[_exact].ply, OUTDIR/peers.jsonl (one JSON line per
# measurement; failures are lines with "error"), OUTDIR/env.json (versions, machine),
# OUTDIR/meshes/icosphere.off and OUTDIR/logs/ (stderr of every run).
set -u

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
if [[ $# -lt 1 || $# -gt 2 ]]; then
  echo "usage: $0 OUTDIR [repeats=5]" >&2
  exit 64
fi
outdir="$1"
repeats="${2:-5}"
ml_repeats="${MESHLAB_REPEATS:-3}"
build="${BUILD_DIR:-/tmp/bluenoise-peers-build}"
meshes="$(realpath -m "${BLUENOISE_MESHES:-$repo/../shared/meshes}")"
tmo="${TOOL_TIMEOUT:-900}"
mkdir -p "$outdir/logs" "$outdir/meshes"
outdir="$(cd "$outdir" && pwd)"
jsonl="$outdir/peers.jsonl"
: > "$jsonl"
say() { echo "[run_peers] $*" >&2; }

# --- 1. packages (installed here, never a build dependency of the project) ---------
pkgs=(libopen3d-dev meshlab xvfb xauth cmake g++ make python3)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if ((${#missing[@]})); then
  say "installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  if ! apt-get install -y -qq --no-install-recommends "${missing[@]}" >"$outdir/logs/apt.log" 2>&1; then
    say "apt-get install failed; running apt-get update -qq and retrying"
    apt-get update -qq >>"$outdir/logs/apt.log" 2>&1
    if ! apt-get install -y -qq --no-install-recommends "${missing[@]}" >>"$outdir/logs/apt.log" 2>&1; then
      say "package installation failed, see $outdir/logs/apt.log"
      exit 69
    fi
  fi
fi

# --- 2. build open3d_poisson ------------------------------------------------------
have_open3d=1
if ! { cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release >"$outdir/logs/cmake.log" 2>&1 &&
       cmake --build "$build" -j2 >>"$outdir/logs/cmake.log" 2>&1; }; then
  say "building open3d_poisson failed, see $outdir/logs/cmake.log"
  have_open3d=0
fi
o3d="$build/open3d_poisson"

# --- 3. inputs ----------------------------------------------------------------------
ico="$outdir/meshes/icosphere.off"
python3 "$here/icosphere.py" "$ico" 5 2>"$outdir/logs/icosphere.log" || { say "icosphere.py failed"; exit 70; }

version() { dpkg-query -W -f='${Version}' "$1" 2>/dev/null || echo unknown; }
python3 - "$outdir/env.json" <<PY
import json, os, platform, sys, time
cpu = ""
try:
    cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
except Exception:
    pass
json.dump({
    "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    "host_cpu": cpu, "nproc": os.cpu_count(), "kernel": platform.release(),
    "packages": {"libopen3d-dev": "$(version libopen3d-dev)", "libopen3d0.16": "$(version libopen3d0.16)",
                 "meshlab": "$(version meshlab)", "xvfb": "$(version xvfb)"},
    "loadavg_at_start": open("/proc/loadavg").read().split()[:3],
    "open3d_repeats": int("$repeats"), "meshlab_repeats": int("$ml_repeats"),
}, open(sys.argv[1], "w"), indent=1)
PY

# --- 4. measurements ------------------------------------------------------------
# record TOOL MESHNAME N MODE -- command...   (appends exactly one JSON line)
record() {
  local tool="$1" mesh="$2" n="$3" mode="$4"; shift 5
  local suffix=""; [[ "$mode" == exact ]] && suffix="_exact"
  local ply="$outdir/${tool}_${mesh}_${n}${suffix}.ply"
  local log="$outdir/logs/${tool}_${mesh}_${n}${suffix}.stderr"
  local cmd=("$@")
  cmd=("${cmd[@]//@OUT@/$ply}")
  say "$tool $mode $mesh N=$n"
  local t0=$EPOCHREALTIME
  local stdout rc
  stdout="$(timeout "$tmo" "${cmd[@]}" 2>"$log")"
  rc=$?
  local t1=$EPOCHREALTIME
  python3 - "$tool" "$mesh" "$n" "$mode" "$ply" "$rc" "$t0" "$t1" "$log" "$stdout" >>"$jsonl" <<'PY'
import json, os, sys
tool, mesh, n, mode, ply, rc, t0, t1, log, stdout = sys.argv[1:]
rc = int(rc)
rec = None
for line in reversed(stdout.splitlines()):
    line = line.strip()
    if line.startswith("{"):
        try:
            rec = json.loads(line); break
        except ValueError:
            pass
if rec is None:
    tail = ""
    try:
        tail = [l for l in open(log, errors="replace").read().splitlines() if l.strip()][-1][:300]
    except Exception:
        pass
    why = "timeout" if rc == 124 else ("crash (signal %d)" % (rc - 128) if rc > 128 else "no JSON output")
    rec = {"tool": tool, "n": int(n), "error": "%s, exit %d: %s" % (why, rc, tail)}
rec.setdefault("mode", mode)
rec["mesh"] = mesh
rec["exit_code"] = rc
rec["process_wall_ms"] = round((float(t1) - float(t0)) * 1e3, 1)
rec["ply"] = ply if "error" not in rec and os.path.exists(ply) else None
print(json.dumps(rec))
PY
  tail -1 "$jsonl" >&2
}

declare -A path=(
  [icosphere]="$ico"
  [fandisk]="$meshes/fandisk.obj"
  [rocker-arm]="$meshes/rocker-arm.obj"
  [socket]="$meshes/socket.off"
)
cases=("icosphere 20000" "fandisk 20000" "fandisk 1000" "rocker-arm 1000" "socket 1000")

for c in "${cases[@]}"; do
  read -r mesh n <<<"$c"
  if ((have_open3d)); then
    record open3d "$mesh" "$n" single -- "$o3d" "${path[$mesh]}" "$n" @OUT@ "$repeats"
  else
    echo "{\"tool\":\"open3d\",\"mesh\":\"$mesh\",\"n\":$n,\"error\":\"open3d_poisson did not build\"}" >>"$jsonl"
  fi
  for mode in single exact; do
    record meshlab "$mesh" "$n" "$mode" -- "$here/meshlab_poisson.sh" "${path[$mesh]}" "$n" @OUT@ "$mode" "$ml_repeats"
  done
done

python3 - "$outdir/env.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d["loadavg_at_end"] = open("/proc/loadavg").read().split()[:3]
json.dump(d, open(sys.argv[1], "w"), indent=1)
PY
say "done: $(grep -c . "$jsonl") lines in $jsonl ($(grep -c '"error"' "$jsonl") with error)"
