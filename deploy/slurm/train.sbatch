#!/bin/bash
# A yana training run as a Slurm job over several nodes (issue #43): the first node of the
# allocation is the learner host, every other node an actor host (deploy/README.md,
# "Training on several machines"), joined over Zenoh with mutual TLS. Submit it as it is,
# from the yana checkout (built: target/release/launcher):
#
#   sbatch deploy/slurm/train.sbatch
#   YANA_CONFIG=deploy/configs/yana.toml YANA_ACTORS_PER_NODE=8 sbatch --nodes=5 deploy/slurm/train.sbatch
#
# Options given to sbatch override the #SBATCH lines below; the YANA_* variables, set in the
# environment sbatch is run from, are (defaults in brackets):
#
#   YANA_CONFIG           the run's configuration file [the recipe built into the launcher]
#   YANA_STEPS            scene steps to train for (--steps) [the configuration's]
#   YANA_SET              more settings, space-separated KEY=VALUE, each a --set [none]
#   YANA_RUN_DIR          the run's directory, on storage every node shares
#                         [$SLURM_SUBMIT_DIR/runs/slurm-$SLURM_JOB_ID]: the learner's run in
#                         learner/ (best/ when it is done), each actor host's in actors-NODE/,
#                         the certificates in certs/ (certs/ca/ca.key: readable by you only),
#                         the hosts' logs in logs/slurm-NODE.log
#   YANA_ACTORS_PER_NODE  actors on each actor host [2]
#   YANA_LEARNER_ACTORS   actors on the learner host [0: it learns and evaluates only]
#   YANA_PORT             the learner host's port for the actor hosts (TCP) [7447]
#   YANA_BIN              the launcher [$SLURM_SUBMIT_DIR/target/release/launcher]
#   YANA_DEPLOY           yana's deploy/ directory, for make-certs.sh [$SLURM_SUBMIT_DIR/deploy]
#   YANA_LEARNER_ADDR     the learner host's address as the actor hosts reach it
#                         [NodeAddr of `scontrol show node FIRST`]
#   YANA_RESUME_SET       on a resumed run, --set KEY=VALUE that --resume takes (learning
#                         rates, train.epochs, ...: `launcher --help`, --resume) [none]
#   YANA_ACTOR_RESTARTS   times a failed actor host is started again [5]
#   YANA_CONNECT_TIMEOUT  seconds an actor host waits for the learner host [300]
#   YANA_ACTORS_STOP_S, YANA_ACTORS_END_S  seconds to wait for the actor hosts to exit after
#                         the learner host stopped [30] or finished [120]; then SIGTERM
#
# Stopping and coming back. Near the time limit Slurm sends SIGUSR1 to this script (the
# --signal line; up to a minute earlier than asked): it stops the learner host (SIGTERM: a
# clean stop, which tells the actor hosts to stop, counts what they sent last, and writes
# the checkpoint and replay journal; counts.csv says what every actor sent and what
# arrived), waits for the actor hosts to exit, and requeues the job (`scontrol requeue`).
# The job comes back under the same job id (Slurm holds it about 120 s first; `scontrol
# update jobid=ID StartTime=now` lets it start sooner, but not within a second or two of
# the requeue, or it fails for good: "Job credential revoked"), with SLURM_RESTART_COUNT=1,
# 2, ..., and resumes the run from YANA_RUN_DIR (`launcher --resume`; YANA_CONFIG,
# YANA_STEPS and YANA_SET then come from the run's config.toml). A site that preempts by
# requeueing (PreemptMode=REQUEUE) and sends the --signal on preemption
# (PreemptParameters=send_user_signal) gets the same; without that signal a preempted job
# gets SIGTERM, treated as below, and resumes when Slurm requeues it. `sbatch` again with
# the same YANA_RUN_DIR resumes a run by hand.
#
# On SIGTERM (scancel, the time limit itself, or preemption without a signal) every step
# is told to stop cleanly, and the job is not requeued: Slurm kills what has not stopped
# after KillWait (30 s by default), so a large replay buffer needs the SIGUSR1 way, with
# the lead of --signal (120 s here) longer than the learner takes to checkpoint. (Slurm's
# SIGTERM reaches every process of every step at once: the learner host's gateway leaves
# before the learner has told the actor hosts to stop, and the learner waits 20 s for their
# goodbyes before it checkpoints; measured on the test cluster, nothing was lost.)
#
# The job ends with 0 when the run has trained its budget (the learner host chose best/),
# 130 when it was stopped (resume it), or the failed host's status (deploy/README.md).
#
# Nodes are told apart by SLURMD_NODENAME (several slurmd on one machine share the host
# name): each host's shared memory is its own (YANA_IPC_PREFIX), as it must be where
# several nodes are one machine (deploy/slurm/local-cluster.sh). Two such jobs on one node
# would need different YANA_PORTs.
#
#SBATCH --job-name=yana
#SBATCH --nodes=3
#SBATCH --ntasks-per-node=1
#  Cores for the launcher on each node (the learner's threads, the evaluator, the actors):
#SBATCH --cpus-per-task=2
#SBATCH --time=12:00:00
#SBATCH --signal=B:USR1@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=%x-%j.out
#  What a site changes (remove the space after the # to use):
# SBATCH --partition=gpu
# SBATCH --account=myproject
# SBATCH --exclusive
# SBATCH --mem=0

