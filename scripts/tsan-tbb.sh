#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# scripts/tsan-tbb.sh PREFIX: installs into PREFIX a oneTBB built with ThreadSanitizer, from the
# Debian source package of the installed libtbb-dev (same version, same headers).
#
# Why: Debian's libtbb is not instrumented, so TSan cannot see the synchronisation inside TBB's
# task hand-off and reports every parallel_for as a race (for example in partitioner.h). With an
# instrumented TBB the reports that remain are ours. Only libtbb is built (no tbbmalloc, no
# tests): about 2.5 minutes on 2 cores. Does nothing when PREFIX already holds the build.
set -euo pipefail
prefix="${1:?usage: tsan-tbb.sh PREFIX}"
if [ -f "$prefix/lib/cmake/TBB/TBBConfig.cmake" ]; then
  echo "tsan-tbb: $prefix already holds the TSan build of oneTBB"
  exit 0
fi
version="$(dpkg-query -W -f='${source:Version}' libtbb-dev)"
upstream="${version%%-*}"

# `apt-get source` needs a deb-src entry; add Debian's own if none is configured.
if ! grep -rqs '^Types:.*deb-src\|^deb-src ' /etc/apt/sources.list /etc/apt/sources.list.d/; then
  cat >/etc/apt/sources.list.d/bluenoise-deb-src.sources <<'EOF'
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  apt-get update -qq
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
(cd "$work" && apt-get source -qq --download-only "onetbb=$version" 2>&1 | grep -v '^W: Download is performed unsandboxed' || true)
orig="$(ls "$work"/onetbb_"$upstream".orig.tar.* 2>/dev/null | head -1)"
[ -n "$orig" ] || { echo "tsan-tbb: could not download the source of onetbb $version" >&2; exit 1; }
tar -xf "$orig" -C "$work"
src="$(find "$work" -maxdepth 1 -type d -name 'oneTBB-*' | head -1)"
cmake -S "$src" -B "$work/build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTBB_SANITIZE=thread \
  -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF -DTBBMALLOC_BUILD=OFF -DTBB_STRICT=OFF \
  -DCMAKE_INSTALL_PREFIX="$prefix" >/dev/null
# gcc warns that TSan does not model atomic_thread_fence (TBB uses a few): keep the log quiet
# unless the build fails.
cmake --build "$work/build" -j "${JOBS:-2}" >"$work/build.log" 2>&1 || {
  tail -50 "$work/build.log" >&2
  exit 1
}
cmake --install "$work/build" >/dev/null
echo "tsan-tbb: oneTBB $version with -fsanitize=thread installed in $prefix"
