#!/usr/bin/env bash
# A real Slurm cluster of three nodes on this one machine, to try deploy/slurm/train.sbatch
# (and for tests/tests/slurm.rs):
#
#   deploy/slurm/local-cluster.sh start DIR    # installs what is missing, starts, waits for idle nodes
#   deploy/slurm/local-cluster.sh status DIR   # daemons, nodes, jobs
#   deploy/slurm/local-cluster.sh stop DIR     # cancels the jobs, stops every daemon it started
#
# Root only, no systemd needed (a container, a CI runner). `start` installs, only where
# missing, Debian's slurmctld, slurmd, slurm-client and munge (slurm-wlm 22.05 on Debian 12),
# writes DIR/etc/slurm.conf, starts munged (unless a working one runs already), one slurmctld
# and three slurmd (nodes n1, n2, n3, all of them this machine at 127.0.0.1, 2 CPUs each),
# and prints, on stdout and alone, the line to point Slurm's commands at it:
#
#   eval "$(deploy/slurm/local-cluster.sh start /tmp/slurm)"   # export SLURM_CONF=/tmp/slurm/etc/slurm.conf
#   srun -N3 hostname
#
# Everything else goes to stderr. Both `start` and `stop` may be run again: `start` starts
# only what is not running, `stop` stops only what its pid files name (and what the cluster's
# jobs left behind) and is quiet when nothing runs. The daemons' logs are in DIR/log/.
#
# No accounting database: `sacct` does not work here. A job stays in `scontrol show job`
# for an hour after it ended (MinJobAge), and DIR/log/jobcomp.log has a line per ended job
# (JobId, JobState, ExitCode) via jobcomp/filetxt.
#
# What a real site has instead of this: one slurmd per machine, shared storage for the run
# directory, and its own partitions, accounts and limits. Inside a step here `hostname` is
# this machine for every node: tell nodes apart by SLURMD_NODENAME.
set -euo pipefail

CLUSTER=yana-local
CTLD_PORT=${YANA_SLURMCTLD_PORT:-16817}
NODE_PORTS=(17001 17002 17003)
NODES=(n1 n2 n3)
PACKAGES=(slurmctld slurmd slurm-client munge)

say() { echo "local-cluster: $*" >&2; }
die() { say "$*"; exit 1; }

usage() {
  echo "usage: $0 start|stop|status DIR" >&2
  exit 2
}

[ $# -eq 2 ] || usage
cmd=$1
case "$cmd" in start|stop|status) ;; *) usage ;; esac
[ "$(id -u)" = 0 ] || die "needs root (it installs packages and starts munged and slurmd)"
mkdir -p "$2"
DIR=$(cd "$2" && pwd -P)
CONF=$DIR/etc/slurm.conf
RUN=$DIR/run
LOG=$DIR/log