set -euo pipefail

# Signals first: SIGUSR1 kills a bash that does not trap it. A handler only records what
# was asked, in plain assignments; the main loop below does the stopping (waits return early
# on a signal) and the next log line says which signals came. (A handler that ran a command
# substitution, as `log` did with `$(date)`, sometimes failed in bash 5.2 with "trap: line 2:
# unexpected EOF while looking for matching `)'" when scancel's SIGTERM came while the loop
# was in one; the job then stopped without its clean stop.)
STOP=""
SIGS=""
trap 'SIGS="$SIGS USR1"; [ "$STOP" = cancel ] || STOP=requeue' USR1
trap 'SIGS="$SIGS TERM"; STOP=cancel' TERM
trap 'SIGS="$SIGS INT"; STOP=cancel' INT

# A log line (after a line for each signal that came since the last one). No command
# substitutions: printf's %(...)T is bash's own clock.
log() {
  local sig
  while [ -n "$SIGS" ]; do
    sig=${SIGS##* }
    SIGS=${SIGS% *}
    case $sig in
      USR1) say "SIGUSR1 (time limit near, or preemption): stopping cleanly to requeue" ;;
      TERM) say "SIGTERM: stopping cleanly, no requeue" ;;
      INT) say "SIGINT: stopping cleanly, no requeue" ;;
    esac
  done
  [ "$#" = 0 ] || say "$*"
}
say() { printf '%(%FT%T)T yana-slurm[%s]: %s\n' -1 "${SLURM_JOB_ID:-?}" "$*"; }
die() { log "$*"; exit 1; }

[ -n "${SLURM_JOB_ID:-}" ] || die "not in a Slurm job: submit this with sbatch"
submit=${SLURM_SUBMIT_DIR:-$PWD}
RUN_DIR=${YANA_RUN_DIR:-$submit/runs/slurm-$SLURM_JOB_ID}
BIN=${YANA_BIN:-$submit/target/release/launcher}
DEPLOY=${YANA_DEPLOY:-$submit/deploy}
PORT=${YANA_PORT:-7447}
ACTORS=${YANA_ACTORS_PER_NODE:-2}
LEARNER_ACTORS=${YANA_LEARNER_ACTORS:-0}
CPUS=${SLURM_CPUS_PER_TASK:-1}
RESTART=${SLURM_RESTART_COUNT:-0}

[ -x "$BIN" ] || die "no launcher at $BIN (cargo build --release, or set YANA_BIN)"
[ -f "$DEPLOY/make-certs.sh" ] || die "no $DEPLOY/make-certs.sh (submit from the yana checkout, or set YANA_DEPLOY)"
mkdir -p "$RUN_DIR/logs"
RUN_DIR=$(cd "$RUN_DIR" && pwd -P)
if [ -f "$RUN_DIR/finished" ]; then
  log "the run in $RUN_DIR finished already (its best model: $RUN_DIR/learner/best/); nothing to do"
  exit 0
fi

