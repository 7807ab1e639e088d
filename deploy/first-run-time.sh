#!/usr/bin/env bash
# How long a newcomer waits (issue #45): clones this repository into a fresh directory, runs
# the README's first command there with `--timings`, and stops it at its first training
# progress line. Prints the seconds to each stage and writes, into OUT (default
# results/build-time): first-run.csv (stage,seconds) and first-build-units.csv (every compile
# unit: start, duration, end, from cargo's timing report).
#   bash deploy/first-run-time.sh [OUT]
# Crates' sources come from cargo's registry cache as on any machine that has built once
# (`cargo fetch` downloads them otherwise); nothing else should run meanwhile.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
out=$(realpath -m "${1:-$repo/results/build-time}")
dir=$(mktemp -d /tmp/yana-first-run.XXXXXX)
trap 'pkill -TERM -f "$dir/target/release/launcher" 2>/dev/null || true; rm -rf "$dir"' EXIT
git clone -q "$repo" "$dir/yana"
cd "$dir/yana"
export CARGO_TARGET_DIR="$dir/target"
t0=$(date +%s.%N)
bash deploy/setup.sh
t1=$(date +%s.%N)
log="$dir/run.log"
# The README's first command, with cargo's timing report; its progress lines go to the log.
(cargo run --release -p yana-launcher --timings -- --actors 2 --run-dir "$dir/run" > "$log" 2>&1 &)
built="" first=""
while [ -z "$first" ]; do
  sleep 0.5
  now=$(date +%s.%N)
  if [ -z "$built" ] && grep -q 'Running `' "$log"; then built=$now; fi
  if grep -qE '[0-9]+/[0-9]+ steps \|' "$log"; then first=$now; fi
  if ! pgrep -f "cargo run --release -p yana-launcher --timings" >/dev/null && [ -z "$first" ] && ! pgrep -f "$dir/target/release/launcher" >/dev/null; then
    echo "the run ended before a progress line:" >&2; tail -20 "$log" >&2; exit 1
  fi
done
line=$(grep -m1 -E '[0-9]+/[0-9]+ steps \|' "$log")
pkill -INT -f "$dir/target/release/launcher" || true
sleep 2
mkdir -p "$out"
python3 - "$t0" "$t1" "$built" "$first" "$line" "$out" "$(git rev-parse --short HEAD)" "$CARGO_TARGET_DIR" <<'PY'
import csv, glob, json, re, sys
t0, t1, built, first = map(float, sys.argv[1:5])
line, out, commit, target = sys.argv[5:9]
rows = [("set-up (deploy/setup.sh)", t1 - t0), ("build (cargo, to `Running`)", built - t1),
        ("start to the first progress line", first - built), ("total: the first progress line", first - t0)]
with open(f"{out}/first-run.csv", "w", newline="") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(["stage", "seconds", "commit"])
    for name, s in rows:
        w.writerow([name, f"{s:.1f}", commit])
html = open(sorted(glob.glob(f"{target}/cargo-timings/cargo-timing-*.html"))[-1]).read()
units = json.loads(re.search(r"const UNIT_DATA = (\[.*?\]);", html, re.S).group(1))
with open(f"{out}/first-build-units.csv", "w", newline="") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(["unit", "version", "target", "start_s", "duration_s", "end_s"])
    for u in sorted(units, key=lambda u: -u["duration"]):
        w.writerow([u["name"], u["version"], u.get("target", "").strip(), round(u["start"], 1), round(u["duration"], 1), round(u["start"] + u["duration"], 1)])
for name, s in rows:
    print(f"{name:40s} {s:7.1f} s")
print(f"{len(units)} compile units, {sum(u['duration'] for u in units):.0f} s of compile time; first line: {line.strip()}")
PY
