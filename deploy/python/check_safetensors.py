#!/usr/bin/env python3
"""Checks an exported actor against yana's own actions: loads ACTOR.safetensors with the
`safetensors` package, runs the NumPy forward pass of yana_policy.py (and the PyTorch one
where torch is installed) on the observations of CASES.json (written by yana's test), and
compares with the actions yana computed, to 1e-5.

    python3 deploy/python/check_safetensors.py ACTOR.safetensors CASES.json
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from yana_policy import NumpyActor, read_metadata  # noqa: E402


def main(actor_path, cases_path):
    actor = NumpyActor.load(actor_path)
    meta = read_metadata(actor_path)
    cases = json.load(open(cases_path))
    worst = 0.0
    for c in cases:
        n, k = c["n"], c["k"]
        node = np.array(c["node"], dtype=np.float32).reshape(n, 25)
        edges = np.array(c["edges"], dtype=np.float32).reshape(n, k, c.get("d", 7))
        mask = np.array(c["mask"], dtype=np.float32).reshape(n, k)
        want = np.array(c["action"], dtype=np.float32).reshape(n, 2)
        got = actor(node, edges, mask)
        err = float(np.abs(got - want).max())
        worst = max(worst, err)
        if err > 1e-5:
            print(f"K = {k}: the exported actor differs from yana's by {err}")
            return 1
        try:
            import torch
            from yana_policy import torch_actor

            t = torch_actor(actor_path)(torch.from_numpy(node), torch.from_numpy(edges), torch.from_numpy(mask)).detach().numpy()
            if float(np.abs(t - want).max()) > 1e-5:
                print(f"K = {k}: the PyTorch module differs from yana's")
                return 1
        except ImportError:
            pass
    print(f"{len(cases)} cases, {sum(c['n'] for c in cases)} observations, edge_embedder {meta.get('edge_embedder')}: worst difference {worst:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
