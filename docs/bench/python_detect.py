"""`fisheye_superpoint.Detector.detect` from Python beside the library call it wraps, the criterion
cases `in_memory/detect_640x480[_fp32]` (crates/pipeline/benches/in_memory.rs), on the same pixels,
back to back.

    eval "$(cargo xtask env)"; cargo xtask wheel --install
    $FSP_PYTHON docs/bench/python_detect.py [--image IMG] [--runs 40] [--rounds 2]

IMG (default: the Double Sphere fixture photograph, 640×480) is decoded once and written as a PNG,
which the criterion bench reads (`FSP_BENCH_IMAGE`), so both sides detect on identical pixels.
Then, `--rounds` times: the Python timing (one warm-up, then the median of `--runs` calls of
`Detector(precision=P).detect(array)` on the uint8 (H, W, 3) array — the copy in, the library call
with the GIL released, and the arrays out), and the criterion run. Prints each median and the
ratio Python / library per precision (the library's median from criterion's `estimates.json`).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
CASES = [("auto", ""), ("fp32", "_fp32")]


def python_ms(image, precision, runs):
    import fisheye_superpoint as fsp

    detector = fsp.Detector(precision=precision)
    detector.detect(image)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        detector.detect(image)
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), detector.precision


def criterion_ms(png, size):
    env = dict(os.environ, FSP_BENCH_IMAGE=png)
    cmd = ["cargo", "bench", "-q", "-p", "pipeline", "--bench", "in_memory", "--", "--noplot"]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=sys.stderr)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    out = {}
    for _, suffix in CASES:
        path = os.path.join(target, "criterion", "in_memory", f"detect_{size}{suffix}", "new", "estimates.json")
        with open(path) as f:
            out[suffix] = json.load(f)["median"]["point_estimate"] / 1e6
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    default = os.path.join(os.path.dirname(ROOT), "shared", "fixtures", "realfisheye", "double-sphere", "sample.jpg")
    ap.add_argument("--image", default=default)
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    import numpy as np
    from PIL import Image

    image = np.asarray(Image.open(args.image).convert("RGB"))
    h, w = image.shape[:2]
    size = f"{w}x{h}"
    png = os.path.join(tempfile.mkdtemp(), "frame.png")
    Image.fromarray(image).save(png)
    print(f"frame {args.image} ({size}), {args.runs} Python calls per case and round", flush=True)
    for r in range(args.rounds):
        py = {suffix: python_ms(image, precision, args.runs) for precision, suffix in CASES}
        lib = criterion_ms(png, size)
        for precision, suffix in CASES:
            ms, used = py[suffix]
            print(
                f"round {r + 1} detect_{size}{suffix} ({used}): Python {ms:.1f} ms, library {lib[suffix]:.1f} ms, "
                f"ratio {ms / lib[suffix]:.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
