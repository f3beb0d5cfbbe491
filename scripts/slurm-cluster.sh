#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A single-node Slurm 22.05 cluster on this machine, without systemd (as root):
#
#   eval "$(sudo bash scripts/slurm-cluster.sh start DIR)"   # prints export SLURM_CONF=DIR/slurm.conf
#   sudo bash scripts/slurm-cluster.sh stop DIR
#
# start: munged as user munge (unless one already answers), slurmctld and slurmd daemonised
# with PID files in DIR, DIR/slurm.conf with ProctrackType=proctrack/linuxproc,
# TaskPlugin=task/none (no cgroups), no accounting, MinJobAge=3600 (`scontrol show job` keeps
# finished jobs' exit codes for an hour), one node with this machine's CPUs and 90 % of its
# memory, one partition "ci". Waits until the node is idle. State, spool and logs are in DIR.
# stop: cancels the cluster's jobs, then stops what start started (PID files), munged only
# if start started it.
# Packages: slurmctld slurmd slurm-client munge (scripts/test-packages.txt).
set -euo pipefail

main() {
  local action="${1:-}" dir="${2:-}"
  [ -n "$action" ] && [ -n "$dir" ] || { echo "usage: $0 start|stop DIR" >&2; exit 64; }
  [ "$(id -u)" -eq 0 ] || { echo "$0: must run as root" >&2; exit 1; }
  mkdir -p "$dir"
  dir="$(cd "$dir" && pwd)"
  case "$action" in
    start) start "$dir" ;;
    stop) stop "$dir" ;;
    *) echo "usage: $0 start|stop DIR" >&2; exit 64 ;;
  esac
}

stop_pid_file() {  # stop_pid_file FILE: SIGTERM, then SIGKILL after 10 s
  local pid
  [ -s "$1" ] || return 0
  pid="$(cat "$1")"
  if kill -0 "$pid" 2>/dev/null; then
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null || true
  fi
  rm -f "$1"
}

stop() {
  # Jobs first (their slurmstepd would outlive slurmd), while slurmctld can still cancel them.
  if [ -s "$1/slurmctld.pid" ] && kill -0 "$(cat "$1/slurmctld.pid")" 2>/dev/null; then
    export SLURM_CONF="$1/slurm.conf"
    scancel --partition=ci 2>/dev/null || true
    for _ in $(seq 150); do [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break; sleep 0.1; done
  fi
  stop_pid_file "$1/slurmd.pid"
  stop_pid_file "$1/slurmctld.pid"
  stop_pid_file "$1/munged.pid"
  echo "slurm-cluster: stopped ($1)" >&2
}

start() {
  local dir="$1" node cpus mem_mb
  node="$(hostname -s)"
  cpus="$(nproc)"
  mem_mb=$(($(awk '/^MemTotal:/ { print $2 }' /proc/meminfo) * 9 / 10 / 1024))
  rm -rf "$dir/state" "$dir/spool"
  mkdir -p "$dir/state" "$dir/spool"
  cat >"$dir/slurm.conf" <<CONF
# Written by bluenoise scripts/slurm-cluster.sh: one node, no systemd, no cgroups, no accounting.
ClusterName=bluenoise
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
MpiDefault=none
MinJobAge=3600
MaxArraySize=10001
ReturnToService=2
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=ci Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF="$dir/slurm.conf"

  if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    echo "slurm-cluster: munged already runs" >&2
  else
    install -d -o munge -g munge -m 0755 /run/munge
    runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
    for _ in $(seq 50); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
    cp /run/munge/munged.pid "$dir/munged.pid"
  fi
  /usr/sbin/slurmctld -f "$SLURM_CONF"
  /usr/sbin/slurmd -f "$SLURM_CONF"
  local deadline=$((SECONDS + 60)) state=""
  while [ $SECONDS -lt $deadline ]; do
    state="$(sinfo -h -n "$node" -o %T 2>/dev/null || true)"
    [ "$state" = idle ] && break
    sleep 0.5
  done
  if [ "$state" != idle ]; then
    echo "slurm-cluster: node $node is '${state:-unreachable}', not idle; logs in $dir" >&2
    tail -5 "$dir/slurmctld.log" "$dir/slurmd.log" >&2 || true
    exit 1
  fi
  echo "slurm-cluster: node $node idle ($cpus CPUs, $mem_mb MB); SLURM_CONF=$SLURM_CONF" >&2
  echo "export SLURM_CONF=$SLURM_CONF"
}

main "$@"
