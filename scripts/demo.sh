#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The main job on the bundled default example: install dependencies, build, generate the
# machined bracket (a CAD-like part with corners, chamfers and two holes), sample it with
# `bluenoise sample` and print what came out.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/install-deps.sh
BUILD_DIR="$root/build" bash scripts/build.sh -DBLUENOISE_BUILD_TESTS=OFF -DBLUENOISE_BUILD_BENCH=OFF
out="$root/out/demo"
mkdir -p "$out"
bin="$root/build/service/bluenoise"
"$bin" generate bracket -o "$out/bracket.ply"
"$bin" sample "$out/bracket.ply" -n 2000 --seed 1 -o "$out/bracket-samples.ply" \
  --report "$out/bracket-report.json"
python3 - "$out/bracket-report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
s, t = r["samples"], r["timings_ms"]
print(f"\nbracket: {r['input']['triangles']} triangles -> M_sub {r['subdivided']['vertices']} vertices")
print(f"samples: {s['count']} (corner {s['classes']['corner']}, sharp {s['classes']['sharp']}, "
      f"smooth {s['classes']['smooth']}) for N = {r['parameters']['target_samples']}")
print("stage ms: " + ", ".join(f"{k} {v:.1f}" for k, v in t.items()))
PY
echo "outputs: $out/bracket-samples.ply (PLY: x y z nx ny nz class radius), $out/bracket-report.json"
