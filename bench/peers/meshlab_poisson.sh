#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Peer benchmark: MeshLab 2020.09 "Poisson-disk Sampling" (Corsini et al., TVCG 2012)
# run headless through meshlabserver under Xvfb.
#
#   meshlab_poisson.sh INPUT N OUT.ply [single|exact] [repeats=3]
#
# single: ExactNumFlag=false (one pass, radius from MeshLab's density formula; the
#         number of points it returns is NOT N, typically ~1.45 N).
# exact:  ExactNumFlag=true (MeshLab's bisection on the radius until the count is
#         within 0.5% of N).
# All other parameters are MeshLab 2020.09's defaults (listed in the generated .mlx).
#
# Timing: meshlabserver 2020.09 logs no per-filter time (only the Montecarlo
# pre-sampling step: "Generated K Montecarlo Samples (M msec)").  So ms is
#   median(wall of meshlabserver with the filter script)
# - median(wall of meshlabserver with an EMPTY filter script, same input, same -o mask)
# measured `repeats` times each, alternating, inside one Xvfb.  ms_source is
# "wall-minus-load"; the partial own timing is reported as montecarlo_ms.
#
# OBJ input is converted to OFF with obj2off.py first, because MeshLab 2020.09's OBJ
# importer aborts (assert in vcglib import_obj.h) on fandisk.obj and rocker-arm.obj.
#
# Prints one JSON line on stdout (with "error" on failure; exit code non-zero then).
# The output PLY is ASCII (-m sa): x y z float, plus an empty face element.
set -u

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [[ $# -lt 3 || $# -gt 5 ]]; then
  echo "usage: $0 INPUT N OUT.ply [single|exact] [repeats=3]" >&2
  exit 64
fi
input="$1" n="$2" out="$3" mode="${4:-single}" repeats="${5:-3}"
case "$mode" in single|exact) ;; *) echo "mode must be single or exact" >&2; exit 64 ;; esac

json_error() { # message
  python3 -c 'import json,sys; print(json.dumps({"tool":"meshlab","mode":sys.argv[1],"input":sys.argv[2],"n":int(sys.argv[3]),"error":sys.argv[4]}))' \
    "$mode" "$input" "$n" "$1"
}

for tool in meshlabserver xvfb-run python3; do
  if ! command -v "$tool" >/dev/null; then json_error "$tool not installed"; exit 69; fi
done
if [[ ! -r "$input" ]]; then json_error "input not readable"; exit 66; fi

work="$(mktemp -d /tmp/meshlab_poisson.XXXXXX)"
trap 'rm -rf "$work"' EXIT
export XDG_RUNTIME_DIR="$work/xdg"
mkdir -m 700 "$XDG_RUNTIME_DIR"

fed="$input" converted=""
case "${input,,}" in
  *.obj)
    fed="$work/$(basename "${input%.*}").off"
    if ! python3 "$here/obj2off.py" "$input" "$fed" 2>"$work/obj2off.err"; then
      json_error "obj2off conversion failed: $(tail -1 "$work/obj2off.err")"; exit 65
    fi
    converted="obj2off"
    ;;
esac

cat > "$work/measure.py" <<'PY'
import json, os, re, resource, statistics, subprocess, sys, time

mode, input_, fed, converted, n, out, repeats, work = sys.argv[1:]
n, repeats = int(n), int(repeats)
exact = mode == "exact"
with open(os.path.join(work, "display"), "w") as f:
    f.write(os.environ.get("DISPLAY", ""))

def emit(d, rc=0):
    base = {"tool": "meshlab", "version": "2020.09", "mode": mode, "input": input_, "n": n}
    base.update(d)
    if converted:
        base["converted"] = converted
    print(json.dumps(base), flush=True)
    with open(os.path.join(work, "rc"), "w") as f:
        f.write(str(rc))
    sys.exit(rc)

