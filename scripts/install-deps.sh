#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs everything bluenoise needs to build and test, from Debian bookworm packages.
# Used by the README quick start, .ci/run and docker/Dockerfile (one package list: no drift).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# install-deps.sh [LIST...]: the package lists to install (default build-packages.txt).
lists=("$@")
((${#lists[@]})) || lists=(build-packages.txt)
mapfile -t pkgs < <(for l in "${lists[@]}"; do grep -v '^#' "$here/$l"; done | sed '/^\s*$/d')
if dpkg-query -W -f='${Status}\n' "${pkgs[@]}" 2>/dev/null | grep -qv 'install ok installed' \
   || [ "$(dpkg-query -W -f='${Status}\n' "${pkgs[@]}" 2>/dev/null | wc -l)" -ne "${#pkgs[@]}" ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${pkgs[@]}" >/dev/null
fi
echo "install-deps: ${#pkgs[@]} packages present"
