#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Prepares a Debian bookworm host (as root) to build and run docker/Dockerfile with rootful
# podman when no container registry is reachable. Idempotent; every step is skipped when done.
#
#   sudo bash scripts/podman-setup.sh
#
# 1. Installs podman runc netavark aardvark-dns iptables catatonit debootstrap (with the other
#    test packages of scripts/test-packages.txt).
# 2. Writes /etc/containers/containers.conf.d/50-bluenoise.conf: runc (crun refuses hybrid
#    cgroup hosts), cgroupfs and a file events log (no systemd), and default ulimits no higher
#    than this host's hard limits (podman's default nofile 1048576 makes every `podman run`
#    fail where the host has a lower hard limit and no CAP_SYS_RESOURCE).
# 3. Makes the base images docker.io/library/debian:bookworm and :bookworm-slim locally, the
#    way the official images are made: `debootstrap --variant=minbase bookworm` from the mirror
#    apt already uses, the bookworm, -updates and -security sources, the official images' apt
#    and dpkg settings (docker-clean, no recommends, no translations, no service starts),
#    `apt-get dist-upgrade`; the slim one also drops documentation, man pages and locales (and
#    keeps that as a dpkg path-exclude). Then `podman import --change 'CMD ["bash"]'`.
#    The rootfs tarballs are kept in build-podman/ (BLUENOISE_PODMAN_CACHE) for re-imports.
# Environment: DEBIAN_MIRROR, DEBIAN_SECURITY_MIRROR (default: the URIs of /etc/apt/sources*).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cache="$(realpath -m "${BLUENOISE_PODMAN_CACHE:-$root/build-podman}")"
started=$SECONDS
[ "$(id -u)" -eq 0 ] || { echo "podman-setup: must run as root" >&2; exit 1; }

bash "$root/scripts/install-deps.sh" test-packages.txt

# --- containers.conf ------------------------------------------------------------------------
hard_nofile="$(ulimit -Hn)"
hard_nproc="$(ulimit -Hu)"
pid_max="$(cat /proc/sys/kernel/pid_max)"
[ "$hard_nofile" != unlimited ] || hard_nofile=1048576
[ "$hard_nproc" != unlimited ] && [ "$hard_nproc" -lt "$pid_max" ] || hard_nproc="$pid_max"
conf=/etc/containers/containers.conf.d/50-bluenoise.conf
mkdir -p "$(dirname "$conf")"
cat >"$conf.new" <<CONF
# Written by bluenoise scripts/podman-setup.sh: rootful podman without systemd on this host.
[containers]
default_ulimits = ["nofile=$hard_nofile:$hard_nofile", "nproc=$hard_nproc:$hard_nproc"]

