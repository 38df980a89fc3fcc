"""`fisheye_superpoint.match` on the fixtures' photographs: `fsp match`'s arrays, its verification
and verdict, the relative pose with a camera; bad input raises with the CLI's message."""

import numpy as np
import pytest

import fisheye_superpoint as fsp
from conftest import ROOT, fixture

PIL = pytest.importorskip("PIL.Image")


def test_a_shifted_crop_matches_by_the_shift(detector):
    image = np.asarray(PIL.open(fixture("realfisheye/opencv-fisheye/front.png")).convert("L"))
    shifted = image[8:, 16:]  # whole 8 px cells: the network sees the same content, moved
    pair = fsp.match(image, shifted, verify="homography", detector=detector)
    ka, kb, m = pair["keypoints_a"], pair["keypoints_b"], pair["matches"]
    assert m.dtype == np.int64 and m.shape[1] == 2 and len(m) > 300
    assert pair["distances"].shape == (len(m),) and pair["inliers"].dtype == np.bool_
    assert pair["supported"] and pair["verdict"]["supported"] and pair["threshold"] == 3.0
    h = pair["model"] / pair["model"][2, 2]
    np.testing.assert_allclose(h, [[1, 0, -16], [0, 1, -8], [0, 0, 1]], atol=2e-2)
    inl = m[pair["inliers"]]
    np.testing.assert_allclose(kb[inl[:, 1]], ka[inl[:, 0]] - [16, 8], atol=0.5)


def test_with_a_camera_the_essential_matrix_and_bearings(detector):
    path = fixture("realfisheye/double-sphere/sample.jpg")
    cam = fsp.Camera.from_file(fixture("realfisheye/double-sphere/calibration.json"))
    pair = fsp.match(path, path, camera=cam, verify="essential", detector=detector)
    assert pair["verify"] == "essential" and pair["threshold"] == 0.5
    np.testing.assert_allclose(pair["rotation"], np.eye(3), atol=1e-6)
    assert pair["degeneracy"] == "pure_rotation" and pair["translation"] is None
    ba, ka = pair["bearings_a"], pair["keypoints_a"]
    assert ba.shape == (len(ka), 3)
    np.testing.assert_allclose(ba, cam.unproject(ka.astype(np.float64)), atol=1e-12)
    # a camera file's path works too, and essential needs one
    by_path = fsp.match(path, path, camera=cam.path, verify="essential", detector=detector)
    np.testing.assert_array_equal(by_path["matches"], pair["matches"])
    plain = fsp.match(path, path, detector=detector)
    assert "supported" not in plain and "model" not in plain and plain["inliers"].all()


def test_unrelated_frames_are_unsupported(detector):
    a = fixture("realfisheye/double-sphere/sample.jpg")
    b = fixture("woodscape/front.jpg")
    pair = fsp.match(a, b, verify="fundamental", detector=detector, ratio=0.9)
    assert not pair["supported"] and not pair["verdict"]["supported"]


def test_bad_input_raises_with_the_clis_message(detector):
    path = fixture("realfisheye/double-sphere/sample.jpg")
    other = fsp.Camera.from_file(fixture("woodscape/front.json"))
    with pytest.raises(fsp.Error, match="--verify essential works on bearings"):
        fsp.match(path, path, verify="essential", detector=detector)
    with pytest.raises(fsp.Error, match=r"is for 1280×966 images, image A is 640×480"):
        fsp.match(path, path, camera=other, verify="essential", detector=detector)
    with pytest.raises(ValueError, match="verify"):
        fsp.match(path, path, verify="affine", detector=detector)
    with pytest.raises(fsp.Error, match="ratio test 1.5"):
        fsp.match(path, path, ratio=1.5, detector=detector)
    with pytest.raises(fsp.Error, match="--camera-b needs --camera"):
        fsp.match(path, path, camera_b=other, detector=detector)
    with pytest.raises(ValueError, match=r"image B: expected an array of shape"):
        fsp.match(path, np.zeros((3, 3, 3, 3), np.uint8), detector=detector)
    magicpoint = fsp.Detector(weights=ROOT / "data/magicpoint/magicpoint.safetensors", device="cpu")
    assert magicpoint.detect(path)["descriptors"] is None
    with pytest.raises(fsp.Error, match=r"magicpoint\.safetensors has no descriptor head \(MagicPoint\): cannot match"):
        fsp.match(path, path, detector=magicpoint)
