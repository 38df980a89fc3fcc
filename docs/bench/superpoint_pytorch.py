"""PyTorch eager reference timings for the `superpoint-net` criterion benchmarks.

Same cases as crates/superpoint-net/benches/forward.rs, same network (rpautrat's PyTorch layout:
conv -> ReLU -> BatchNorm(eps 1e-3) blocks), same outputs and losses:

  forward/cpu_240x320, forward/cpu_256x256, forward/cpu_480x640
      one grey image, eval mode, torch.no_grad: probability map (softmax, dustbin dropped,
      depth-to-space) and L2-normalised dense descriptors.
  train_step/b8_120x160
      batch of 8 image pairs: forward on A and B (train mode), detector cross-entropy on both,
      descriptor hinge loss with rpautrat's dot-product normalisation (lambda_d 0.05, lambda 1e4),
      backward, Adam step.

Run:  $FSP_PYTHON docs/bench/superpoint_pytorch.py [--samples 10] [--channels-last] [--bf16] [--threads N]
(--bf16: torch.autocast('cpu', dtype=torch.bfloat16) around the forward passes and losses, with
channels-last memory, the way PyTorch users run bf16 on CPU; suffixes the case names with _bf16)
(the training step runs half as many samples). Wall and process CPU time are printed; the Rust
counterpart of the CPU-time figures is `cargo run --release -p superpoint-net --example bench_cpu`.
"""
import argparse
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


def block(cin, cout, k, relu=True, bn=True):
    layers = [("conv", nn.Conv2d(cin, cout, k, padding=k // 2))]
    layers.append(("activation", nn.ReLU(inplace=True) if relu else nn.Identity()))
    layers.append(("bn", nn.BatchNorm2d(cout, eps=1e-3) if bn else nn.Identity()))
    return nn.Sequential(__import__("collections").OrderedDict(layers))


class SuperPoint(nn.Module):
    """State-dict compatible with rpautrat's PyTorch port (backbone.S.J, detector.I, descriptor.I).
    `logits_bn=False`: no batch-norm after the logits convolution (no `detector.1.bn.*` tensors, as in
    the shipped FisheyeSuperPoint)."""

    def __init__(self, logits_bn=True):
        super().__init__()
        chans = [1, 64, 64, 128, 128]
        stages = []
        for s in range(4):
            layers = [block(chans[s], chans[s + 1], 3), block(chans[s + 1], chans[s + 1], 3)]
            if s < 3:
                layers.append(nn.MaxPool2d(2, 2))
            stages.append(nn.Sequential(*layers))
        self.backbone = nn.Sequential(*stages)
        self.detector = nn.Sequential(block(128, 256, 3), block(256, 65, 1, relu=False, bn=logits_bn))
        self.descriptor = nn.Sequential(block(128, 256, 3), block(256, 256, 1, relu=False))

    def forward(self, x):
        f = self.backbone(x)
        return self.detector(f), self.descriptor(f)


def dense(model, x):
    logits, desc = model(x)
    n, _, hc, wc = logits.shape
    p = logits.softmax(1)[:, :64].permute(0, 2, 3, 1).reshape(n, hc, wc, 8, 8)
    prob = p.permute(0, 1, 3, 2, 4).reshape(n, hc * 8, wc * 8)
    return prob, F.normalize(desc, p=2, dim=1)


def detector_loss(logits, labels, valid):
    ce = F.cross_entropy(logits, labels, reduction="none")
    return (ce * valid).sum() / valid.sum().clamp(min=1)


def descriptor_loss(da, db, positive, mask, lambda_d=0.05, mp=1.0, mn=0.2):
    a = F.normalize(da.flatten(2), dim=1)
    b = F.normalize(db.flatten(2), dim=1)
    dot = a.transpose(1, 2) @ b
    dot = F.normalize(F.normalize(dot.relu(), dim=2), dim=1)
    loss = lambda_d * positive * (mp - dot).relu() + (1 - positive) * (dot - mn).relu()
    return (loss * mask).sum() / mask.sum().clamp(min=1)


def timeit(fn, samples, warmup=2):
    """(median wall, mean wall, mean process CPU time) per call, seconds."""
    for _ in range(warmup):
        fn()
    ts = []
    c0 = time.process_time()
    for _ in range(samples):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    cpu = (time.process_time() - c0) / samples
    return statistics.median(ts), statistics.mean(ts), cpu


def report(name, t):
    med, mean, cpu = t
    print(f"{name:24s} median {med * 1e3:8.1f} ms   mean {mean * 1e3:8.1f} ms   cpu {cpu * 1e3:8.1f} ms")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=10)
    ap.add_argument("--channels-last", action="store_true", help="channels-last memory format")
    ap.add_argument("--only", default="", help="comma-separated case names (default: all)")
    ap.add_argument("--threads", type=int, default=0, help="torch.set_num_threads (default: torch's)")
    ap.add_argument("--bf16", action="store_true", help="bf16 autocast (implies --channels-last)")
    args = ap.parse_args()
    if args.bf16:
        args.channels_last = True
    suffix = "_bf16" if args.bf16 else ""

    def autocast():
        return torch.autocast("cpu", dtype=torch.bfloat16, enabled=args.bf16)

    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    fmt = torch.channels_last if args.channels_last else torch.contiguous_format
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, format {fmt}, bf16 {args.bf16}")
    only = set(filter(None, args.only.split(",")))
    model = SuperPoint().eval().to(memory_format=fmt)
    for h, w in [(240, 320), (256, 256), (480, 640)]:
        name = f"forward/cpu_{h}x{w}{suffix}"
        if only and name not in only:
            continue
        x = torch.rand(1, 1, h, w).contiguous(memory_format=fmt)

        def fwd():
            with torch.no_grad(), autocast():
                dense(model, x)

        report(name, timeit(fwd, args.samples))

    name = f"train_step/b8_120x160{suffix}"
    if only and name not in only:
        return
    net = SuperPoint().train().to(memory_format=fmt)
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    n, h, w = 8, 120, 160
    hc, wc = h // 8, w // 8
    ia = torch.rand(n, 1, h, w).contiguous(memory_format=fmt)
    ib = torch.rand(n, 1, h, w).contiguous(memory_format=fmt)
    la, lb = torch.randint(65, (n, hc, wc)), torch.randint(65, (n, hc, wc))
    valid = torch.ones(n, hc, wc)
    positive = torch.eye(hc * wc).expand(n, -1, -1).contiguous()
    mask = torch.ones_like(positive)

    def step():
        with autocast():
            la_, da = net(ia)
            lb_, db = net(ib)
            loss = detector_loss(la_, la, valid) + detector_loss(lb_, lb, valid)
            loss = loss + 1e4 * descriptor_loss(da, db, positive, mask)
        opt.zero_grad()
        loss.backward()
        opt.step()

    report(name, timeit(step, max(1, (args.samples + 1) // 2)))


if __name__ == "__main__":
    main()