[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"

[network]
network_backend = "netavark"
CONF
if cmp -s "$conf.new" "$conf"; then rm "$conf.new"; else mv "$conf.new" "$conf"; fi
echo "podman-setup: $conf: runc, cgroupfs, nofile $hard_nofile, nproc $hard_nproc"

# --- the base images ------------------------------------------------------------------------
# The first Debian (not -security) and the first -security URI apt uses.
apt_uri() {  # apt_uri REGEX
  cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources \
    2>/dev/null | grep -v '^[[:space:]]*#' | grep -oE 'https?://[^[:space:]]+' |
    grep -E "$1" | head -1 || true
}
mirror="${DEBIAN_MIRROR:-$(apt_uri '/debian/?$')}"
security="${DEBIAN_SECURITY_MIRROR:-$(apt_uri '/debian-security/?$')}"
mirror="${mirror:-http://deb.debian.org/debian}"
security="${security:-http://deb.debian.org/debian-security}"

full=docker.io/library/debian:bookworm
slim=docker.io/library/debian:bookworm-slim
rootfs="$cache/rootfs-bookworm"
cleanup() {
  ! mountpoint -q "$rootfs/proc" 2>/dev/null || umount "$rootfs/proc"
}
trap cleanup EXIT

make_rootfs() {
  command -v debootstrap >/dev/null || { echo "podman-setup: debootstrap missing" >&2; exit 1; }
  rm -rf "$rootfs"
  mkdir -p "$cache"
  echo "podman-setup: debootstrap --variant=minbase bookworm from $mirror (log: $cache/debootstrap.log)"
  debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$cache/debootstrap.log" 2>&1 ||
    { tail -20 "$cache/debootstrap.log"; exit 1; }
  rm -f "$rootfs/etc/apt/sources.list"
  cat >"$rootfs/etc/apt/sources.list.d/debian.sources" <<SRC
Types: deb
URIs: $mirror
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: $security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
  # The official images' settings (debuerreotype's minimizing config).
  cat >"$rootfs/etc/apt/apt.conf.d/docker-clean" <<'APT'
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache "";
Dir::Cache::srcpkgcache "";
APT
  echo 'APT::Install-Recommends "false";' >"$rootfs/etc/apt/apt.conf.d/docker-no-recommends"
  echo 'Acquire::Languages "none";' >"$rootfs/etc/apt/apt.conf.d/docker-no-languages"
  echo 'Apt::AutoRemove::SuggestsImportant "false";' \
    >"$rootfs/etc/apt/apt.conf.d/docker-autoremove-suggests"
  echo 'force-unsafe-io' >"$rootfs/etc/dpkg/dpkg.cfg.d/docker-apt-speedup"
  printf '#!/bin/sh\nexit 101\n' >"$rootfs/usr/sbin/policy-rc.d"
  chmod 0755 "$rootfs/usr/sbin/policy-rc.d"
  cp /etc/resolv.conf "$rootfs/etc/resolv.conf"
  mount -t proc proc "$rootfs/proc"
  chroot "$rootfs" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin DEBIAN_FRONTEND=noninteractive \
    sh -c 'apt-get update -qq && apt-get dist-upgrade -y -qq && apt-get clean' \
    >>"$cache/debootstrap.log" 2>&1 || { tail -20 "$cache/debootstrap.log"; exit 1; }
  umount "$rootfs/proc"
  rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/* "$rootfs"/var/log/*.log \
    "$rootfs"/tmp/* "$rootfs"/var/tmp/*
  : >"$rootfs/etc/resolv.conf"  # the engine mounts its own
  tar -C "$rootfs" --numeric-owner -cf "$cache/debian-bookworm.tar.tmp" .
  mv "$cache/debian-bookworm.tar.tmp" "$cache/debian-bookworm.tar"

  # slim: the same, without documentation (copyright kept), man pages, info and locales.
  cat >"$rootfs/etc/dpkg/dpkg.cfg.d/docker" <<'DPKG'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
path-exclude /usr/share/locale/*
DPKG
  find "$rootfs/usr/share/doc" -mindepth 1 ! -type d ! -name copyright -delete
  find "$rootfs/usr/share/doc" -mindepth 1 -type d -empty -delete
  rm -rf "$rootfs"/usr/share/{man,groff,info,lintian,linda,locale}/*
  tar -C "$rootfs" --numeric-owner -cf "$cache/debian-bookworm-slim.tar.tmp" .
  mv "$cache/debian-bookworm-slim.tar.tmp" "$cache/debian-bookworm-slim.tar"
  rm -rf "$rootfs"
}

if podman image exists "$full" && podman image exists "$slim"; then
  echo "podman-setup: $full and $slim are present"
else
  [ -s "$cache/debian-bookworm.tar" ] && [ -s "$cache/debian-bookworm-slim.tar" ] || make_rootfs
  podman import --change 'CMD ["bash"]' "$cache/debian-bookworm.tar" "$full" >/dev/null
  podman import --change 'CMD ["bash"]' "$cache/debian-bookworm-slim.tar" "$slim" >/dev/null
  echo "podman-setup: imported $full and $slim"
fi
podman images --format '{{.Repository}}:{{.Tag}} {{.Size}}' | grep 'library/debian' || true
echo "podman-setup: $((SECONDS - started)) s"
