#!/usr/bin/env bash
# Starts and stops a private, single-node Slurm cluster for tests and local
# development. Everything it creates -- the munge key and socket, the generated
# slurm.conf, state/spool directories, logs and pid files -- lives under DIR;
# nothing in /etc or /var is read or written and systemd is not needed.
#
# Usage:
#   scripts/slurm-cluster.sh start DIR
#       Start munged, slurmctld and slurmd with their files in DIR, wait until
#       the node is idle and print `export SLURM_CONF=DIR/slurm.conf` on stdout
#       (so `eval "$(scripts/slurm-cluster.sh start DIR)"` works). The PIDs of
#       the daemons it started are written to DIR/pids. On failure it prints the
#       daemons' log tails, stops what it started and exits non-zero.
#   scripts/slurm-cluster.sh stop DIR
#       Cancel the cluster's jobs, then end exactly the PIDs in DIR/pids (TERM,
#       then KILL after a few seconds).
#   scripts/slurm-cluster.sh run DIR -- COMMAND [ARGS...]
#       start, run COMMAND with SLURM_CONF exported, stop on exit (also on
#       failure or Ctrl-C) and exit with COMMAND's exit code.
#
# Exits 77 ("skipped") when slurmctld, slurmd, munged or sbatch is missing
# (install them with scripts/install-deps.sh: packages slurm-wlm and munge).
#
# Environment:
#   SLURM_CLUSTER_TIMEOUT  seconds to wait for the node to become idle [60]
#   SLURM_CLUSTER_PORT     slurmctld port; slurmd uses PORT+1 [first free pair
#                          from 16817]
#
# The daemons run as the invoking user (root in CI). The node's memory is
# configured a little under physical memory and jobs without --mem get
# DefMemPerCPU = RealMemory / CPUs, so one-CPU jobs fill every CPU. Finished
# jobs stay visible to `scontrol show job` for MinJobAge=3600 s, and
# `sacct -c` reads the job completion file DIR/jobcomp.txt (no slurmdbd).
set -euo pipefail

prog=slurm-cluster
# The daemons live in /usr/sbin, which is not on every user's PATH.
PATH=$PATH:/usr/sbin:/sbin

die() {
  echo "$prog: $*" >&2
  exit 1
}