mapfile -t NODES < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
[ "${#NODES[@]}" -ge 2 ] || die "needs 2 nodes at least (a learner host and an actor host); got ${NODES[*]}"
LEARNER_NODE=${NODES[0]}
ACTOR_NODES=("${NODES[@]:1}")
ADDR=${YANA_LEARNER_ADDR:-$(scontrol show node "$LEARNER_NODE" | grep -o 'NodeAddr=[^ ]*' | head -n1 | cut -d= -f2)}
[ -n "$ADDR" ] || die "no NodeAddr for node $LEARNER_NODE (set YANA_LEARNER_ADDR)"

# Certificates: one CA for the run, made once (a requeued job reuses it), and a certificate
# for the learner host and for each actor node that has none yet (a requeued job may run on
# other nodes).
CERTS=$RUN_DIR/certs
need=()
[ -f "$CERTS/learner/host.pem" ] || need+=(learner)
for n in "${ACTOR_NODES[@]}"; do [ -f "$CERTS/$n/host.pem" ] || need+=("$n"); done
if [ "${#need[@]}" -gt 0 ]; then
  bash "$DEPLOY/make-certs.sh" "$CERTS" "${need[@]}" > /dev/null
  log "certificates for ${need[*]} in $CERTS"
fi

# The learner's command: a new run, or the stopped one resumed (its config.toml says what
# it trains; the launcher refuses a new run in a directory that holds one).
L=$RUN_DIR/learner
net=(--role learner --listen "tls/0.0.0.0:$PORT" --tls "$CERTS/learner" --quiet)
if [ -f "$L/config.toml" ]; then
  learner_cmd=("$BIN" --resume "$L" "${net[@]}")
  read -r -a extra <<< "${YANA_RESUME_SET:-}"
  for kv in "${extra[@]}"; do learner_cmd+=(--set "$kv"); done
  log "resuming the run in $L (restart $RESTART)"
else
  learner_cmd=("$BIN" "${net[@]}" --actors "$LEARNER_ACTORS" --run-dir "$L")
  [ -z "${YANA_CONFIG:-}" ] || learner_cmd+=(--config "$YANA_CONFIG")
  [ -z "${YANA_STEPS:-}" ] || learner_cmd+=(--steps "$YANA_STEPS")
  read -r -a extra <<< "${YANA_SET:-}"
  for kv in "${extra[@]}"; do learner_cmd+=(--set "$kv"); done
  log "a new run in $L"
fi

