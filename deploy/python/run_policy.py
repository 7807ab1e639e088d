#!/usr/bin/env python3
"""How a robot stack feeds an exported yana policy (`launcher export-model --format onnx`):
from what a robot has, a laser scan, its pose and velocity, its goal, and the poses and
velocities of the agents around it, to the network's 25 + 7*K inputs (25 + 10*K for a model
trained with `td3.edge_types`: each edge then ends in a one-hot of what it is; 4 more values an edge
with `td3.edge_prediction`: where it will be after 1 s and 2 s at constant velocity), then to (v, w)
in m/s and rad/s. The feature code mirrors shared/src/features.rs (Eqs. 3-6 of the paper); yana's
tests check the two agree on observations recorded in its simulator.

    policy = Policy("actor.onnx")
    v, w = policy.command(scan, scan_angle_min, scan_angle_increment, pose, last_cmd, goal, others)

`pose` is (x, y, heading) in the world (map) frame, metres and radians; `last_cmd` the (v, w)
the robot executed last; `goal` (x, y); `others` a list of (x, y, heading, v, w) of the other
robots, machinery and people (for a person or a machine: its measured speed and turn rate),
each with a sixth value, what it is (ROBOT, MACHINE or PERSON), where the model has edge types
(metadata `edge_types = true`; a five-value agent is taken as a robot).
"""
import math
import sys

import numpy as np

LIDAR_SECTORS = 20
EDGE_DIM = 7
# What an agent is, for a model with edge types (shared/src/state.rs, EdgeKind).
ROBOT, MACHINE, PERSON = 0, 1, 2
# Horizons of the constant-velocity prediction, seconds (PREDICTION_HORIZONS_S, shared/src/lib.rs).
HORIZONS_S = (1.0, 2.0)


def lidar_sectors(ranges, angle_min, angle_increment, range_max=10.0):
    """The 20 values of the node: the minimum range over each 9 degree sector of the front
    half (index 0 the rightmost, -90..-81 degrees; 19 the leftmost), capped at `range_max`.
    Beams outside [-90, 90] degrees, NaN or infinite readings are left out."""
    out = np.full(LIDAR_SECTORS, range_max, dtype=np.float32)
    sector = math.pi / LIDAR_SECTORS
    for i, r in enumerate(ranges):
        a = angle_min + i * angle_increment
        if not math.isfinite(r) or a < -math.pi / 2 or a > math.pi / 2:
            continue
        k = min(int((a + math.pi / 2) / sector), LIDAR_SECTORS - 1)
        out[k] = min(out[k], r)
    return np.minimum(out, range_max)


def relative_bearing(hx, hy, tx, ty):
    """cos and sin of the angle from the unit heading (hx, hy) to the vector (tx, ty),
    Eqs. (3)-(4); a zero-length target is straight ahead."""
    norm = math.hypot(tx, ty)
    if norm < 1e-6:
        return 1.0, 0.0
    return (hx * tx + hy * ty) / norm, (hx * ty - hy * tx) / norm


def node_features(sectors, pose, last_cmd, goal):
    """Eq. (5): the 20 lidar sectors, goal distance, cos and sin of the goal bearing, last v and w."""
    x, y, heading = pose
    hc, hs = math.cos(heading), math.sin(heading)
    tx, ty = goal[0] - x, goal[1] - y
    c, s = relative_bearing(hc, hs, tx, ty)
    return np.concatenate([np.asarray(sectors, dtype=np.float32), np.array([math.hypot(tx, ty), c, s, last_cmd[0], last_cmd[1]], dtype=np.float32)])