usage() {
  sed -n '8,20p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

need_tools() {
  local t missing=()
  for t in slurmctld slurmd munged sbatch sinfo squeue scontrol scancel; do
    command -v "$t" >/dev/null 2>&1 || missing+=("$t")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "$prog: skipped: ${missing[*]} not installed (run scripts/install-deps.sh)" >&2
    exit 77
  fi
}

# Absolute, physical path of DIR (created if needed).
resolve_dir() {
  mkdir -p -- "$1"
  (cd -- "$1" && pwd -P)
}

short_host() {
  local h
  h=$(hostname -s 2>/dev/null || true)
  if [ -z "$h" ]; then
    h=$(uname -n)
    h=${h%%.*}
  fi
  printf '%s\n' "$h"
}

port_in_use() {
  local p=$1
  if command -v ss >/dev/null 2>&1; then
    ss -Htln "( sport = :$p )" 2>/dev/null | grep -q .
  else
    (: <"/dev/tcp/127.0.0.1/$p") 2>/dev/null
  fi
}

pick_ports() {
  local p
  if [ -n "${SLURM_CLUSTER_PORT:-}" ]; then
    ctld_port=$SLURM_CLUSTER_PORT
    slurmd_port=$((ctld_port + 1))
    return
  fi
  for ((p = 16817; p < 17817; p += 2)); do
    if ! port_in_use "$p" && ! port_in_use "$((p + 1))"; then
      ctld_port=$p
      slurmd_port=$((p + 1))
      return
    fi
  done
  die "no free port pair in 16817-17816"
}

pid_alive() {
  kill -0 "$1" 2>/dev/null
}

# The last lines each daemon logged: its log file, or else its captured output
# (munged logs to its output when in the foreground; a daemon that dies before
# opening its log file leaves the reason there).
log_tails() {
  local name f
  for name in munged slurmctld slurmd; do
    f="$dir/log/$name.log"
    [ -s "$f" ] || f="$dir/log/$name.out"
    [ -s "$f" ] || continue
    echo "----- tail $f -----" >&2
    tail -n 30 "$f" >&2 || true
  done
}

# End exactly the PIDs listed in $dir/pids: TERM, wait up to 5 s, then KILL.
# A PID whose process no longer has the recorded name (the daemon died and the
# PID was reused) is left alone.
stop_cluster() {
  local pidfile="$dir/pids" pids=() pid name comm alive i jobs ctld=""
  [ -f "$pidfile" ] || return 0
  while read -r pid name; do
    [[ $pid =~ ^[0-9]+$ ]] || continue
    pid_alive "$pid" || continue
    comm=$(cat "/proc/$pid/comm" 2>/dev/null || true)
    if [ -n "$name" ] && [ -n "$comm" ] && [ "$comm" != "${name:0:15}" ]; then
      echo "$prog: pid $pid is now '$comm', not $name: left alone" >&2
      continue
    fi
    pids+=("$pid")
    if [ "$name" = slurmctld ] && pid_alive "$pid"; then ctld=$pid; fi
  done <"$pidfile"
  # Cancel this cluster's jobs first so no job step outlives its slurmd.
  if [ -n "$ctld" ] && [ -f "$dir/slurm.conf" ]; then
    export SLURM_CONF="$dir/slurm.conf"
    jobs=$(timeout 5 squeue -h -o %A 2>/dev/null || true)
    if [ -n "$jobs" ]; then
      # shellcheck disable=SC2086 # word splitting of the job id list is wanted
      timeout 5 scancel $jobs 2>/dev/null || true
      for ((i = 0; i < 20; i++)); do
        [ -z "$(timeout 5 squeue -h -o %A 2>/dev/null || true)" ] && break
        sleep 0.5
      done
    fi
  fi
  if [ ${#pids[@]} -gt 0 ]; then
    kill -TERM "${pids[@]}" 2>/dev/null || true
    for ((i = 0; i < 50; i++)); do
      alive=()
      for pid in "${pids[@]}"; do
        if pid_alive "$pid"; then alive+=("$pid"); fi
      done
      [ ${#alive[@]} -eq 0 ] && break
      sleep 0.1
    done
    if [ ${#alive[@]} -gt 0 ]; then
      echo "$prog: killing ${alive[*]} with KILL" >&2
      kill -KILL "${alive[@]}" 2>/dev/null || true
    fi
  fi
  rm -f -- "$pidfile"
}

# Runs "$@" (a daemon in its no-fork mode) in the background, in a session of
# its own so a terminal's Ctrl-C or hang-up does not reach it, with its output
# appended to log file $1, and records its PID in $dir/pids with name $2.
# (setsid execs in place here: a background child of a shell without job
# control is no process group leader, so $! is the daemon's own PID.)
spawn() {
  local log=$1 name=$2
  shift 2
  if command -v setsid >/dev/null 2>&1; then
    setsid "$@" </dev/null >>"$log" 2>&1 &
  else
    "$@" </dev/null >>"$log" 2>&1 &
  fi
  echo "$! $name" >>"$dir/pids"
  disown "$!" 2>/dev/null || true
}

start_cluster() {
  local host cpus mem_kb real_mem def_mem topo="" i state="" deadline pid name
  case $dir in
    *[[:space:]]* | *'#'* | *'='*) die "DIR must not contain spaces, '#' or '=': $dir" ;;
  esac
  # A unix socket path is limited to 108 bytes.
  [ ${#dir} -le 80 ] || die "DIR path too long for a unix socket (max 80 chars): $dir"

  host=$(short_host)
  cpus=$(nproc)
  mem_kb=$(awk '/^MemTotal:/ {print $2}' /proc/meminfo)
  # A bit under physical memory, or slurmd registers with "Low RealMemory".
  real_mem=$((mem_kb * 95 / 100 / 1024))
  def_mem=$((real_mem / cpus))
  # Socket/core/thread layout as slurmd sees it, so CR_Core counts right.
  topo=$(slurmd -C 2>/dev/null | head -n 1 |
    grep -oE '(Boards|SocketsPerBoard|CoresPerSocket|ThreadsPerCore)=[0-9]+' | tr '\n' ' ' || true)
  pick_ports

  rm -rf -- "$dir/state" "$dir/spool" "$dir/log" "$dir/run" "$dir/munge"
  mkdir -p "$dir/state" "$dir/spool" "$dir/log" "$dir/run" "$dir/munge"
  chmod 0755 "$dir" "$dir/munge"
  : >"$dir/pids"

  # --- munge -----------------------------------------------------------------
  if command -v mungekey >/dev/null 2>&1; then
    mungekey --create --force --keyfile="$dir/munge/munge.key" >/dev/null
  else
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
  fi
  chmod 0600 "$dir/munge/munge.key"
  local munged_args=(
    --foreground
    --socket="$dir/munge/munge.socket"
    --key-file="$dir/munge/munge.key"
    --pid-file="$dir/munge/munged.pid"
    --log-file="$dir/log/munged.log"
    --seed-file="$dir/munge/munged.seed"
    # Carry on when a parent of DIR is group- or world-writable.
    --force
  )
  spawn "$dir/log/munged.out" munged munged "${munged_args[@]}"
  for ((i = 0; i < 100; i++)); do
    [ -S "$dir/munge/munge.socket" ] && break
    sleep 0.1
  done
  if [ ! -S "$dir/munge/munge.socket" ]; then
    echo "$prog: munged did not create its socket" >&2
    log_tails
    exit 1 # the caller's EXIT trap stops what was started
  fi

  # --- slurm.conf ------------------------------------------------------------
  local user
  user=$(id -un)
  cat >"$dir/slurm.conf" <<EOF
# Generated by scripts/slurm-cluster.sh: private single-node cluster in $dir
ClusterName=inkpass
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket,cred_expire=10
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldDebug=info
SlurmdDebug=info
MailProg=/bin/true
SchedulerType=sched/backfill
# Requeued tasks become eligible after cred_expire; scheduling passes every few seconds
# (not the default 60/30 s) start them without waiting for the next event.
SchedulerParameters=sched_interval=2,bf_interval=2
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=task=2
JobAcctGatherParams=OverMemoryKill
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/jobcomp.txt
ReturnToService=2
MinJobAge=3600
MaxArraySize=100001
MaxJobCount=200000
JobRequeue=1
DefMemPerCPU=$def_mem
NodeName=$host NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$cpus ${topo}RealMemory=$real_mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF

  # --- slurmctld, slurmd -----------------------------------------------------
  export SLURM_CONF="$dir/slurm.conf"
  spawn "$dir/log/slurmctld.out" slurmctld slurmctld -D -i -f "$dir/slurm.conf"
  spawn "$dir/log/slurmd.out" slurmd slurmd -D -f "$dir/slurm.conf" -N "$host"

  deadline=$((SECONDS + ${SLURM_CLUSTER_TIMEOUT:-60}))
  while [ "$SECONDS" -lt "$deadline" ]; do
    while read -r pid name; do
      if ! pid_alive "$pid"; then
        echo "$prog: $name (pid $pid) exited during start-up" >&2
        state=dead
      fi
    done <"$dir/pids"
    [ "$state" = dead ] && break
    state=$(timeout 5 sinfo -h -o %T 2>/dev/null | head -n 1 || true)
    [ "$state" = idle ] && break
    sleep 0.5
  done
  if [ "$state" != idle ]; then
    echo "$prog: node not idle after start (state: ${state:-none})" >&2
    log_tails
    exit 1 # the caller's EXIT trap stops what was started
  fi
  echo "$prog: cluster up in $dir (ports $ctld_port/$slurmd_port)" >&2
}

main() {
  [ $# -ge 2 ] || usage
  local cmd=$1
  case $cmd in
    start | run) need_tools ;;
    stop) ;;
    *) usage ;;
  esac
  dir=$(resolve_dir "$2")
  shift 2
  if [ "$cmd" != stop ] && [ -f "$dir/pids" ]; then
    die "$dir/pids exists: cluster already running? (run: $0 stop $dir)"
  fi
  case $cmd in
    start)
      [ $# -eq 0 ] || usage
      # Stop what was started if start-up fails or is interrupted.
      trap 'stop_cluster' EXIT
      trap 'exit 130' INT
      trap 'exit 143' TERM
      start_cluster
      trap - EXIT INT TERM
      echo "export SLURM_CONF=$dir/slurm.conf"
      ;;
    stop)
      [ $# -eq 0 ] || usage
      stop_cluster
      ;;
    run)
      [ "${1:-}" = -- ] && shift
      [ $# -gt 0 ] || usage
      trap 'stop_cluster' EXIT
      trap 'exit 130' INT
      trap 'exit 143' TERM
      start_cluster
      export SLURM_CONF="$dir/slurm.conf"
      local rc=0
      "$@" || rc=$?
      exit "$rc"
      ;;
  esac
}

main "$@"