# One step per node. Inside it, the node's own shared-memory namespace (several nodes may be
# one machine) and its log, appended to across requeues; and a small shell that stays
# beside the launcher, so that a stop reaches the launcher alone: signalling the step
# (scancel --signal) reaches every process of it, and a learner host's gateway that stops
# on its own SIGTERM leaves before the learner has told the actor hosts to stop. So the
# launcher and its processes ignore SIGUSR2, and the shell turns a SIGUSR2 (srun forwards
# it) into a SIGTERM to the launcher, which then stops its processes in order.
# shellcheck disable=SC2016
wrap='p=yana_${SLURM_JOB_ID}_$(printf %s "$SLURMD_NODENAME" | tr -c "A-Za-z0-9_-" _)
[ ${#p} -le 32 ] || p=yana_$(printf %s "$SLURM_JOB_ID/$SLURMD_NODENAME" | md5sum | cut -c1-20)
export YANA_IPC_PREFIX=$p
log=$0/slurm-$SLURMD_NODENAME.log
printf "%s %s: step %s on node %s (restart %s), YANA_IPC_PREFIX=%s: %s\n" "$(date +%FT%T)" "$SLURM_JOB_ID" "$SLURM_STEP_ID" "$SLURMD_NODENAME" "${SLURM_RESTART_COUNT:-0}" "$p" "$*" >> "$log"
trap "" USR2
"$@" >> "$log" 2>&1 < /dev/null &
pid=$!
trap "kill -TERM $pid 2>/dev/null" USR2 TERM INT
while :; do
  wait "$pid"; rc=$?
  kill -0 "$pid" 2>/dev/null || break
done
exit "$rc"'
step() {
  local node=$1 name=$2
  shift 2
  # --mem=0: all of the job's memory on that node (--exact alone would give the step only
  # a default share per CPU where memory is scheduled).
  srun --exact -N1 -n1 -c "$CPUS" --mem=0 -w "$node" --job-name="$name" --input=none \
    bash -c "$wrap" "$RUN_DIR/logs" "$@" &
}

declare -A PID=()   # step name -> srun pid
declare -A RC=()    # step name -> exit status, once it exited
step "$LEARNER_NODE" yana-learner "${learner_cmd[@]}"
PID[yana-learner]=$!
log "learner host $LEARNER_NODE ($ADDR:$PORT), step yana-learner: ${learner_cmd[*]}"
start_actors() {
  local n=$1
  step "$n" "yana-actors-$n" "$BIN" --role actors --connect "tls/$ADDR:$PORT" --tls "$CERTS/$n" \
    --host "$n" --actors "$ACTORS" --connect-timeout "${YANA_CONNECT_TIMEOUT:-300}" --quiet --run-dir "$RUN_DIR/actors-$n"
  PID[yana-actors-$n]=$!
  unset "RC[yana-actors-$n]"
}
for n in "${ACTOR_NODES[@]}"; do start_actors "$n"; done
log "actor hosts ${ACTOR_NODES[*]}, $ACTORS actor(s) each; logs in $RUN_DIR/logs/"

# Records the exit status of every step that has ended.
reap() {
  local s rc
  for s in "${!PID[@]}"; do
    [ -z "${RC[$s]:-}" ] || continue
    if ! kill -0 "${PID[$s]}" 2>/dev/null; then
      rc=0
      wait "${PID[$s]}" || rc=$?
      RC[$s]=$rc
      log "step $s ended with status $rc"
    fi
  done
}
# LEFT: those of the named steps still running (a variable, not output: nothing in the
# loop runs in a subshell).
running() {
  local s out=()
  for s in "$@"; do [ -n "${RC[$s]:-}" ] || out+=("$s"); done
  LEFT="${out[*]}"
}
nap() { sleep "${1:-1}" & wait $! || true; }

# Asks the named steps to stop cleanly: SIGUSR2 to their srun, which forwards it to the
# step, where it becomes a SIGTERM to the launcher (see `wrap`). (SIGTERM to srun itself
# would kill the step at once.)
signal_steps() {
  local s
  for s in "$@"; do
    [ -z "${RC[$s]:-}" ] || continue
    if kill -USR2 "${PID[$s]}" 2>/dev/null; then
      log "asked step $s to stop (SIGTERM to its launcher)"
    fi
  done
}

# Waits until the named steps ended or SECONDS passed; LEFT: the ones still running. (Not
# in a $(...): a subshell cannot wait for this shell's steps.)
LEFT=""
wait_steps() {
  local limit=$1 t0=$SECONDS
  shift
  reap
  running "$@"
  while [ -n "$LEFT" ] && [ $((SECONDS - t0)) -lt "$limit" ]; do
    nap 1
    reap
    running "$@"
  done
}

ACTOR_STEPS=()
for n in "${ACTOR_NODES[@]}"; do ACTOR_STEPS+=("yana-actors-$n"); done

# Until the learner ends, or a signal says to stop.
# An actor host that failed while the run goes on is started again under its name (it gets
# its actor indices back), as the systemd unit restarts it: up to YANA_ACTOR_RESTARTS times
# each (a host that lost its learner host for runner.link_lost_timeout_s, say: status 1). Not
# after a refusal (status 5: another run or version), which a restart would meet again.
declare -A TRIES=()
while [ -z "$STOP" ]; do
  reap
  [ -z "${RC[yana-learner]:-}" ] || break
  for n in "${ACTOR_NODES[@]}"; do
    rc=${RC[yana-actors-$n]:-}
    case "$rc" in ""|0|5|130) continue ;; esac
    [ "${TRIES[$n]:-0}" -lt "${YANA_ACTOR_RESTARTS:-5}" ] || continue
    TRIES[$n]=$((${TRIES[$n]:-0} + 1))
    log "actor host $n ended with status $rc: starting it again in 2 s (restart ${TRIES[$n]} of ${YANA_ACTOR_RESTARTS:-5}; see $RUN_DIR/logs/slurm-$n.log)"
    nap 2
    [ -z "$STOP" ] || break
    start_actors "$n"
  done
  [ -z "$STOP" ] || break
  running "${ACTOR_STEPS[@]}"
  if [ "$LEARNER_ACTORS" = 0 ] && [ -z "$LEFT" ]; then
    failed=0
    for s in "${ACTOR_STEPS[@]}"; do [ "${RC[$s]}" = 0 ] || failed=1; done
    # Restartable ones are started again above, on the next round.
    for n in "${ACTOR_NODES[@]}"; do
      case "${RC[yana-actors-$n]}" in 0|5|130) ;; *) [ "${TRIES[$n]:-0}" -ge "${YANA_ACTOR_RESTARTS:-5}" ] || failed=0 ;; esac
    done
    if [ "$failed" = 1 ]; then
      log "every actor host ended, not all of them well (see $RUN_DIR/logs/): stopping the learner host, which has no actors left"
      STOP=failed
      break
    fi
  fi
  nap 2