def bbox_diag(path):
    """Bounding-box diagonal of an OFF/PLY/OBJ vertex list (only for Radius's max)."""
    try:
        lo = [float("inf")] * 3; hi = [-float("inf")] * 3
        with open(path, errors="replace") as f:
            tokens = f.read().split()
        if tokens and tokens[0].startswith("OFF"):
            rest = tokens[1:] if tokens[0] == "OFF" else [tokens[0][3:]] + tokens[1:]
            nv = int(rest[0]); vals = rest[3:3 + 3 * nv]
            pts = [tuple(map(float, vals[i:i + 3])) for i in range(0, 3 * nv, 3)]
        else:
            return 1.0
        for p in pts:
            for k in range(3):
                lo[k] = min(lo[k], p[k]); hi[k] = max(hi[k], p[k])
        return sum((hi[k] - lo[k]) ** 2 for k in range(3)) ** 0.5
    except Exception:
        return 1.0

# Parameter names verified against meshlabserver 2020.09: it asserts
# (mainserver.cpp:614, parameterSet.size() == required.size()) unless the script
# names exactly these 12 parameters of "Poisson-disk Sampling".
params = [
    ("RichInt", "SampleNum", str(n)),
    ("RichAbsPerc", "Radius", "0"),               # 0 = derive radius from SampleNum
    ("RichInt", "MontecarloRate", "20"),
    ("RichBool", "SaveMontecarlo", "false"),
    ("RichBool", "ApproximateGeodesicDistance", "false"),
    ("RichBool", "Subsample", "false"),
    ("RichBool", "RefineFlag", "false"),
    ("RichMesh", "RefineMesh", "0"),
    ("RichBool", "BestSampleFlag", "true"),
    ("RichInt", "BestSamplePool", "10"),
    ("RichBool", "ExactNumFlag", "true" if exact else "false"),
    ("RichFloat", "RadiusVariance", "1"),
]
diag = bbox_diag(fed)
lines = ['<!DOCTYPE FilterScript>', '<FilterScript>', ' <filter name="Poisson-disk Sampling">']
for t, name, value in params:
    extra = ' min="0" max="%.9g"' % diag if t == "RichAbsPerc" else ""
    lines.append('  <Param type="%s" name="%s" value="%s"%s/>' % (t, name, value, extra))
lines += [' </filter>', '</FilterScript>', '']
script = os.path.join(work, "poisson.mlx")
with open(script, "w") as f:
    f.write("\n".join(lines))
empty = os.path.join(work, "empty.mlx")
with open(empty, "w") as f:
    f.write("<!DOCTYPE FilterScript>\n<FilterScript>\n</FilterScript>\n")
if os.environ.get("MESHLAB_KEEP_MLX"):
    import shutil; shutil.copy(script, os.environ["MESHLAB_KEEP_MLX"])

def run(script_path, out_path, log_path):
    if os.path.exists(log_path):
        os.remove(log_path)          # meshlabserver -l appends
    cmd = ["meshlabserver", "-i", fed, "-o", out_path, "-m", "sa", "-s", script_path, "-l", log_path]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace")
    t1 = time.perf_counter()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime) * 1e3
    log = open(log_path, errors="replace").read() if os.path.exists(log_path) else ""
    return p.returncode, (t1 - t0) * 1e3, cpu, p.stdout, log

def failure(what, rc, text):
    msgs = [l for l in text.splitlines() if "Assertion" in l or "rror" in l or "Abort" in l]
    detail = msgs[-1].strip() if msgs else (text.strip().splitlines() or [""])[-1]
    sig = " (signal %d)" % -rc if rc < 0 else ""
    emit({"error": "%s: meshlabserver exit %d%s: %s" % (what, rc, sig, detail[:300])}, 70)

