"""Peak memory of `fsp detect` beside the PyTorch peer, on full-resolution frames.

    $FSP_PYTHON docs/bench/detect_memory.py [--fsp target/release/fsp] [--sizes 1280x966,1600x1532,3840x2160]
                                            [--precisions fp32,bf16] [--weights W.safetensors] [--keep DIR]

For every frame size and precision it runs, each in a process of its own, and reads that process's
peak resident set size (`ru_maxrss` of `os.wait4`, the figure `/usr/bin/time -v` reports):

- `fsp detect --image FRAME --out OUT --precision P --quiet` (default NMS, top-k, sub-pixel);
- the PyTorch peer: this script with `peer`, the same network (`superpoint_pytorch.SuperPoint`, the
  rpautrat layout, the same weights loaded strictly) under `torch.inference_mode`: fp32 eager (NCHW),
  or bf16 `torch.autocast` with channels-last memory; then the same kind of decoding (softmax,
  depth-to-space, max-pool NMS of radius 2 (fsp's default NMS side 4), threshold 0.001, top 1000, descriptors sampled with
  `grid_sample(align_corners=False)` and L2-normalised).

Frames are synthetic and textured (smoothed noise at several scales plus random rectangles and
lines, 8-bit grey PNG, the same for both sides), drawn from a fixed seed. Both sides use all cores
by default; `--threads N` sets `torch.set_num_threads` in the peer and `RAYON_NUM_THREADS` for fsp.
Prints one table row per size and precision: both peaks in GB (10^9 bytes) and their ratio.
"""
import argparse
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def frame(w, h, seed=0):
    """A textured 8-bit grey frame `[h, w]`: smoothed noise at three scales, rectangles and lines."""
    import numpy as np

    rng = np.random.default_rng(seed)
    img = np.zeros((h, w), np.float32)
    for cell, amp in [(64, 0.5), (16, 0.3), (4, 0.2)]:
        g = rng.random((h // cell + 2, w // cell + 2)).astype(np.float32)
        img += amp * np.kron(g, np.ones((cell, cell), np.float32))[:h, :w]
    for _ in range(w * h // 20000):
        x0, y0 = rng.integers(0, w), rng.integers(0, h)
        x1, y1 = min(w, x0 + rng.integers(8, 120)), min(h, y0 + rng.integers(8, 120))
        img[y0:y1, x0:x1] = rng.random() * 1.2
    for _ in range(w * h // 40000):
        y = rng.integers(0, h)
        x0 = rng.integers(0, w)
        img[y : y + 2, x0 : x0 + rng.integers(20, 200)] = 0.0
    return (np.clip(img / 1.2, 0, 1) * 255).round().astype(np.uint8)


def write_frame(path, w, h):
    from PIL import Image

    Image.fromarray(frame(w, h)).save(path)


def load_model(weights, bf16):
    """The PyTorch peer network (`superpoint_pytorch.SuperPoint`, weights loaded strictly), in eval
    mode: NCHW for fp32 eager, channels-last for bf16 autocast."""
    import torch
    from safetensors.torch import load_file

    sys.path.insert(0, HERE)
    from superpoint_pytorch import SuperPoint

    fmt = torch.channels_last if bf16 else torch.contiguous_format
    sd = load_file(weights)
    model = SuperPoint(logits_bn="detector.1.bn.weight" in sd)
    model.load_state_dict(sd, strict=True)
    del sd
    return model.eval().to(memory_format=fmt)


def detect_frame(model, img, bf16, k=1000, threshold=0.001):
    """One PyTorch detection on the 8-bit grey frame `img` `[h, w]`: the network, then softmax,
    depth-to-space, max-pool NMS of radius 2, threshold, top k, descriptors by `grid_sample`.
    Returns (scores, points, descriptors)."""
    import torch
    import torch.nn.functional as F

    sys.path.insert(0, HERE)
    from superpoint_pytorch import dense

    fmt = torch.channels_last if bf16 else torch.contiguous_format
    h, w = img.shape
    x = torch.from_numpy(img.copy()).float().div_(255.0)[None, None]
    x = F.pad(x, (0, (8 - w % 8) % 8, 0, (8 - h % 8) % 8)).contiguous(memory_format=fmt)
    with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        prob, desc = dense(model, x)
        prob, desc = prob.float()[0, :h, :w], desc.float()
        nms = prob * (prob == F.max_pool2d(prob[None], 5, 1, 2)[0])
        scores, idx = nms.flatten().topk(min(k, int((nms >= threshold).sum())))
        pts = torch.stack([idx % w, idx // w], 1).float()
        _, _, hc, wc = desc.shape
        g = (pts + 0.5) / pts.new_tensor([wc * 8, hc * 8]) * 2 - 1
        s = F.grid_sample(desc, g.view(1, 1, -1, 2), mode="bilinear", align_corners=False)
        s = F.normalize(s.reshape(desc.shape[1], -1), dim=0).t()
    return scores, pts, s


def peer(args):
    """One PyTorch detection on `args.frame`, the way a PyTorch user would run it."""
    import numpy as np
    import torch
    from PIL import Image

    if args.threads:
        torch.set_num_threads(args.threads)
    bf16 = args.precision == "bf16"
    model = load_model(args.weights, bf16)
    img = np.asarray(Image.open(args.frame).convert("L"))
    h, w = img.shape
    scores, _, s = detect_frame(model, img, bf16)
    print(f"peer {w}x{h} {args.precision}: {len(scores)} keypoints, descriptors {tuple(s.shape)}")


def peak_gb(cmd, env=None):
    """Run `cmd` in its own process; its peak RSS in GB (10^9 bytes)."""
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    out = p.stdout.read()
    _, status, usage = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{out.decode(errors='replace')}")
    return usage.ru_maxrss * 1024 / 1e9  # ru_maxrss is in KiB on Linux


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd")
    pp = sub.add_parser("peer", help="one PyTorch detection (what the table's PyTorch column runs)")
    pp.add_argument("--frame", required=True)
    pp.add_argument("--precision", choices=["fp32", "bf16"], required=True)
    pp.add_argument("--weights", required=True)
    pp.add_argument("--threads", type=int, default=0)
    ap.add_argument("--fsp", default=os.path.join(ROOT, "target", "release", "fsp"))
    ap.add_argument("--weights", default=os.path.join(ROOT, "data", "fisheye-superpoint", "fisheye-superpoint.safetensors"))
    ap.add_argument("--sizes", default="1280x966,1600x1532,3840x2160")
    ap.add_argument("--precisions", default="fp32,bf16")
    ap.add_argument("--threads", type=int, default=0, help="threads of both sides (default: all cores)")
    ap.add_argument("--keep", help="write frames and outputs here instead of a temporary folder")
    args = ap.parse_args()
    if args.cmd == "peer":
        return peer(args)

    env = dict(os.environ)
    if args.threads:
        env["RAYON_NUM_THREADS"] = env["OMP_NUM_THREADS"] = str(args.threads)
    tmp = args.keep or tempfile.mkdtemp(prefix="detect-memory-")
    os.makedirs(tmp, exist_ok=True)
    print(f"fsp: {args.fsp}\nweights: {args.weights}\n")
    print("| frame | precision | `fsp detect` | PyTorch | fsp / PyTorch |")
    print("|---|---|---|---|---|")
    for size in args.sizes.split(","):
        w, h = (int(v) for v in size.split("x"))
        path = os.path.join(tmp, f"frame_{w}x{h}.png")
        write_frame(path, w, h)
        for prec in args.precisions.split(","):
            out = os.path.join(tmp, f"out_{w}x{h}_{prec}")
            ours = peak_gb([args.fsp, "detect", "--image", path, "--out", out, "--precision", prec,
                            "--weights", args.weights, "--quiet"], env)
            theirs = peak_gb([sys.executable, os.path.abspath(__file__), "peer", "--frame", path,
                              "--precision", prec, "--weights", args.weights,
                              "--threads", str(args.threads)], env)
            print(f"| {w}×{h} | {prec} | {ours:.2f} GB | {theirs:.2f} GB | {ours / theirs:.2f} |", flush=True)


if __name__ == "__main__":
    main()