done
log  # the signal that ended the loop, if one did

case "$STOP" in
  requeue|failed)
    # The learner host first: it tells the actor hosts to stop, collects their actors'
    # goodbyes and last transitions, then checkpoints; each actor host exits once its
    # actors' last transitions were counted. (Actor hosts stopped first leave the learner
    # waiting 20 s for goodbyes that do not come.)
    signal_steps yana-learner
    wait_steps 100000 yana-learner
    wait_steps "${YANA_ACTORS_STOP_S:-30}" "${ACTOR_STEPS[@]}"
    if [ -n "$LEFT" ]; then
      log "actor step(s) $LEFT still running after the learner host stopped: stopping them"
      # shellcheck disable=SC2086
      signal_steps $LEFT
      # shellcheck disable=SC2086
      wait_steps 30 $LEFT
    fi
    ;;
  cancel)
    # Slurm's own SIGTERM reached the steps too (scancel, time limit): make sure, then wait;
    # Slurm kills what is left after KillWait.
    running yana-learner "${ACTOR_STEPS[@]}"
    # shellcheck disable=SC2086
    signal_steps $LEFT
    wait_steps 600 yana-learner "${ACTOR_STEPS[@]}"
    ;;
esac

lrc=${RC[yana-learner]:-}
if [ "$lrc" = 0 ] && [ "$STOP" != failed ]; then
  # The budget is trained (or it was, just as a signal came): the learner host told the
  # actor hosts to stop, and each exits once its last transitions were counted.
  touch "$RUN_DIR/finished"
  wait_steps "${YANA_ACTORS_END_S:-120}" "${ACTOR_STEPS[@]}"
  if [ -n "$LEFT" ]; then
    log "actor step(s) $LEFT still running after the run ended: stopping them"
    # shellcheck disable=SC2086
    signal_steps $LEFT
    # shellcheck disable=SC2086
    wait_steps 60 $LEFT
  fi
  log "the run finished: best model in $L/best/ (counts: $L/counts.csv, logs: $RUN_DIR/logs/)"
  exit 0
fi

if [ -z "$STOP" ]; then
  # The learner host ended by itself, without its budget: a failure (or a stop nobody here
  # asked for). The actor hosts have no run left.
  log "the learner host ended with status $lrc before its budget (see $RUN_DIR/logs/slurm-$LEARNER_NODE.log): stopping the actor hosts"
  running "${ACTOR_STEPS[@]}"
  # shellcheck disable=SC2086
  signal_steps $LEFT
  wait_steps 60 "${ACTOR_STEPS[@]}"
  exit "${lrc:-1}"
fi

if [ "$STOP" = requeue ]; then
  if [ "$lrc" = 130 ]; then
    log "stopped cleanly (checkpoint in $L/checkpoint/); requeueing job $SLURM_JOB_ID to resume"
    # The requeue ends this script with a SIGTERM (trapped: nothing is left to stop).
    if scontrol requeue "$SLURM_JOB_ID"; then
      exit 0
    fi
    log "scontrol requeue failed (a partition or job without requeue?): resume with sbatch and YANA_RUN_DIR=$RUN_DIR"
  else
    log "the learner host ended with status $lrc, not a clean stop (130): not requeued; see $RUN_DIR/logs/slurm-$LEARNER_NODE.log"
    exit "${lrc:-1}"
  fi
  exit 130
fi

if [ "$STOP" = failed ]; then
  exit 1
fi
log "stopped (learner host status $lrc); resume with sbatch and YANA_RUN_DIR=$RUN_DIR"
exit 130
