#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The main job on the bundled default example: install dependencies, build, then run the batch
# service on the bundled demo spool — the job files in config/demo/ over generated shapes (a
# machined bracket, plates with holes, cube, cylinder, torus, sphere; two of the jobs are
# deliberately broken) — wait until every job has reached a terminal state, stop the service
# with SIGTERM and print a per-job table.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/install-deps.sh
# Its own build folder: the test build in build/ keeps its tests and benchmarks.
BUILD_DIR="$root/build-demo" bash scripts/build.sh -DBLUENOISE_BUILD_TESTS=OFF \
  -DBLUENOISE_BUILD_BENCH=OFF
bin="$root/build-demo/service/bluenoise"

demo="$root/out/demo"
rm -rf "$demo"
mkdir -p "$demo/meshes" "$demo/outputs" "$demo/spool/inbox"
for shape in bracket cube cylinder torus sphere plate2 plate5; do
  "$bin" generate "$shape" -o "$demo/meshes/$shape.ply" 2>/dev/null
done
cat > "$demo/service.json" <<JSON
{ "input_root": "$demo/meshes", "output_root": "$demo/outputs", "log_format": "text",
  "heartbeat_interval_s": 0.5, "min_free_bytes": 0 }
JSON
# Producers write elsewhere and rename complete files into the inbox.
for job in config/demo/*.json; do
  cp "$job" "$demo/spool/inbox/.$(basename "$job").tmp"
  mv "$demo/spool/inbox/.$(basename "$job").tmp" "$demo/spool/inbox/$(basename "$job")"
done
jobs=$(ls config/demo/*.json | wc -l)

# The service refuses to run as root unless told; the quick start runs as root.
root_flag=(); [ "$(id -u)" -eq 0 ] && root_flag=(--allow-root)
"$bin" serve --spool "$demo/spool" --config "$demo/service.json" "${root_flag[@]}" 2> "$demo/service.log" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null || true' EXIT
settled() { ls "$demo/spool/done" "$demo/spool/failed" "$demo/spool/rejected" 2>/dev/null | grep -c '\.json$' || true; }
for _ in $(seq 1 600); do
  [ "$(settled)" -ge "$jobs" ] && break
  kill -0 $pid 2>/dev/null || { echo "the service exited early; log:"; tail -20 "$demo/service.log"; exit 1; }
  sleep 0.5
done
"$bin" healthcheck --spool "$demo/spool" || true
kill -TERM $pid
wait $pid
trap - EXIT
echo "service drained and stopped (exit 0); log: $demo/service.log"

python3 - "$demo/spool/results" <<'PY'
import json, pathlib, sys
rows = []
for path in sorted(pathlib.Path(sys.argv[1]).glob("*.json")):
    r = json.loads(path.read_text())
    report = r.get("report") or {}
    samples = report.get("samples", {}).get("count", "")
    ms = r.get("timings_ms", {}).get("total", 0.0)
    note = r["error"]["code"] + ": " + r["error"]["message"] if r.get("error") else \
        ", ".join(o["path"] for o in r["outputs"])
    rows.append((r["job_id"], r["status"], str(samples), f"{ms:.0f}", note))
head = ("job", "status", "samples", "ms", "outputs / error")
widths = [max(len(row[i]) for row in rows + [head]) for i in range(4)]
for row in [head] + rows:
    print("  ".join(row[i].ljust(widths[i]) for i in range(4)) + "  " + row[4])
PY
echo
echo "outputs:  $demo/outputs/<job>/samples.ply (PLY: x y z nx ny nz class radius);"
echo "          bracket-2000 also writes its triangulation, $demo/outputs/bracket-2000/remesh.ply"
echo "results:  $demo/spool/results/<job>.json; job files in $demo/spool/{done,failed,rejected}/"
