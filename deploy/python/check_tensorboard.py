#!/usr/bin/env python3
"""Reads a yana run directory's TensorBoard event files with TensorBoard's own reader (the
event accumulator of the `tensorboard` package) and checks that they hold every row of the
run's metrics.csv: the same tags, the scene step as the step, the same values (as float32).

    python3 deploy/python/check_tensorboard.py RUN_DIR

Prints one line per tag and exits 1 on the first difference.
"""
import csv
import struct
import sys
from collections import defaultdict

from tensorboard.backend.event_processing import event_accumulator


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def main(run_dir: str) -> int:
    acc = event_accumulator.EventAccumulator(run_dir, size_guidance={event_accumulator.SCALARS: 0})
    acc.Reload()
    board = {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}
    rows = defaultdict(list)
    with open(f"{run_dir}/metrics.csv", newline="") as f:
        for r in csv.DictReader(f):
            rows[r["name"]].append((int(r["scene_steps"]), f32(float(r["value"]))))
    if set(board) != set(rows):
        print(f"tags differ: only in TensorBoard {sorted(set(board) - set(rows))}, only in metrics.csv {sorted(set(rows) - set(board))}")
        return 1
    for tag in sorted(rows):
        want, got = rows[tag], board[tag]
        if len(want) != len(got):
            print(f"{tag}: {len(got)} events, {len(want)} rows")
            return 1
        for (ws, wv), (gs, gv) in zip(want, got):
            if ws != gs or not (wv == gv or abs(wv - gv) <= 1e-6 * max(1.0, abs(wv))):
                print(f"{tag}: event at step {gs} = {gv}, row at step {ws} = {wv}")
                return 1
        print(f"{tag}: {len(got)} events, steps {got[0][0]}..{got[-1][0]}, match")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
