"""FisheyeSuperPoint from Python: fisheye cameras, keypoint detection, matching and the paper's
two benchmarks, computed by the project's Rust libraries (docs/python.md).

    import fisheye_superpoint as fsp
    cam = fsp.Camera.from_file("calib.yaml")
    found = fsp.Detector().detect(image)          # keypoints (N, 2), scores (N,), descriptors (N, 256)
    pair = fsp.match(image_a, image_b, camera=cam, verify="essential")

Every error of the library is raised as `fisheye_superpoint.Error` with the message `fsp` prints.
"""

try:
    # The extension module links libtorch: importing torch first loads the very libraries it needs
    # (so the wheel also imports from a venv other than the one it was built against).
    import torch as _torch  # noqa: F401
except ImportError:  # a libtorch of one's own (LIBTORCH): found through the rpath baked in at build
    _torch = None

from ._native import Camera, Detector, Error, bench_hpatches, eval_robotcar
from ._native import match as match

__all__ = ["Camera", "Detector", "Error", "bench_hpatches", "eval_robotcar", "match"]
