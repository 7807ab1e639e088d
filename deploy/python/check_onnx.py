#!/usr/bin/env python3
"""Runs an exported actor (ACTOR.onnx) in onnxruntime on the observations of CASES.json
(written by yana's test) and compares with the actions yana computed, to 1e-5.

    python3 deploy/python/check_onnx.py ACTOR.onnx CASES.json
"""
import json
import sys

import numpy as np
import onnxruntime as ort


def main(model_path, cases_path):
    session = ort.InferenceSession(model_path, providers=["CPUExecutionProvider"])
    names = sorted(i.name for i in session.get_inputs())
    assert names == ["edges", "mask", "node"], names
    worst = 0.0
    cases = json.load(open(cases_path))
    for c in cases:
        n, k = c["n"], c["k"]
        feed = {
            "node": np.array(c["node"], dtype=np.float32).reshape(n, 25),
            "edges": np.array(c["edges"], dtype=np.float32).reshape(n, k, c.get("d", 7)),
            "mask": np.array(c["mask"], dtype=np.float32).reshape(n, k),
        }
        (got,) = session.run(["action"], feed)
        err = float(np.abs(got - np.array(c["action"], dtype=np.float32).reshape(n, 2)).max())
        worst = max(worst, err)
        if err > 1e-5:
            print(f"K = {k}: onnxruntime differs from yana by {err}")
            return 1
    meta = session.get_modelmeta().custom_metadata_map
    print(f"{len(cases)} cases, {sum(c['n'] for c in cases)} observations, edge_embedder {meta.get('edge_embedder')}, onnxruntime {ort.__version__}: worst difference {worst:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