# A pid file's process, if it still runs.
alive() {
  local f=$1 pid
  [ -s "$f" ] || return 1
  pid=$(tr -dc 0-9 < "$f")
  [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null && echo "$pid"
}

# Processes of this cluster's jobs that outlived their slurmd: each slurmstepd of this
# cluster (and each process of one of its jobs) has SLURM_CONF=$CONF in its environment.
leftovers() {
  local p env
  for p in /proc/[0-9]*; do
    p=${p#/proc/}
    [ "$p" = "$$" ] && continue
    env=$(tr '\0' '\n' 2>/dev/null < "/proc/$p/environ") || continue
    if grep -qxF "SLURM_CONF=$CONF" <<<"$env"; then
      if [ "$(cat "/proc/$p/comm" 2>/dev/null)" = slurmstepd ] || grep -q '^SLURM_JOB_ID=' <<<"$env"; then
        echo "$p"
      fi
    fi
  done
}

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'; }

install_missing() {
  local missing=() p rc=0 policy=/usr/sbin/policy-rc.d ours=""
  for p in "${PACKAGES[@]}"; do installed "$p" || missing+=("$p"); done
  [ ${#missing[@]} -eq 0 ] && return 0
  say "installing ${missing[*]} (apt-get) ..."
  # The packages' scripts would start their daemons as services: not here, this script
  # starts them itself. A policy-rc.d that says no, for the time of the install only.
  if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\nexit 101\n' > "$policy"
    chmod 755 "$policy"
    ours=1
  fi
  local t0=$SECONDS
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q --no-install-recommends "${missing[@]}" >&2 || {
    apt-get update -q >&2 && apt-get install -y -q --no-install-recommends "${missing[@]}" >&2
  } || rc=$?
  [ -n "$ours" ] && rm -f "$policy"
  [ "$rc" = 0 ] || die "apt-get install ${missing[*]} failed"
  say "installed in $((SECONDS - t0)) s"
}

start_munge() {
  if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    alive "$RUN/munged.pid" >/dev/null || say "munged runs already (not started here; left alone)"
    return 0
  fi
  id munge >/dev/null 2>&1 || die "no user munge (the munge package makes it)"
  if [ ! -s /etc/munge/munge.key ]; then
    say "making /etc/munge/munge.key"
    mkdir -p /etc/munge
    if command -v mungekey >/dev/null; then mungekey --create --keyfile=/etc/munge/munge.key; else
      dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none; fi
  fi
  chown munge:munge /etc/munge/munge.key
  chmod 400 /etc/munge/munge.key
  mkdir -p /run/munge /var/lib/munge /var/log/munge
  chown munge:munge /run/munge /var/lib/munge /var/log/munge
  chmod 755 /run/munge
  # A stale socket or pid file of a munged that is gone.
  if ! alive /run/munge/munged.pid >/dev/null; then rm -f /run/munge/munged.pid /run/munge/munge.socket.2 /run/munge/munge.socket.2.lock; fi
  runuser -u munge -- /usr/sbin/munged
  local i
  for i in $(seq 50); do
    if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
      cp /run/munge/munged.pid "$RUN/munged.pid"
      say "munged started (pid $(cat "$RUN/munged.pid"))"
      return 0
    fi
    sleep 0.1
  done
  die "munged does not answer (munge -n | unmunge fails); see /var/log/munge/munged.log"
}

port_free() { ! ss -Hltn "sport = :$1" 2>/dev/null | grep -q .; }

write_conf() {
  mkdir -p "$DIR/etc" "$RUN" "$LOG" "$DIR/state"
  local n
  for n in "${NODES[@]}"; do mkdir -p "$DIR/spool/slurmd-$n"; done
  local tmp=$CONF.tmp
  cat > "$tmp" <<EOF
# Written by deploy/slurm/local-cluster.sh: three nodes on one machine (see that script).
ClusterName=$CLUSTER
SlurmctldHost=localhost
SlurmctldPort=$CTLD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=bf_interval=1
SlurmdParameters=config_overrides
ReturnToService=2
JobRequeue=1
KillWait=30
InactiveLimit=0
MinJobAge=3600
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$LOG/jobcomp.log
StateSaveLocation=$DIR/state
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdSpoolDir=$DIR/spool/slurmd-%n
SlurmdPidFile=$RUN/slurmd-%n.pid
SlurmdLogFile=$LOG/slurmd-%n.log
NodeName=n[1-3] NodeHostname=localhost NodeAddr=127.0.0.1 Port=${NODE_PORTS[0]}-${NODE_PORTS[2]} CPUs=2 RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  if [ -f "$CONF" ] && cmp -s "$tmp" "$CONF"; then rm -f "$tmp"; else mv "$tmp" "$CONF"; fi
}

nodes_idle() {
  local out
  out=$(sinfo -h -N -o '%N %t' 2>/dev/null) || return 1
  local n
  for n in "${NODES[@]}"; do grep -qE "^$n (idle|mix|alloc)\$" <<<"$out" || return 1; done
}

start() {
  local t0=$SECONDS
  install_missing
  write_conf
  export SLURM_CONF=$CONF
  start_munge
  if ! alive "$RUN/slurmctld.pid" >/dev/null; then
    port_free "$CTLD_PORT" || die "port $CTLD_PORT is taken (YANA_SLURMCTLD_PORT=... picks another)"
    slurmctld -i
    say "slurmctld started (port $CTLD_PORT)"
  fi
  local i n
  for i in "${!NODES[@]}"; do
    n=${NODES[$i]}
    if ! alive "$RUN/slurmd-$n.pid" >/dev/null; then
      port_free "${NODE_PORTS[$i]}" || die "port ${NODE_PORTS[$i]} (slurmd of $n) is taken"
      slurmd -N "$n"
      say "slurmd $n started (port ${NODE_PORTS[$i]})"
    fi
  done
  for i in $(seq 120); do
    if nodes_idle; then
      say "up in $((SECONDS - t0)) s: $(sinfo -h -o '%P %a %D %t %N' | tr '\n' ' ')"
      echo "export SLURM_CONF=$CONF"
      return 0
    fi
    sleep 0.5
  done
  sinfo -N >&2 || true
  die "the nodes are not idle after 60 s; see $LOG/"
}

# Stops the daemons of the pid files given as FILE:NAME, all at once: SIGTERM, SIGKILL for
# what still runs after 10 s.
stop_pidfiles() {
  local spec f what pid i left
  local -a pids=() names=()
  for spec in "$@"; do
    f=${spec%%:*} what=${spec#*:}
    if pid=$(alive "$f"); then
      kill -TERM "$pid" 2>/dev/null || true
      pids+=("$pid") names+=("$what")
    fi
    rm -f "$f"
  done
  for i in $(seq 100); do
    left=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && left=1; done
    [ "$left" = 0 ] && break
    sleep 0.1
  done
  for i in "${!pids[@]}"; do
    if kill -0 "${pids[$i]}" 2>/dev/null; then
      say "${names[$i]} (pid ${pids[$i]}) did not stop within 10 s: SIGKILL"
      kill -KILL "${pids[$i]}" 2>/dev/null || true
    fi
    say "${names[$i]} stopped"
  done
}

stop() {
  export SLURM_CONF=$CONF
  local i jobs pids
  if [ -f "$CONF" ] && alive "$RUN/slurmctld.pid" >/dev/null; then
    jobs=$(squeue -h -o %i 2>/dev/null || true)
    if [ -n "$jobs" ]; then
      say "cancelling job(s) $(echo "$jobs" | tr '\n' ' ')"
      # shellcheck disable=SC2086
      scancel $jobs 2>/dev/null || true
      # SIGTERM, then SIGKILL after KillWait (30 s).
      for i in $(seq 90); do
        [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
        sleep 0.5
      done
    fi
  fi
  local n specs=()
  for n in "${NODES[@]}"; do specs+=("$RUN/slurmd-$n.pid:slurmd $n"); done
  stop_pidfiles "${specs[@]}"
  stop_pidfiles "$RUN/slurmctld.pid:slurmctld"
  pids=$(leftovers)
  if [ -n "$pids" ]; then
    say "ending what the cluster's jobs left: $(echo "$pids" | tr '\n' ' ')"
    # shellcheck disable=SC2086
    kill -TERM $pids 2>/dev/null || true
    sleep 2
    pids=$(leftovers)
    # shellcheck disable=SC2086
    [ -z "$pids" ] || kill -KILL $pids 2>/dev/null || true
  fi
  # munged only if this script started it.
  stop_pidfiles "$RUN/munged.pid:munged"
}

status() {
  export SLURM_CONF=$CONF
  local rc=0 pid f name
  for f in "$RUN/munged.pid" "$RUN/slurmctld.pid" "$RUN"/slurmd-n[1-3].pid; do
    name=$(basename "$f" .pid)
    if pid=$(alive "$f"); then echo "$name: running (pid $pid)"
    elif [ "$name" = munged ] && munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then echo "munged: running (not started by this script)"
    else echo "$name: not running"; rc=3; fi
  done
  if alive "$RUN/slurmctld.pid" >/dev/null; then
    sinfo -N -o '%N %P %t %c' || true
    squeue || true
  fi
  echo "export SLURM_CONF=$CONF"
  return "$rc"
}

"$cmd"
