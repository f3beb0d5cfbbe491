#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The whole test suite: install dependencies, check formatting, build with warnings as errors
# and run ctest; the job array on a single-node Slurm cluster; the container image built and
# run with podman; a second build under AddressSanitizer + UndefinedBehaviorSanitizer and ctest
# again; a ThreadSanitizer build and the concurrent suites; a bounded fuzzing run. Each stage
# prints its time. Exit status non-zero on any failure.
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

# The podman stage's base images (debootstrap: mostly download and unpack, ~3 min) are made in
# the background while the release build compiles.
mkdir -p "$root/build-podman"
bash scripts/podman-setup.sh >"$root/build-podman/setup.log" 2>&1 &
podman_setup=$!

echo "== release build (-Werror) and tests"
BUILD_DIR="$root/build" bash scripts/build.sh -DBLUENOISE_WERROR=ON -DBLUENOISE_BUILD_TESTS=ON \
  -DBLUENOISE_BUILD_BENCH=ON
ctest --test-dir "$root/build" --output-on-failure -j 2 --timeout 900

# stage_done NAME: the time since the previous stage ended (the first: since the start).
stage_done() { echo "== $1: $((SECONDS - ${stage_started:-0})) s"; stage_started=$SECONDS; }
stage_done "dependencies, format check, release build and tests"

# The podman stage (mostly the image's compile) runs in the background during the Slurm
# stage (mostly waiting for the scheduler); its output is printed when it ends.
wait "$podman_setup" || { cat "$root/build-podman/setup.log"; exit 1; }
bash scripts/container-test.sh >"$root/build-podman/container-test.log" 2>&1 &
container_test=$!

echo "== Slurm 22.05 job array (single node: 42 tasks, requeue, cancel, resubmit, two at once)"
bash scripts/slurm-test.sh "$root/build/service/bluenoise"
stage_done "Slurm job array (with the podman build in the background)"

echo "== container image built with podman and run (uid 10001 under tini, volumes, health, stop)"
container_status=0
wait "$container_test" || container_status=$?
grep -v -e 'level=warning msg="Error validating CNI' -e 'unable to get systemd connection' \
  "$root/build-podman/container-test.log" || true
[ "$container_status" -eq 0 ]
stage_done "podman image (the rest of it)"

# The sanitizer builds use -O1 -g1 (line tables, no variable info): half the compile time of
# RelWithDebInfo's -O2 -g on these 2 cores (measured per file: 38 against 87 s of CPU for
# tensor voting under ASan), for tests ~20% slower; reports keep function, file and line.
sanitizer_flags=(-DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG")

echo "== ASan+UBSan build and tests"
BUILD_DIR="$root/build-asan" BUILD_TYPE=RelWithDebInfo bash scripts/build.sh "${sanitizer_flags[@]}" \
  -DBLUENOISE_WERROR=ON -DBLUENOISE_SANITIZE=address,undefined -DBLUENOISE_BUILD_TESTS=ON \
  -DBLUENOISE_BUILD_BENCH=OFF
# The whole-pipeline known answers that take longest run in the release stage only: their code
# paths (classification, sampling, counts, remesh, the CLI) are under ASan through the module
# suites and the smaller cases of the same suites, and at ASan's ~4x they would add ~14 minutes
# (CI must stay under an hour). Excluded: the scale-aware shape sweeps, the count sweeps, the
# byte determinism and remesh topology sweeps, the exact count on the paper meshes, the
# remeshes at 10,000 and 20,000 samples, the Poisson-guarantee sweeps and the flat-square
# spectrum statistics (thousands of samples each; ~2.5 minutes under ASan).
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir "$root/build-asan" --output-on-failure -j 2 --timeout 1800 \
  -E '^(test_classification\.ScaleAware|test_determinism|test_remesh_topology|test_count|test_poisson_guarantee|test_spectrum\.FlatSquare)\.|^test_shared_meshes\.SharedMeshes\.ExactCount|/(ShapeRemesh|RealRemesh)\..*_[12]0000( |$)'

stage_done "ASan+UBSan"

echo "== ThreadSanitizer build (against a oneTBB rebuilt with TSan) and the concurrent tests"
# Debian's libtbb is not instrumented, so TSan would report TBB's own task hand-off as races;
# scripts/tsan-tbb.sh builds the same oneTBB version with -fsanitize=thread.
bash scripts/tsan-tbb.sh "$root/build-tbb-tsan"
tsan_tests=(test_scheduler test_file_system test_classification test_service test_run_one
  test_crash_recovery test_reliability test_faults)
cmake -S "$root" -B "$root/build-tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${sanitizer_flags[@]}" \
  -DCMAKE_PREFIX_PATH="$root/build-tbb-tsan" -DBLUENOISE_WERROR=ON -DBLUENOISE_SANITIZE=thread \
  -DBLUENOISE_BUILD_TESTS=ON -DBLUENOISE_BUILD_BENCH=OFF >/dev/null
cmake --build "$root/build-tsan" -j 2 --target bluenoise "${tsan_tests[@]}"
TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
  ctest --test-dir "$root/build-tsan" --output-on-failure -j 2 --timeout 1800 \
  -R "^($(IFS='|'; echo "${tsan_tests[*]}"))\." -E '^test_classification\.ScaleAware\.'

stage_done "TSan"

echo "== fuzzing (libFuzzer + ASan + UBSan, 40 s per target)"
bash scripts/fuzz.sh 40
stage_done "fuzzing"
