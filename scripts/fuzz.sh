#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Bounded fuzzing of the job/config parsers and the mesh readers (tests/fuzz/README.md).
# Usage: scripts/fuzz.sh [SECONDS]   (per target; default 60)
# Builds build-fuzz with clang (libFuzzer + ASan + UBSan), runs fuzz_job and fuzz_mesh for
# SECONDS each on a copy of the committed corpus (new inputs stay in build-fuzz/fuzz-run/), and
# exits non-zero when a target found a crash, a leak, a timeout or an out-of-memory input,
# printing each artifact and the command that reproduces it.
# Environment: BLUENOISE_FUZZ_BUILD (build directory), BLUENOISE_FUZZ_JOBS (ninja -j, default 2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-60}"
build="${BLUENOISE_FUZZ_BUILD:-$root/build-fuzz}"
jobs="${BLUENOISE_FUZZ_JOBS:-2}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: $0 [SECONDS]  (a positive number of seconds per target)" >&2
  exit 64
fi
start=$(date +%s)

# libFuzzer comes with clang's runtime libraries (Debian: clang, libclang-rt-14-dev).
has_libfuzzer() {
  echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' |
    clang++ -x c++ -fsanitize=fuzzer,address,undefined - -o /dev/null >/dev/null 2>&1
}
if ! command -v clang++ >/dev/null || ! has_libfuzzer; then
  echo "fuzz.sh: installing clang and libclang-rt-14-dev (libFuzzer)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends clang libclang-rt-14-dev >/dev/null
  has_libfuzzer || { echo "fuzz.sh: clang++ cannot link -fsanitize=fuzzer" >&2; exit 69; }
fi

echo "== configure and build $build (clang, libFuzzer, ASan+UBSan)"
# -Werror stays off: this build hunts bugs, the gcc builds of scripts/test.sh gate warnings.
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DBLUENOISE_WERROR=OFF -DBLUENOISE_BUILD_TESTS=ON -DBLUENOISE_BUILD_BENCH=OFF \
  -DBLUENOISE_SANITIZE=address,undefined,fuzzer-no-link -DBLUENOISE_FUZZ=ON >/dev/null
ninja -C "$build" -j "$jobs" fuzz_job fuzz_mesh
built=$(date +%s)

# Per target: the longest input worth trying (a job is at most 64 KB, but nothing in the
# parsers needs more than a few KB to go wrong; meshes of 16 KB hold hundreds of faces).
declare -A max_len=([job]=8192 [mesh]=16384)
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
failed=0
for target in job mesh; do
  binary="$build/tests/fuzz/fuzz_$target"
  run="$build/fuzz-run/$target"
  rm -rf "$run"
  mkdir -p "$run/corpus" "$run/artifacts"
  cp "$root/tests/fuzz/corpus/$target/"* "$run/corpus/"
  echo "== fuzz_$target for ${seconds}s (log: $run/log)"
  status=0
  "$binary" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len="${max_len[$target]}" \
    -timeout=10 -print_final_stats=1 -dict="$root/tests/fuzz/$target.dict" \
    -artifact_prefix="$run/artifacts/" "$run/corpus" >"$run/log" 2>&1 || status=$?
  grep -E '^(stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+ +DONE)' "$run/log" || true
  echo "   corpus: $(ls "$run/corpus" | wc -l) inputs (from $(ls "$root/tests/fuzz/corpus/$target" | wc -l))"
  shopt -s nullglob
  artifacts=("$run/artifacts/"*)
  shopt -u nullglob
  if [ "$status" -ne 0 ] || [ "${#artifacts[@]}" -gt 0 ]; then
    failed=1
    echo "FUZZ FAILURE: fuzz_$target exited with status $status" >&2
    grep -E 'FUZZ FINDING|ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error|SUMMARY' \
      "$run/log" | head -n 20 >&2 || true
    for artifact in "${artifacts[@]}"; do
      echo "  artifact: $artifact" >&2
      echo "  reproduce: $binary $artifact" >&2
      echo "  (without libFuzzer, any build: <build>/tests/fuzz/fuzz_replay_$target $artifact)" >&2
    done
  fi
done

end=$(date +%s)
echo "== fuzz.sh: build $((built - start))s, fuzzing $((end - built))s, total $((end - start))s"
if [ "$failed" -ne 0 ]; then
  echo "fuzz.sh: FINDINGS (see above); put each input in tests/fuzz/findings/ until it is fixed" >&2
  exit 1
fi
echo "fuzz.sh: no findings"
