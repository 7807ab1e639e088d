#!/usr/bin/env python3
"""Reads the recordings `launcher sim --record DIR` wrote, with the Rerun SDK, and checks
them against the simulator's own account of each episode (`episode_NNN.json` beside each
`episode_NNN.rrd`): the entity paths, the number of steps on the `step` timeline, every
robot's final position, and one collision event per robot that collided.

Usage: check_rerun.py DIR        (prints one line per episode; exits 1 on a mismatch)
       check_rerun.py --live FILE  (a live stream saved by `rerun --save FILE`: checks that
                                    it holds a room, robots and steps; prints what it holds)

rerun-sdk 0.36 reads recordings with `rerun.experimental.RrdReader`; 0.41 and later with
`rerun.chunk.RrdReader` (the same API).
"""
import glob
import json
import os
import sys

import rerun as rr


def reader(path):
    mod = getattr(rr, "chunk", None)
    if mod is None or not hasattr(mod, "RrdReader"):
        import rerun.experimental as mod
    return mod.RrdReader(path)


def column(batch, suffix):
    """The column of `batch` whose name ends with `suffix` (e.g. `Points2D:positions`)."""
    for name in batch.schema.names:
        if name.endswith(suffix):
            return batch.column(name).to_pylist()
    return None


def read(path):
    """entity path -> list of (step or None, {component suffix: value}) rows."""
    rows = {}
    for chunk in reader(path).stream():
        batch = chunk.to_record_batch()
        steps = batch.column("step").to_pylist() if "step" in batch.schema.names else [None] * batch.num_rows
        entity = chunk.entity_path.lstrip("/")
        out = rows.setdefault(entity, [])
        cols = {s: column(batch, s) for s in ("Points2D:positions", "TextLog:text", "TextLog:level", "LineStrips2D:strips")}
        for r in range(batch.num_rows):
            out.append((steps[r], {k: v[r] for k, v in cols.items() if v is not None and v[r] is not None}))
    return rows


def check(rrd, summary):
    problems = []
    rows = read(rrd)
    paths = set(rows)
    n = len(summary["robots"])
    want = {"world/room", "events"}
    want |= {f"world/robots/{i}" for i in range(n)} | {f"world/robots/{i}/heading" for i in range(n)}
    want |= {f"world/robots/{i}/trail" for i in range(n)} | {f"world/goals/{i}" for i in range(n)}
    want |= {f"world/obstacles/{k}" for k in range(summary["obstacles"])}
    want |= {f"world/machinery/{k}" for k in range(summary["machinery"])}
    want |= {f"world/walkers/{k}" for k in range(summary["walkers"])}
    want.add("world/robots/0/lidar")
    missing = sorted(want - paths)
    if missing:
        problems.append(f"missing entities {missing}")
    extra = sorted(p for p in paths if p.startswith("world/robots/") and int(p.split("/")[2]) >= n)
    if extra:
        problems.append(f"entities of robots that do not exist: {extra}")
    for i, end in enumerate(summary["robots"]):
        pts = [(s, c["Points2D:positions"]) for s, c in rows.get(f"world/robots/{i}", []) if s is not None and "Points2D:positions" in c]
        if not pts:
            problems.append(f"robot {i}: no positions")
            continue
        steps = sorted({s for s, _ in pts})
        if steps != list(range(summary["steps"] + 1)):
            problems.append(f"robot {i}: steps {steps[0]}..{steps[-1]} ({len(steps)} of them), want 0..{summary['steps']}")
        last_step, last = max(pts, key=lambda t: t[0])
        x, y = last[0]
        if abs(x - end["x"]) > 1e-5 or abs(y - end["y"]) > 1e-5:
            problems.append(f"robot {i}: final position ({x}, {y}) at step {last_step}, the simulator says ({end['x']}, {end['y']})")
    collisions = [c["TextLog:text"] for _, c in rows.get("events", []) if "collided" in c.get("TextLog:text", "")]
    want_c = sum(r["ending"] == "collision" for r in summary["robots"])
    if len(collisions) != want_c:
        problems.append(f"{len(collisions)} collision events, the simulator ended {want_c} robots by collision")
    if want_c and "world/collisions" not in paths:
        problems.append("collisions but no world/collisions marker")
    return problems, len(paths)


def live(path):
    rows = read(path)
    steps = {s for s, _ in rows.get("world/robots/0", []) if s is not None}
    robots = sorted({p.split("/")[2] for p in rows if p.startswith("world/robots/")})
    episodes = sum("started" in c.get("TextLog:text", "") for _, c in rows.get("events", []))
    print(f"live stream: {len(rows)} entities, robots {robots}, {len(steps)} steps of robot 0 (up to {max(steps, default=0)}), {episodes} episode starts")
    missing = [p for p in ("world/room", "world/robots/0", "world/goals/0", "events") if p not in rows]
    if missing or not steps:
        print(f"missing {missing}" if missing else "no steps")
        sys.exit(1)


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--live":
        return live(sys.argv[2])
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    files = sorted(glob.glob(os.path.join(sys.argv[1], "episode_*.rrd")))
    if not files:
        sys.exit(f"no episode_*.rrd in {sys.argv[1]}")
    bad = 0
    for rrd in files:
        with open(rrd[: -len(".rrd")] + ".json") as f:
            summary = json.load(f)
        problems, entities = check(rrd, summary)
        ends = ", ".join(f"{r['ending']} at ({r['x']:.3f}, {r['y']:.3f})" for r in summary["robots"])
        print(f"{os.path.basename(rrd)}: {entities} entities, {summary['steps']} steps, robots: {ends}: {'OK' if not problems else 'MISMATCH'}")
        for p in problems:
            print(f"  {p}")
        bad += bool(problems)
    print(f"rerun-sdk {rr.__version__}: {len(files) - bad} of {len(files)} recordings match the simulator")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
