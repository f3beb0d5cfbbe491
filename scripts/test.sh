#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The whole test suite: install dependencies, check formatting, build with warnings as errors
# and run ctest; the container image's contents; a second build under AddressSanitizer +
# UndefinedBehaviorSanitizer and ctest again; a ThreadSanitizer build and the concurrent
# suites; a bounded fuzzing run. Exit status non-zero on any failure.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/install-deps.sh build-packages.txt test-packages.txt

# CI needs the real meshes: without them the tests that read them fail (not skip).
# BLUENOISE_REQUIRE_MESHES=0 turns that back into skipping, for a local run without them.
export BLUENOISE_REQUIRE_MESHES="${BLUENOISE_REQUIRE_MESHES:-1}"
meshes="${BLUENOISE_MESHES:-../shared/meshes}"
if [ ! -d "$meshes" ]; then
  if [ "$BLUENOISE_REQUIRE_MESHES" != 0 ]; then
    echo "ERROR: the shared test meshes ($meshes) are absent; set BLUENOISE_MESHES, or" \
      "BLUENOISE_REQUIRE_MESHES=0 to skip the tests that need them" >&2
    exit 1
  fi
  echo "NOTE: $meshes is absent: tests that need the real meshes will be SKIPPED" >&2
fi

echo "== clang-format check"
git ls-files '*.cpp' '*.h' | xargs clang-format --dry-run --Werror

echo "== release build (-Werror) and tests"
BUILD_DIR="$root/build" bash scripts/build.sh -DBLUENOISE_WERROR=ON -DBLUENOISE_BUILD_TESTS=ON \
  -DBLUENOISE_BUILD_BENCH=ON
ctest --test-dir "$root/build" --output-on-failure -j 2 --timeout 900

echo "== container image contents (no Docker engine: debootstrap + chroot, UID 10001, tini as PID 1)"
bash scripts/container-test.sh "$root/build/service/bluenoise"

echo "== ASan+UBSan build and tests"
BUILD_DIR="$root/build-asan" BUILD_TYPE=RelWithDebInfo bash scripts/build.sh \
  -DBLUENOISE_WERROR=ON -DBLUENOISE_SANITIZE=address,undefined -DBLUENOISE_BUILD_TESTS=ON \
  -DBLUENOISE_BUILD_BENCH=OFF
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir "$root/build-asan" --output-on-failure -j 2 --timeout 1800

echo "== ThreadSanitizer build (against a oneTBB rebuilt with TSan) and the concurrent tests"
# Debian's libtbb is not instrumented, so TSan would report TBB's own task hand-off as races;
# scripts/tsan-tbb.sh builds the same oneTBB version with -fsanitize=thread.
bash scripts/tsan-tbb.sh "$root/build-tbb-tsan"
tsan_tests=(test_scheduler test_file_system test_classification test_service test_run_one
  test_crash_recovery test_reliability test_faults)
cmake -S "$root" -B "$root/build-tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_PREFIX_PATH="$root/build-tbb-tsan" -DBLUENOISE_WERROR=ON -DBLUENOISE_SANITIZE=thread \
  -DBLUENOISE_BUILD_TESTS=ON -DBLUENOISE_BUILD_BENCH=OFF >/dev/null
cmake --build "$root/build-tsan" -j 2 --target bluenoise "${tsan_tests[@]}"
TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
  ctest --test-dir "$root/build-tsan" --output-on-failure -j 2 --timeout 1800 \
  -R "^($(IFS='|'; echo "${tsan_tests[*]}"))\."

echo "== fuzzing (libFuzzer + ASan + UBSan, 60 s per target)"
bash scripts/fuzz.sh 60
