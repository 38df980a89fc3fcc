"""`fisheye_superpoint.Detector` on the fixtures' photographs: a numpy array, a torch tensor and the
file give `fsp detect`'s keypoints; the options are the CLI's; bad input raises with its message."""

import numpy as np
import pytest

import fisheye_superpoint as fsp
from conftest import fixture

PIL = pytest.importorskip("PIL.Image")


def rgb(path):
    return np.asarray(PIL.open(path).convert("RGB"))


def test_an_array_a_tensor_and_the_file_give_the_same_keypoints(detector):
    path = fixture("realfisheye/opencv-fisheye/front.png")  # lossless: the same pixels everywhere
    from_file = detector.detect(path)
    image = rgb(path)
    torch = pytest.importorskip("torch")
    for found in (
        detector.detect(image),
        detector.detect(np.ascontiguousarray(image[:, :, ::-1])[:, :, ::-1]),  # strided
        detector.detect(torch.from_numpy(image.copy()).permute(2, 0, 1)),  # (C, H, W)
        detector.detect(str(path)),
    ):
        for key in ("keypoints", "scores", "descriptors"):
            np.testing.assert_array_equal(found[key], from_file[key])
    kp, scores, desc = from_file["keypoints"], from_file["scores"], from_file["descriptors"]
    n = len(kp)
    assert n == 1000, "the default top-k of fsp detect"
    assert kp.shape == (n, 2) and kp.dtype == np.float32
    assert scores.shape == (n,) and scores.dtype == np.float32
    assert desc.shape == (n, 256) and desc.dtype == np.float32
    h, w = image.shape[:2]
    assert (kp[:, 0] >= -0.5).all() and (kp[:, 0] < w - 0.5).all() and (kp[:, 1] < h - 0.5).all()
    assert (np.diff(scores) <= 0).all(), "best first"
    np.testing.assert_allclose(np.linalg.norm(desc, axis=1), 1.0, atol=1e-4)


def test_grey_and_float_images(detector, tmp_path):
    path = fixture("realfisheye/double-sphere/sample.jpg")
    grey = np.asarray(PIL.open(path).convert("L"))
    png = tmp_path / "grey.png"
    PIL.fromarray(grey).save(png)
    by_file = detector.detect(png)
    for image in (grey, grey[:, :, None]):
        np.testing.assert_array_equal(detector.detect(image)["keypoints"], by_file["keypoints"])
    # floats in [0, 1] go the library's path of non-8-bit images: the same points up to rounding
    floats = detector.detect(grey.astype(np.float32) / 255)["keypoints"]
    same = {tuple(p) for p in floats.round(1)} & {tuple(p) for p in by_file["keypoints"].round(1)}
    assert len(same) > 0.9 * len(by_file["keypoints"])


def test_the_clis_options(tmp_path):
    path = fixture("realfisheye/double-sphere/sample.jpg")
    few = fsp.Detector(device="cpu", precision="fp32", top_k=25, nms=8, subpixel=False)
    found = few.detect(path)
    kp = found["keypoints"]
    assert len(kp) == 25
    assert np.array_equal(kp, kp.round()), "no sub-pixel refinement: integer pixels"
    small = fsp.Detector(device="cpu", precision="fp32", size=(320, 240), top_k=50).detect(path)["keypoints"]
    assert len(small) == 50 and small[:, 0].max() > 320, "keypoints in the input's pixels"
    # auto mask: the image circle of the frame — none of the black corners
    masked = fsp.Detector(device="cpu", precision="fp32", mask="auto").detect(path)["keypoints"]
    cam = fsp.Camera.from_file(fixture("realfisheye/double-sphere/calibration.json"))
    centre = np.array(cam.principal_point)
    assert np.linalg.norm(masked - centre, axis=1).max() < 240
    black = tmp_path / "black.png"
    PIL.fromarray(np.zeros((480, 640), np.uint8)).save(black)
    with pytest.raises(fsp.Error, match="allows no pixel"):
        fsp.Detector(device="cpu", mask=str(black))
    assert len(fsp.Detector(device="cpu").detect(np.zeros((64, 64), np.uint8))["keypoints"]) == 0


def test_bad_input_raises_with_the_message(detector, tmp_path):
    cases = [
        (np.zeros((8, 8, 4), np.uint8), ValueError, r"expected an array of shape \(H, W\), \(H, W, 1\) or \(H, W, 3\), got shape \(8, 8, 4\)"),
        (np.zeros(8, np.uint8), ValueError, r"got shape \(8,\)"),
        (np.zeros((8, 8), np.int64), TypeError, "expected dtype uint8"),
        (np.full((8, 8), 255.0), ValueError, r"values in \[0, 1\], found 255"),
        (np.zeros((0, 8), np.uint8), ValueError, "each side must be"),
        (3, TypeError, "expected a numpy array"),
        (str(tmp_path / "missing.png"), fsp.Error, r"missing\.png"),
    ]
    for image, error, message in cases:
        with pytest.raises(error, match=message):
            detector.detect(image)
    truncated = tmp_path / "cut.jpg"
    truncated.write_bytes(fixture("woodscape/front.jpg").read_bytes()[:5000])
    with pytest.raises(fsp.Error, match=r"cut\.jpg"):
        detector.detect(truncated)
    with pytest.raises(fsp.Error, match="border of 40 px leaves no pixel of <image array>"):
        fsp.Detector(device="cpu", border=40).detect(np.zeros((60, 60), np.uint8))
    with pytest.raises(fsp.Error, match=r"nope\.safetensors"):
        fsp.Detector(weights=tmp_path / "nope.safetensors")
    with pytest.raises(ValueError, match="device"):
        fsp.Detector(device="gpu")
    with pytest.raises(fsp.Error, match="top-k 0 keeps no keypoint"):
        fsp.Detector(top_k=0)
    with pytest.raises(ValueError, match="max_memory"):
        fsp.Detector(max_memory="a lot")
