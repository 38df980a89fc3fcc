"""PyTorch reference outputs for the superpoint-net cross-check test.

    $FSP_PYTHON docs/bench/superpoint_reference.py WEIGHTS.safetensors INPUT.safetensors OUT.safetensors

WEIGHTS: a state_dict in either layout (MagicLeap `conv1a...` or rpautrat `backbone...`), loaded
strictly. INPUT: `image` [1,1,H,W] float32 in [0,1] (H, W multiples of 8), `points` [n,2] (x, y pixels).
OUT: `prob` [1,H,W] (softmax, dustbin dropped, depth-to-space), `desc` [1,256,H/8,W/8] (L2-normalised)
and `sampled` [n,256]: descriptors at the points by grid_sample(align_corners=False) on the 1/8 grid
with rpautrat's normalisation g = 2(x + 0.5)/(8 Wc) - 1, then L2-normalised.
"""
import os
import sys

import torch
import torch.nn as nn
import torch.nn.functional as F
from safetensors.torch import load_file, save_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from superpoint_pytorch import SuperPoint, dense  # noqa: E402


class MagicLeap(nn.Module):
    """MagicLeap superpoint_v1 layout: plain conv + ReLU, no batch-norm."""

    def __init__(self):
        super().__init__()
        enc = [("1a", 1, 64), ("1b", 64, 64), ("2a", 64, 64), ("2b", 64, 64),
               ("3a", 64, 128), ("3b", 128, 128), ("4a", 128, 128), ("4b", 128, 128)]
        for n, i, o in enc:
            setattr(self, f"conv{n}", nn.Conv2d(i, o, 3, padding=1))
        self.convPa, self.convPb = nn.Conv2d(128, 256, 3, padding=1), nn.Conv2d(256, 65, 1)
        self.convDa, self.convDb = nn.Conv2d(128, 256, 3, padding=1), nn.Conv2d(256, 256, 1)

    def forward(self, x):
        for s in "1234":
            x = F.relu(getattr(self, f"conv{s}a")(x))
            x = F.relu(getattr(self, f"conv{s}b")(x))
            if s != "4":
                x = F.max_pool2d(x, 2, 2)
        return self.convPb(F.relu(self.convPa(x))), self.convDb(F.relu(self.convDa(x)))


def main():
    weights, inp, out = sys.argv[1:4]
    sd = load_file(weights)
    model = MagicLeap() if "conv1a.weight" in sd else SuperPoint()
    model.load_state_dict(sd, strict=True)
    model.eval()
    t = load_file(inp)
    x, pts = t["image"], t["points"]
    with torch.no_grad():
        prob, desc = dense(model, x)
        _, _, hc, wc = desc.shape
        g = (pts + 0.5) / pts.new_tensor([wc * 8, hc * 8]) * 2 - 1
        s = F.grid_sample(desc, g.view(1, 1, -1, 2), mode="bilinear", align_corners=False)
        sampled = F.normalize(s.reshape(desc.shape[1], -1), p=2, dim=0).t().contiguous()
    save_file({"prob": prob.contiguous(), "desc": desc.contiguous(), "sampled": sampled}, out)


if __name__ == "__main__":
    main()
