"""Type stubs of `fisheye_superpoint` (docs/python.md)."""

import os
from typing import Any, Literal, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__all__ = ["Camera", "Detector", "Error", "bench_hpatches", "eval_robotcar", "match"]

PathLike = Union[str, "os.PathLike[str]"]
#: A path (read by the project's image reader), a numpy array (H, W), (H, W, 1) or (H, W, 3) of
#: uint8 (0–255) or float32/float64 (0–1), or a torch tensor of those or of (C, H, W) / (1, C, H, W).
Image = Union[PathLike, npt.NDArray[Any], Any]
Size = Union[int, Tuple[int, int]]

class Error(Exception):
    """An error of the library; the message is the one `fsp` prints for the same problem."""

class Camera:
    """A fisheye camera: any model of any calibration file the project reads (docs/formats.md §1)."""

    @staticmethod
    def from_file(path: PathLike, format: Optional[str] = None) -> "Camera":
        """Read a camera file, its format auto-detected (or one of `camera-info --camera-format`'s
        names); `FILE#cam1` picks a camera of a Kalibr or Basalt file."""
    @property
    def size(self) -> Tuple[int, int]:
        """(width, height) in pixels."""
    @property
    def model(self) -> str:
        """radial_poly, kannala_brandt, ocam, double_sphere, ucm or eucm."""
    @property
    def format(self) -> Optional[str]:
        """The format of the file it was read from."""
    @property
    def path(self) -> Optional[str]:
        """The file it was read from, as given."""
    @property
    def parameters(self) -> list[Tuple[str, float]]:
        """The model's parameters by name, as `camera-info` prints them."""
    @property
    def principal_point(self) -> Tuple[float, float]:
        """(x, y) in pixels."""
    @property
    def theta_max(self) -> float:
        """The largest angle from the optical axis the model covers, radians."""
    def project(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(N, 3) points in the camera frame (x right, y down, z forward) → (N, 2) pixels (x, y;
        pixel centres at integers); NaN where a point is outside the model's range."""
    def unproject(self, pixels: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(N, 2) pixels → (N, 3) unit rays in the camera frame; NaN outside the invertible range."""
    def valid_mask(self) -> npt.NDArray[np.bool_]:
        """(H, W): the pixel centres the model can unproject."""

class Detections(TypedDict):
    keypoints: npt.NDArray[np.float32]
    """(N, 2) x, y in the input image's pixels, best first."""
    scores: npt.NDArray[np.float32]
    """(N,) probabilities."""
    descriptors: Optional[npt.NDArray[np.float32]]
    """(N, 256) unit-length descriptors; None for MagicPoint."""

class Detector:
    """The network loaded once with `fsp detect`'s decoding options."""

    def __init__(
        self,
        weights: Optional[PathLike] = None,
        device: Literal["auto", "cpu", "cuda"] = "auto",
        precision: Literal["auto", "fp32", "bf16"] = "auto",
        *,
        size: Optional[Size] = None,
        nms: Optional[int] = None,
        top_k: Optional[int] = None,
        layout: Optional[Literal["auto", "magicleap", "rpautrat"]] = None,
        threshold: Optional[float] = None,
        border: Optional[int] = None,
        maxpool_nms: Optional[bool] = None,
        subpixel: Optional[bool] = None,
        crop: Optional[bool] = None,
        mask: Optional[str] = None,
        max_memory: Optional[str] = None,
    ) -> None:
        """`weights`: a safetensors file, None for the shipped FisheyeSuperPoint. Each keyword is
        the `fsp detect` flag of that name (`top_k` is `--top-k`); None keeps the CLI's default."""
    @property
    def weights(self) -> str: ...
    @property
    def precision(self) -> str:
        """fp32 or bf16: what the network computes in."""
    def detect(self, image: Image) -> Detections:
        """Keypoints, scores and descriptors of one image, as `fsp detect` finds them."""

def match(
    a: Image,
    b: Image,
    camera: Optional[Union[Camera, PathLike]] = None,
    verify: Literal["none", "homography", "fundamental", "essential"] = "none",
    *,
    camera_b: Optional[Union[Camera, PathLike]] = None,
    detector: Optional[Detector] = None,
    mutual: bool = True,
    ratio: Optional[float] = None,
    ransac_px: Optional[float] = None,
    ransac_deg: Optional[float] = None,
    min_inliers: Optional[int] = None,
) -> dict[str, Any]:
    """Match two images as `fsp match` matches a pair. Keys: `keypoints_a` (N, 2), `keypoints_b`
    (M, 2), `scores_a`, `scores_b`, `matches` (K, 2) int64 indices, `distances` (K,), `inliers`
    (K,) bool, `verify`; with a verification `threshold`, `supported`, `verdict` (dict) and `model`
    (3, 3) or None; for the essential matrix `rotation` (3, 3), `translation` (3,) or None (a pure
    rotation) and `degeneracy` (X_b = R·X_a + t); with a camera `bearings_a` (N, 3), `bearings_b`."""

def bench_hpatches(
    *,
    out: PathLike,
    hpatches: Optional[PathLike] = ...,
    max_sequences: Optional[int] = ...,
    rep_size: Size = ...,
    hc_size: Size = ...,
    resize: Literal["crop", "stretch"] = ...,
    methods: Union[str, Sequence[str]] = ...,
    eps: float = ...,
    border: int = ...,
    device: str = ...,
    precision: str = ...,
    subpixel: bool = ...,
    jobs: Optional[int] = ...,
    seed: int = ...,
    figures: int = ...,
    compare: Sequence[Union[str, Tuple[str, str]]] = ...,
    compare_seeds: Sequence[Sequence[Union[str, Tuple[str, str]]]] = ...,
) -> dict[str, Any]:
    """`fsp bench-hpatches` with its flags as keywords; writes the report folder `out` and returns
    its report.json content."""

def eval_robotcar(
    *,
    out: PathLike,
    robotcar: Optional[PathLike] = ...,
    models: Optional[PathLike] = ...,
    camera: Optional[PathLike] = ...,
    images: Optional[PathLike] = ...,
    split: Optional[Literal["development", "sealed"]] = ...,
    sealed_log: PathLike = ...,
    sealed_reuse: bool = ...,
    count: int = ...,
    pairs_per_image: int = ...,
    test_bank: Optional[PathLike] = ...,
    train_bank: Optional[PathLike] = ...,
    export_pairs: Optional[PathLike] = ...,
    mask: Optional[str] = ...,
    crop: Literal["square", "none"] = ...,
    rep_side: Size = ...,
    match_side: Size = ...,
    methods: Union[str, Sequence[str]] = ...,
    eps: float = ...,
    border: int = ...,
    device: str = ...,
    precision: str = ...,
    subpixel: bool = ...,
    jobs: Optional[int] = ...,
    seed: int = ...,
    figures: int = ...,
    compare: Sequence[Union[str, Tuple[str, str]]] = ...,
    compare_seeds: Sequence[Sequence[Union[str, Tuple[str, str]]]] = ...,
) -> dict[str, Any]:
    """`fsp eval-robotcar` with its flags as keywords; writes the report folder `out` and returns
    its report.json content."""
