"""`fisheye_superpoint.Camera` on the real calibration files of the fixtures: every format loads,
projection agrees with the models' published equations written here, unprojection inverts it, the
valid field is the unprojectable pixels; bad files and arrays raise with the library's message."""

import json
import math
import re

import numpy as np
import pytest

import fisheye_superpoint as fsp
from conftest import CAMERAS, fixture


@pytest.mark.parametrize("calibration,photo,model,format", CAMERAS)
def test_every_fixture_camera_loads_and_round_trips(calibration, photo, model, format):
    cam = fsp.Camera.from_file(fixture(calibration))
    assert (cam.model, cam.format) == (model, format)
    w, h = cam.size
    assert w > 0 and h > 0 and 0 < cam.theta_max <= math.pi + 1e-9
    # pixels on a grid → rays → pixels
    xs, ys = np.meshgrid(np.linspace(0, w - 1, 23), np.linspace(0, h - 1, 17))
    pixels = np.stack([xs.ravel(), ys.ravel()], axis=1)
    rays = cam.unproject(pixels)
    assert rays.shape == (len(pixels), 3) and rays.dtype == np.float64
    ok = ~np.isnan(rays[:, 0])
    assert ok.sum() > 0.5 * len(pixels)
    np.testing.assert_allclose(np.linalg.norm(rays[ok], axis=1), 1.0, atol=1e-12)
    back = cam.project(rays[ok])
    np.testing.assert_allclose(back, pixels[ok], atol=1e-6)
    # the valid field is where unprojection succeeds
    mask = cam.valid_mask()
    assert mask.shape == (h, w) and mask.dtype == np.bool_
    cols, rows = pixels[:, 0].round().astype(int), pixels[:, 1].round().astype(int)
    on_centres = np.isclose(pixels[:, 0], cols) & np.isclose(pixels[:, 1], rows)
    assert np.array_equal(mask[rows[on_centres], cols[on_centres]], ok[on_centres])


def test_kannala_brandt_projection_is_opencvs_fisheye_model():
    path = fixture("realfisheye/opencv-fisheye/front.yaml")
    text = path.read_text()

    def numbers(key):
        block = text.split(key + ":")[1].split("data:")[1].split("]")[0]
        return [float(v) for v in re.findall(r"[-+0-9.eE]+", block)]

    k = numbers("camera_matrix")
    fx, cx, fy, cy = k[0], k[2], k[4], k[5]
    d = numbers("dist_coeffs")
    rng = np.random.default_rng(0)
    points = rng.normal(size=(500, 3))
    points[:, 2] = np.abs(points[:, 2]) + 0.05  # in front: θ < 90°
    r = np.hypot(points[:, 0], points[:, 1])
    theta = np.arctan2(r, points[:, 2])
    theta_d = theta * (1 + d[0] * theta**2 + d[1] * theta**4 + d[2] * theta**6 + d[3] * theta**8)
    expected = np.stack([fx * theta_d * points[:, 0] / r + cx, fy * theta_d * points[:, 1] / r + cy], axis=1)
    got = fsp.Camera.from_file(path).project(points)
    np.testing.assert_allclose(got, expected, atol=1e-6)


def test_double_sphere_projection_is_usenkos_and_its_validity_region():
    path = fixture("realfisheye/double-sphere/calibration.json")
    p = json.loads(path.read_text())["value0"]["intrinsics"][0]["intrinsics"]
    fx, fy, cx, cy, xi, alpha = (p[k] for k in ("fx", "fy", "cx", "cy", "xi", "alpha"))
    rng = np.random.default_rng(1)
    points = rng.normal(size=(400, 3))
    x, y, z = points.T
    d1 = np.sqrt(x * x + y * y + z * z)
    d2 = np.sqrt(x * x + y * y + (xi * d1 + z) ** 2)
    den = alpha * d2 + (1 - alpha) * (xi * d1 + z)
    w1 = alpha / (1 - alpha) if alpha <= 0.5 else (1 - alpha) / alpha
    w2 = (w1 + xi) / math.sqrt(2 * w1 * xi + xi * xi + 1)
    valid = z > -w2 * d1
    cam = fsp.Camera.from_file(path)
    got = cam.project(points)
    expected = np.stack([fx * x / den + cx, fy * y / den + cy], axis=1)
    np.testing.assert_allclose(got[valid], expected[valid], atol=1e-6)
    assert np.isnan(got[~valid]).all(), "a point outside the model's range projects to NaN"
    assert (~valid).any() and valid.any()
    # the image's corners are beyond the model's range: not in the valid field
    mask = cam.valid_mask()
    assert not mask[0, 0] and mask[240, 320] and 0.5 < mask.mean() < 1.0


def test_a_camera_of_a_multi_camera_file_is_picked_with_a_selector():
    path = fixture("realfisheye/opencv-fisheye/front-camchain.yaml")
    a = fsp.Camera.from_file(f"{path}#cam0")
    b = fsp.Camera.from_file(fixture("realfisheye/opencv-fisheye/front.yaml"))
    pixels = np.array([[10.0, 20.0], [480.0, 320.0], [900.0, 600.0]])
    np.testing.assert_allclose(a.unproject(pixels), b.unproject(pixels), atol=1e-12)
    with pytest.raises(fsp.Error, match="cam7"):
        fsp.Camera.from_file(f"{path}#cam7")


def test_bad_camera_files_raise_the_librarys_message(tmp_path):
    with pytest.raises(fsp.Error, match=r"missing\.yaml: No such file"):
        fsp.Camera.from_file(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                   "   data: [ 300., 0., 480., 0., 300., 320., 0., 0., 1. ]\n")
    with pytest.raises(fsp.Error) as e:
        fsp.Camera.from_file(bad)
    assert "bad.yaml" in str(e.value) and "dist_coeffs" in str(e.value), str(e.value)
    garbage = tmp_path / "garbage.json"
    garbage.write_text("{ not json")
    with pytest.raises(fsp.Error, match="garbage.json"):
        fsp.Camera.from_file(garbage)
    with pytest.raises(ValueError, match="unknown camera format `matlab`"):
        fsp.Camera.from_file(bad, format="matlab")


def test_wrong_arrays_raise_with_the_expected_shape():
    cam = fsp.Camera.from_file(fixture("woodscape/front.json"))
    with pytest.raises(ValueError, match=r"points: expected an array of shape \(N, 3\), got shape \(4, 2\)"):
        cam.project(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"pixels: expected an array of shape \(N, 2\), got shape \(3,\)"):
        cam.unproject(np.zeros(3))
    with pytest.raises(TypeError, match="points"):
        cam.project([["a", "b", "c"]])
    # lists and other dtypes are converted
    np.testing.assert_allclose(cam.project([[0, 0, 1]]), cam.project(np.array([[0.0, 0.0, 1.0]], np.float32)))
    assert cam.project(np.zeros((0, 3))).shape == (0, 2)
