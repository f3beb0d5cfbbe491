#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A/B timing of two bluenoise binaries (e.g. main before and after a change), interleaved run by
# run so that both see the same machine load: whole-process wall time, CPU time and peak RSS
# (/usr/bin/time), medians over AB_RUNS runs, for each MESH:N case.
#
#   bench/run_ab.sh OLD_BINARY NEW_BINARY MESH:N [MESH:N ...]
#
# Environment: AB_RUNS (5), AB_ARGS (extra `sample` options, e.g. "--threads 2"), AB_OUT
# (markdown file to write; default: stdout only). MESH is a path, or a name in ../shared/meshes.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/bench_common.sh"

[[ $# -ge 3 ]] || { echo "usage: $0 OLD_BINARY NEW_BINARY MESH:N [MESH:N ...]" >&2; exit 64; }
old="$1" new="$2"
shift 2
runs="${AB_RUNS:-5}"
read -r -a extra <<<"${AB_ARGS:---threads 2}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

# One run: prints "wall_s cpu_s rss_mib".
one() {
  local bin="$1" mesh="$2" n="$3"
  /usr/bin/time -f "%e %U %S %M" -o "$tmp/time" "$bin" sample "$mesh" -n "$n" -o "$tmp/out.ply" \
    "${extra[@]}" >/dev/null 2>&1 || { echo "failed: $bin sample $mesh -n $n" >&2; exit 70; }
  awk '{printf "%s %.2f %.1f\n", $1, $2 + $3, $4 / 1024}' "$tmp/time"
}

{
  echo "# A/B: whole-process medians of $runs interleaved runs ($(date -Iseconds))"
  echo
  echo "- old: \`$old\` ($("$old" --version 2>&1 | head -1))"
  echo "- new: \`$new\` ($("$new" --version 2>&1 | head -1))"
  echo "- options: \`${extra[*]}\`; load before: $(bench_loadavg)"
  echo "- command: \`bench/run_ab.sh OLD NEW $*\`"
  echo
  echo "| mesh | N | old wall s | new wall s | new ÷ old | old CPU s | new CPU s | old RSS MiB | new RSS MiB |"
  echo "|---|---|---|---|---|---|---|---|---|"
  for case in "$@"; do
    mesh="${case%:*}" n="${case##*:}"
    [[ -f "$mesh" ]] || mesh="$BN_MESHES/$mesh"
    : >"$tmp/old" && : >"$tmp/new"
    for ((i = 0; i < runs; i++)); do
      one "$old" "$mesh" "$n" >>"$tmp/old"
      one "$new" "$mesh" "$n" >>"$tmp/new"
    done
    col() { awk -v c="$2" '{print $c}' "$tmp/$1" | median; }
    ow="$(col old 1)" nw="$(col new 1)"
    printf '| %s | %s | %s | %s | %.2f | %s | %s | %s | %s |\n' "$(basename "$mesh")" "$n" \
      "$ow" "$nw" "$(awk -v a="$nw" -v b="$ow" 'BEGIN {print a / b}')" "$(col old 2)" "$(col new 2)" "$(col old 3)" \
      "$(col new 3)"
  done
  echo
  echo "Load after: $(bench_loadavg)"
} | if [[ -n "${AB_OUT:-}" ]]; then tee "$AB_OUT"; else cat; fi
