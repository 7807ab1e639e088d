#!/usr/bin/env bash
# A two-host run on one machine, for trying the multi-host setup before using real machines:
# a learner host and an actor host, each in its own network namespace (joined by a veth
# pair, 10.77.250.1 <-> 10.77.250.2) and its own mount namespace with private /dev/shm and
# /tmp/iceoryx2, so that they share nothing but the network and data can only cross over
# Zenoh. Needs root and iproute2. The tests do the same (tests/tests/multihost.rs).
#
#   sudo bash deploy/multihost/two-hosts-on-one-machine.sh [STEPS] [ACTORS_ON_ACTOR_HOST]
#
# Logs and run directories go to ./runs/two-hosts/.
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-3000}
actors=${2:-2}
[ "$(id -u)" = 0 ] || { echo "needs root (network namespaces)" >&2; exit 1; }
command -v ip >/dev/null || { echo "needs iproute2 (bash deploy/setup.sh installs it)" >&2; exit 1; }
cargo build --release --workspace
exe=$PWD/target/release/launcher
out=$PWD/runs/two-hosts
rm -rf "$out" && mkdir -p "$out" /tmp/iceoryx2
L=yana-l-$$ A=yana-a-$$
cleanup() { ip netns del "$L" 2>/dev/null || true; ip netns del "$A" 2>/dev/null || true; }
trap cleanup EXIT
ip netns add "$L" && ip netns add "$A"
ip link add "vl$$" type veth peer name "va$$"
ip link set "vl$$" netns "$L" && ip link set "va$$" netns "$A"
ip -n "$L" addr add 10.77.250.1/24 dev "vl$$" && ip -n "$A" addr add 10.77.250.2/24 dev "va$$"
for ns in "$L" "$A"; do ip -n "$ns" link set lo up; done
ip -n "$L" link set "vl$$" up && ip -n "$A" link set "va$$" up
# A host: its network namespace, private shared memory, the launcher.
host() { local ns=$1; shift; ip netns exec "$ns" unshare -m sh -c \
  'mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp/iceoryx2 && exec "$0" "$@"' "$exe" "$@"; }
bash "$(dirname "$0")/../make-certs.sh" "$out/certs" demo-l demo-b > /dev/null
host "$L" --role learner --listen tls/10.77.250.1:7447 --tls "$out/certs/demo-l" --actors 1 --steps "$steps" --quiet \
  --run-dir "$out/learner" --set train.steps_per_epoch=1000 > "$out/learner.log" 2>&1 &
lp=$!
host "$A" --role actors --connect tls/10.77.250.1:7447 --tls "$out/certs/demo-b" --actors "$actors" --host demo-b --quiet \
  --run-dir "$out/actors" > "$out/actors.log" 2>&1 &
ap=$!
echo "learner host: $out/learner.log, actor host: $out/actors.log (tail -f them)"
wait $lp; lrc=$?
wait $ap; arc=$?
echo "learner host exited $lrc, actor host exited $arc"
echo "--- counts.csv (actor 0 is on the learner host, 1.. on the actor host)"
cat "$out/learner/counts.csv"
