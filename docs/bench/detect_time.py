"""Time of one full-frame detection in PyTorch: the peer of the criterion cases
`detect/frame_1600x1532[_bf16]` (crates/superpoint-net/benches/forward.rs).

    $FSP_PYTHON docs/bench/detect_time.py [--size 1600x1532] [--precisions fp32,bf16] [--threads N]
                                          [--runs 10] [--weights W.safetensors]

The network of `superpoint_pytorch.py` with the shipped FisheyeSuperPoint's weights (loaded
strictly) on a synthetic textured frame (`detect_memory.frame`), under `torch.inference_mode`: fp32
eager (NCHW) or bf16 `torch.autocast` with channels-last memory, then the decoding of
`detect_memory.detect_frame` (softmax, depth-to-space, max-pool NMS, threshold 0.001, top 1000,
`grid_sample` descriptors). One warm-up detection, then `--runs` timed ones; prints the median and
the range in ms. The Rust side's decoding is `fsp detect`'s default (box NMS, sub-pixel refinement);
on such a frame the decoding is under 2 % of the network's time on either side, so the figures
compare the two implementations of the same work.
"""
import argparse
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
from detect_memory import detect_frame, frame, load_model  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", default="1600x1532")
    ap.add_argument("--precisions", default="fp32,bf16")
    ap.add_argument("--threads", type=int, default=0, help="torch threads (default: all cores)")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--weights", default=os.path.join(ROOT, "data", "fisheye-superpoint", "fisheye-superpoint.safetensors"))
    args = ap.parse_args()
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    w, h = (int(v) for v in args.size.split("x"))
    img = frame(w, h)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, frame {w}×{h}")
    for prec in args.precisions.split(","):
        bf16 = prec == "bf16"
        model = load_model(args.weights, bf16)
        detect_frame(model, img, bf16)
        times = []
        for _ in range(args.runs):
            t0 = time.perf_counter()
            detect_frame(model, img, bf16)
            times.append((time.perf_counter() - t0) * 1e3)
        print(f"detect/frame_{w}x{h}{'_bf16' if bf16 else ''}: median {statistics.median(times):.0f} ms "
              f"(range {min(times):.0f}–{max(times):.0f} ms, {args.runs} runs)", flush=True)


if __name__ == "__main__":
    main()