wall, load, cpu_s, cpu_b = [], [], [], []
log = ""
base_out = os.path.join(work, "base.ply")
for r in range(repeats):
    rc, ms, cpu, text, _ = run(empty, base_out, os.path.join(work, "base.log"))
    if rc != 0:
        failure("loading the mesh (empty script)", rc, text)
    load.append(ms); cpu_b.append(cpu)
    rc, ms, cpu, text, log = run(script, out, os.path.join(work, "sample.log"))
    if rc != 0:
        failure("Poisson-disk Sampling", rc, text)
    if "Poisson Disk Sampling created" not in log:
        emit({"error": "filter did not run: " + (log.strip().splitlines() or ["empty log"])[-1][:300]}, 70)
    wall.append(ms); cpu_s.append(cpu)

created = re.findall(r"Poisson Disk Sampling created a new mesh of (\d+) points", log)
mc = re.findall(r"Generated (\d+) Montecarlo Samples \((\d+) msec\)", log)
radius = re.findall(r"expected radius of ([0-9.eE+-]+)", log)
count = int(created[-1]) if created else None
ply_count = None
try:
    with open(out, errors="replace") as f:
        for line in f:
            m = re.match(r"element vertex (\d+)", line)
            if m:
                ply_count = int(m.group(1)); break
            if line.startswith("end_header"):
                break
except OSError:
    pass
if ply_count is None:
    emit({"error": "no output PLY written"}, 73)

ms = statistics.median(wall) - statistics.median(load)
ms_min = min(wall) - min(load)
filt_cpu = statistics.median(cpu_s) - statistics.median(cpu_b)
ratio = filt_cpu / ms if ms > 0 else None
emit({
    "ms": round(ms, 3),
    "ms_source": "wall-minus-load",
    "ms_min": round(ms_min, 3),
    "wall_ms": [round(x, 3) for x in wall],
    "load_ms": [round(x, 3) for x in load],
    "count": ply_count,
    "log_count": count,
    "montecarlo_ms": int(mc[-1][1]) if mc else None,
    "montecarlo_samples": int(mc[-1][0]) if mc else None,
    "expected_radius": float(radius[-1]) if radius else None,
    "cpu_wall_ratio": round(ratio, 3) if ratio is not None else None,
    "threads": max(1, round(ratio)) if ratio else 1,
    "repeats": repeats,
    # largest meshlabserver process (the runs with the filter are the largest), whole process
    "peak_rss_bytes": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024,
    "mesh_fed": fed if not converted else os.path.basename(fed) + " (temporary, from obj2off.py)",
})
PY

# meshlabserver needs an X display (Qt xcb).  One Xvfb serves all runs of this
# measurement, so its start-up is outside every timed interval.  xvfb-run's own exit
# status is not trusted (it sometimes exits 5, "problem while cleaning up temporary
# directory", after a successful run): measure.py records its exit code itself.
xvfb-run -a -s "-screen 0 640x480x24" \
  python3 "$work/measure.py" "$mode" "$input" "$fed" "$converted" "$n" "$out" "$repeats" "$work" \
  2>"$work/xvfb.err"
xrc=$?
# When xvfb-run's clean-up fails it exits before killing its Xvfb: stop that server
# (only the one on our display, with our screen geometry) so it does not linger.
if [[ -s "$work/display" ]]; then
  dnum="$(cat "$work/display")"; dnum="${dnum#:}"; dnum="${dnum%%.*}"
  if [[ -r "/tmp/.X$dnum-lock" ]]; then
    xpid="$(tr -dc '0-9' <"/tmp/.X$dnum-lock")"
    if [[ -n "$xpid" ]] && tr '\0' ' ' <"/proc/$xpid/cmdline" 2>/dev/null |
         grep -q "^Xvfb :$dnum -screen 0 640x480x24 "; then
      kill "$xpid" 2>/dev/null
    fi
  fi
fi
if [[ -f "$work/rc" ]]; then
  exit "$(cat "$work/rc")"
fi
json_error "xvfb-run/measure.py failed (exit $xrc): $(tail -1 "$work/xvfb.err")"
exit 70
