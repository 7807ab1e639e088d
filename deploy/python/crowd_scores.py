#!/usr/bin/env python3
"""The crowd suite's validation score of every model in `launcher eval --suite crowd-validation`
CSVs (issue #42): success minus mean collisions per robot, averaged over the suite's 12
settings, with its standard error.

    python3 deploy/python/crowd_scores.py results/crowd/validation/*.csv > results/crowd/validation/scores.csv

The standard error treats each robot of each run as one sample of its setting, and a run's
success and collision as exclusive outcomes (a robot that collides does not arrive): per
setting var(s - c) = p_s + p_c - (p_s - p_c)^2, over runs x robots samples; the mean of 12
independent settings then has SE = sqrt(sum var_i / n_i) / 12. For 4 robots, whose outcomes
within a run are not independent and whose collisions per run can exceed 1 per robot, this is
an approximation. A model found in several files is scored from the first.
"""
import csv
import math
import sys


def scores(paths):
    seen, out = set(), []
    for path in paths:
        rows = list(csv.DictReader(open(path)))
        for method in dict.fromkeys(r["method"] for r in rows):
            if method in seen:
                continue
            seen.add(method)
            mine = [r for r in rows if r["method"] == method]
            total, var = 0.0, 0.0
            for r in mine:
                robots, runs = int(r["robots"]), int(r["runs"])
                ps, pc = float(r["success_rate"]), float(r["mean_collisions"]) / robots
                total += ps - pc
                var += max(ps + pc - (ps - pc) ** 2, 0.0) / (runs * robots)
            n = len(mine)
            out.append((method, path, n, total / n, math.sqrt(var) / n))
    return out


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: crowd_scores.py EVAL.csv [EVAL.csv ...]")
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(["model", "file", "settings", "score", "score_se"])
    for method, path, n, score, se in scores(sys.argv[1:]):
        w.writerow([method, path, n, f"{score:.4f}", f"{se:.4f}"])
