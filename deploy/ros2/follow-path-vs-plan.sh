#!/usr/bin/env bash
# Issue #44: does the closed loop through Nav2's follow_path action reach the goal as often as
# through the `plan` topic? For each waypoint scene and 2, 3, 4 robots: drive nodes and
# `sim --ros2 --waypoints`, once with the nodes following the simulator's `plan`, once with
# `--follow-path` and deploy/python/nav2_bt.py playing Nav2's navigator (each robot's plan
# forwarded as its follow_path goal, over Cyclone DDS). Writes a CSV row per run.
#
#   deploy/ros2/follow-path-vs-plan.sh [LAUNCHER] [OUT.csv]
#   (default: target/release/launcher, results/ros2/follow-path-vs-plan.csv)
set -euo pipefail
cd "$(dirname "$0")/../.."
launcher=${1:-target/release/launcher}
out=${2:-results/ros2/follow-path-vs-plan.csv}
model=results/models/yana
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
echo "scene,robots,through,reached,collided,scene_steps,succeeded_results" > "$out"
domain=150
for scene in deploy/scenarios-waypoints/*.toml; do
  for k in 2 3 4; do
    for through in plan follow_path; do
      domain=$((domain + 1))
      names=(); for i in $(seq 1 "$k"); do names+=("robot_$i"); done
      pids=()
      for i in $(seq 1 "$k"); do
        others=$(printf '%s\n' "${names[@]}" | grep -vx "robot_$i" | paste -sd,)
        extra=(); [ "$through" = follow_path ] && extra=(--follow-path)
        "$launcher" drive --model "$model+noshield" --namespace "robot_$i" --neighbours "$others" \
            --domain-id "$domain" "${extra[@]}" 2> "$tmp/node-$i.log" & pids+=($!)
      done
      bt=""
      if [ "$through" = follow_path ]; then
        robots=$(printf '"%s",' "${names[@]}"); robots="[${robots%,}]"
        echo "{\"domain\": $domain, \"phase\": \"plans\", \"robots\": $robots}" > "$tmp/spec.json"
        python3 deploy/python/nav2_bt.py "$tmp/spec.json" "$tmp/bt.json" > "$tmp/bt.log" 2>&1 & bt=$!
      fi
      said=$("$launcher" sim --ros2 --scenario "$scene" --robots "$k" --waypoints --domain-id "$domain" \
          --config "$model/config.toml" --answer-timeout-s 30 2>&1 | grep 'at their goals')
      succeeded=""
      if [ -n "$bt" ]; then
        sleep 1; kill -TERM "$bt" 2>/dev/null || true; wait "$bt" 2>/dev/null || true
        succeeded=$(python3 -c "import json; r=json.load(open('$tmp/bt.json')).get('results', {}); print(sum(v['status']=='SUCCEEDED' for v in r.values()))")
      fi
      kill -TERM "${pids[@]}" 2>/dev/null || true; wait "${pids[@]}" 2>/dev/null || true
      # "sim --ros2: 3 of 3 at their goals, 0 collided, 286 scene steps in 2.01 s"
      reached=$(sed -E 's/.*: ([0-9]+) of [0-9]+ at their goals.*/\1/' <<< "$said")
      collided=$(sed -E 's/.*goals, ([0-9]+) collided.*/\1/' <<< "$said")
      steps=$(sed -E 's/.*collided, ([0-9]+) scene steps.*/\1/' <<< "$said")
      name=$(basename "$scene" .toml)
      echo "$name,$k,$through,$reached,$collided,$steps,$succeeded" | tee -a "$out"
    done
  done
done
