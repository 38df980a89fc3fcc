"""Check an exported ONNX graph against the project's own forward pass, in onnxruntime.

    $FSP_PYTHON docs/bench/onnx_check.py MODEL.onnx --image IMG --reference REF.npz [--image ... --reference ...]
        [--tolerance 1e-4] [--json OUT.json]

MODEL: written by `fsp export-onnx` (docs/onnx.md). Each IMG goes with the REF.npz that
`fsp detect --dense --precision fp32 --image IMG` wrote for it: `prob` [H,W] and `desc` [256,H'/8,W'/8]
(H', W': the size padded to multiples of 8). The image is read as `fsp detect` reads it — 8-bit grey
kept, colour as 0.299 R + 0.587 G + 0.114 B rounded — divided by 255, zero-padded on the right and
bottom to a multiple of 8 (a fixed-size graph must take exactly that size; its fixed batch gets copies
of the image), run, and the outputs compared with the reference: the largest absolute difference of
each output, per image. PNG inputs are exact; a JPEG's pixels depend on the decoder.

The model is first checked with onnx.checker (full check: shape inference included). Exits 1 when a
difference exceeds the tolerance, or the model declares outputs that do not match the reference.
"""
import argparse
import json
import sys

import numpy as np
import onnx
import onnxruntime as ort
from PIL import Image


def grey(path):
    """The 8-bit grey image `fsp detect` computes (warp_lut::preprocess::grey_f32, round_to_u8)."""
    img = Image.open(path)
    if img.mode == "L":
        return np.asarray(img, dtype=np.uint8)
    rgb = np.asarray(img.convert("RGB"), dtype=np.float32)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    y = np.float32(0.299) * r + np.float32(0.587) * g + np.float32(0.114) * b
    return np.clip(np.floor(y + np.float32(0.5)), 0, 255).astype(np.uint8)


def network_input(g):
    """[1, 1, H', W'] float32 in [0, 1], zero-padded to multiples of 8."""
    h, w = g.shape
    x = np.zeros((1, 1, -(-h // 8) * 8, -(-w // 8) * 8), dtype=np.float32)
    x[0, 0, :h, :w] = g.astype(np.float32) / np.float32(255.0)
    return x


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--image", action="append", required=True)
    ap.add_argument("--reference", action="append", required=True)
    ap.add_argument("--tolerance", type=float, default=1e-4)
    ap.add_argument("--json", help="write the per-image differences here")
    a = ap.parse_args()
    if len(a.image) != len(a.reference):
        sys.exit("give one --reference per --image")
    model = onnx.load(a.model)
    onnx.checker.check_model(model, full_check=True)
    sess = ort.InferenceSession(a.model, providers=["CPUExecutionProvider"])
    inp = sess.get_inputs()[0]
    names = [o.name for o in sess.get_outputs()]
    batch, _, fixed_h, fixed_w = inp.shape
    results, worst = [], 0.0
    for image, ref_path in zip(a.image, a.reference):
        g = grey(image)
        x = network_input(g)
        if isinstance(fixed_h, int) and (fixed_h, fixed_w) != x.shape[2:]:
            sys.exit(f"{a.model} takes {fixed_w}x{fixed_h} images, {image} is {x.shape[3]}x{x.shape[2]}")
        if isinstance(batch, int) and batch > 1:
            x = np.repeat(x, batch, axis=0)
        out = dict(zip(names, sess.run(None, {inp.name: x})))
        ref = np.load(ref_path)
        h, w = g.shape
        row = {"image": image, "size": [w, h]}
        want = {"prob": ref["prob"][None], "desc": ref["desc"][None] if "desc" in ref else None}
        for name in ("prob", "desc"):
            if (name in out) != (want[name] is not None):
                sys.exit(f"{a.model}: output {name} {'missing' if name not in out else 'not in'} {ref_path}")
            if name not in out:
                continue
            got = out[name][:, :h, :w] if name == "prob" else out[name]
            if got.shape[1:] != want[name].shape[1:]:
                sys.exit(f"{name}: {got.shape[1:]} from the model, {want[name].shape[1:]} in {ref_path}")
            d = float(np.abs(got - want[name]).max())
            row[name] = d
            worst = max(worst, d)
        results.append(row)
        diffs = ", ".join(f"{k} max |diff| {row[k]:.2e}" for k in ("prob", "desc") if k in row)
        print(f"{image} ({w}x{h}): {diffs}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"tolerance": a.tolerance, "max": worst, "images": results}, f, indent=1)
    print(f"largest difference {worst:.2e} (tolerance {a.tolerance:g})")
    if not worst <= a.tolerance:
        sys.exit(1)


if __name__ == "__main__":
    main()
