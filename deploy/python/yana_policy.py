"""A yana actor exported with `launcher export-model --format safetensors`, in NumPy and in
PyTorch: the same forward pass as yana's own (shared/src/model.rs).

    from yana_policy import NumpyActor
    actor = NumpyActor.load("actor.safetensors")
    action = actor(node, edges, mask)      # [N, 25], [N, K, 7 or 10], [N, K] -> [N, 2] in [-1, 1]

`node` is the ego's 25 values (20 lidar sectors in metres, goal distance, cos and sin of the
goal bearing, last v and w), `edges` one row of 7 per other agent (its v and w, distance,
cos and sin of its bearing, cos and sin of its heading relative to the ego's), `mask` 1 for
a row that holds an agent, 0 for padding; K may be 0. A model trained with
`td3.edge_attention` (metadata `edge_attention = true`, an `attention.weight` tensor and no
bias) weighs the agents by a softmax over `attention.weight · h` instead of taking the max,
masked rows at -1e9. The metadata (`actor.metadata`) holds
the limits that map the action to (v, w): v = v_min + (a0 + 1) / 2 (v_max - v_min), the same
for w.
"""
import json
import struct

import numpy as np

LAYERS = ("edge1", "edge2", "attention", "node", "hidden", "out")
MASKED_SCORE = 1e9


def read_metadata(path):
    """The `__metadata__` of a safetensors file (no dependency needed)."""
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        return json.loads(f.read(n)).get("__metadata__", {})


def celu(x):
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0)))


class NumpyActor:
    """The actor network in NumPy (float32), weights `[out, in]` as torch.nn.Linear keeps them."""

    def __init__(self, tensors, metadata):
        self.t = {k: np.asarray(v, dtype=np.float32) for k, v in tensors.items()}
        self.metadata = metadata
        self.edge_embedder = "edge1.weight" in self.t

    @classmethod
    def load(cls, path):
        from safetensors.numpy import load_file

        return cls(load_file(path), read_metadata(path))

    def linear(self, name, x):
        y = x @ self.t[name + ".weight"].T
        return y + self.t[name + ".bias"] if name + ".bias" in self.t else y

    def __call__(self, node, edges=None, mask=None):
        node = np.asarray(node, dtype=np.float32)
        n = celu(self.linear("node", node))
        if self.edge_embedder:
            k = 0 if edges is None else edges.shape[1]
            if k == 0:
                e = -np.ones((node.shape[0], 80), dtype=np.float32)
            else:
                h = celu(self.linear("edge2", celu(self.linear("edge1", np.asarray(edges, dtype=np.float32)))))
                m = np.ones(edges.shape[:2], dtype=np.float32) if mask is None else np.asarray(mask, dtype=np.float32)
                if "attention.weight" in self.t:
                    s = self.linear("attention", h)[..., 0] * m + (m - 1.0) * MASKED_SCORE
                    h = h * m[..., None] + (m[..., None] - 1.0)
                    a = np.exp(s - s.max(axis=1, keepdims=True))
                    a /= a.sum(axis=1, keepdims=True)
                    e = (a[..., None] * h).sum(axis=1)
                else:
                    h = h * m[..., None] + (m[..., None] - 1.0)
                    e = h.max(axis=1)
            n = np.concatenate([n, e], axis=1)
        return np.tanh(self.linear("out", celu(self.linear("hidden", n))))


def torch_actor(path):
    """The same network as a torch.nn.Module (needs PyTorch): `module(node, edges, mask)`."""
    import torch
    from safetensors.torch import load_file

    class YanaActor(torch.nn.Module):
        def __init__(self, state):
            super().__init__()
            self.edge_embedder = "edge1.weight" in state
            for name in LAYERS:
                if name + ".weight" in state:
                    w = state[name + ".weight"]
                    setattr(self, name, torch.nn.Linear(w.shape[1], w.shape[0], bias=name + ".bias" in state))
            self.load_state_dict(state)

        def forward(self, node, edges=None, mask=None):
            celu = torch.nn.functional.celu
            n = celu(self.node(node))
            if self.edge_embedder:
                if edges is None or edges.shape[1] == 0:
                    e = -torch.ones(node.shape[0], 80, dtype=node.dtype)
                else:
                    h = celu(self.edge2(celu(self.edge1(edges))))
                    m = torch.ones(edges.shape[:2], dtype=node.dtype) if mask is None else mask
                    if hasattr(self, "attention"):
                        s = self.attention(h).squeeze(-1) * m + (m - 1.0) * MASKED_SCORE
                        h = h * m.unsqueeze(-1) + (m.unsqueeze(-1) - 1.0)
                        e = (torch.softmax(s, dim=1).unsqueeze(-1) * h).sum(dim=1)
                    else:
                        h = h * m.unsqueeze(-1) + (m.unsqueeze(-1) - 1.0)
                        e = h.max(dim=1).values
                n = torch.cat([n, e], dim=1)
            return torch.tanh(self.out(celu(self.hidden(n))))

    return YanaActor(load_file(path))