def edge_features(pose, other, types=False, prediction=False):
    """Eq. (6) of agent `other` = (x, y, heading, v, w[, kind]) seen from `pose`: its v and w,
    the distance, cos and sin of its bearing from the ego's heading, cos and sin of its heading
    minus the ego's; with `types`, then 1 at 7 + kind and 0 at the other two kinds; with
    `prediction`, then for each horizon h its position after h seconds straight on at v, in
    the ego's frame (forward, left)."""
    x, y, heading = pose
    ox, oy, oh, ov, ow = other[:5]
    kind = int(other[5]) if len(other) > 5 else ROBOT
    hc, hs = math.cos(heading), math.sin(heading)
    dx, dy = ox - x, oy - y
    co, so = relative_bearing(hc, hs, dx, dy)
    oc, os_ = math.cos(oh), math.sin(oh)
    d, ca, sa = math.hypot(dx, dy), hc * oc + hs * os_, hc * os_ - hs * oc
    e = [ov, ow, d, co, so, ca, sa]
    if types:
        e += [1.0 if kind == k else 0.0 for k in (ROBOT, MACHINE, PERSON)]
    if prediction:
        for h in HORIZONS_S:
            e += [d * co + h * ov * ca, d * so + h * ov * sa]
    return np.array(e, dtype=np.float32)


class Policy:
    """An exported actor in onnxruntime, with the limits of its metadata."""

    def __init__(self, path):
        import onnxruntime as ort

        self.session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
        meta = self.session.get_modelmeta().custom_metadata_map
        self.v = (float(meta.get("v_min", 0.0)), float(meta.get("v_max", 0.5)))
        self.w = (float(meta.get("omega_min", -1.0)), float(meta.get("omega_max", 1.0)))
        self.range_max = float(meta.get("lidar_range_m", 10.0))
        self.types = meta.get("edge_types", "false") == "true"
        self.prediction = meta.get("edge_prediction", "false") == "true"
        self.edge_width = int(meta.get("edge_dim", EDGE_DIM))
        if meta.get("shield", "false") == "true":
            # yana evaluates this actor behind its stranger shield (ORCA's velocity where the
            # network's command would run into a machine or a walker); the file holds the
            # network alone, and so does this class.
            print(f"{path}: evaluated behind yana's stranger shield, which this file does not hold: the network drives alone", file=sys.stderr)

    def command(self, ranges, angle_min, angle_increment, pose, last_cmd, goal, others):
        """(v, w) in m/s and rad/s for one robot."""
        node = node_features(lidar_sectors(ranges, angle_min, angle_increment, self.range_max), pose, last_cmd, goal)[None, :]
        edges = np.array([edge_features(pose, o, self.types, self.prediction) for o in others], dtype=np.float32).reshape(1, len(others), self.edge_width)
        mask = np.ones((1, len(others)), dtype=np.float32)
        (a,) = self.session.run(["action"], {"node": node, "edges": edges, "mask": mask})
        lerp = lambda t, lo, hi: lo + (float(np.clip(t, -1.0, 1.0)) + 1.0) * 0.5 * (hi - lo)
        return lerp(a[0, 0], *self.v), lerp(a[0, 1], *self.w)


def check_recorded(path):
    """yana's test: recomputes the features of recorded simulator observations (JSON written
    by yana) and compares them with yana's own, to 1e-5. Returns the worst difference."""
    import json

    worst = 0.0
    for r in json.load(open(path)):
        sector_angles = [-math.pi / 2 + (k + 0.5) * math.pi / LIDAR_SECTORS for k in range(LIDAR_SECTORS)]
        sectors = lidar_sectors(r["lidar"], sector_angles[0], math.pi / LIDAR_SECTORS)
        node = node_features(sectors, r["pose"], r["last_cmd"], r["goal"])
        width = r.get("edge_width", EDGE_DIM)
        types, prediction = r.get("edge_types", False), r.get("edge_prediction", False)
        edges = np.array([edge_features(r["pose"], o, types, prediction) for o in r["others"]], dtype=np.float32).reshape(-1, width)
        want_node = np.array(r["node"], dtype=np.float32)
        want_edges = np.array(r["edges"], dtype=np.float32).reshape(-1, width)
        worst = max(worst, float(np.abs(node - want_node).max()), float(np.abs(edges - want_edges).max()) if len(edges) else 0.0)
    return worst


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--check":
        w = check_recorded(sys.argv[2])
        print(f"features agree with yana's: worst difference {w:.2e}")
        sys.exit(0 if w <= 1e-5 else 1)
    print(__doc__)
