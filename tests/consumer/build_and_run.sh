#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# build_and_run.sh BUILD_DIR WORK_DIR: installs BUILD_DIR into WORK_DIR/prefix, builds this
# consumer project against it with find_package(bluenoise), and checks that it samples a torus
# to the same bytes as the installed `bluenoise sample`, and remeshes it through OpenMesh to a
# closed surface of Euler characteristic 0 (genus 1). Exit status non-zero on any failure.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
build="$1"
work="$2"
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" >"$work/install.log"
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S "$here" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" "${launcher[@]}" >"$work/configure.log"
cmake --build "$work/build" -j 2 >"$work/build.log"

bin="$work/prefix/bin/bluenoise"
"$bin" generate torus -o "$work/torus.off"
"$work/build/sample_mesh" "$work/torus.off" 500 4 "$work/library.ply"
"$bin" sample "$work/torus.off" -n 500 --seed 4 -o "$work/cli.ply" 2>/dev/null
cmp "$work/library.ply" "$work/cli.ply"
line="$("$work/build/sample_openmesh" "$work/torus.off" 500)"
echo "$line"
case "$line" in
  *" F 0 "* | *" V 0 "*) echo "FAIL: empty remesh" >&2; exit 1 ;;
  *" chi 0") ;;
  *) echo "FAIL: the torus's remesh must have V - E + F = 0" >&2; exit 1 ;;
esac
echo "consumer: built against the installed package; same bytes as the CLI"
