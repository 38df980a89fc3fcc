"""What the Python package's tests need from outside the repository, asked for one way (as the Rust
tests ask `crates/test-support`): a fixture under the checkout's sibling `shared/fixtures`. A missing
one skips the test with its reason, printed and appended to the file `$FSP_SKIP_LOG` names (`cargo
xtask test` lists those at the end); under `CI=true` it fails the test instead."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared"


def _unavailable(why: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true but {why}")
    test = os.environ.get("PYTEST_CURRENT_TEST", "python/tests").split(" ")[0]
    line = f"skipped: python/tests/{test.split('python/tests/')[-1]}: {why}"
    print(line)
    log = os.environ.get("FSP_SKIP_LOG")
    if log:
        with open(log, "a", encoding="utf-8") as f:
            f.write(line + "\n")
    pytest.skip(why)


def fixture(rel: str) -> Path:
    """The fixture file `shared/fixtures/<rel>`, or a skip (a failure under CI=true)."""
    path = SHARED / "fixtures" / rel
    if not path.is_file():
        if SHARED.is_dir():
            _unavailable(f"fixture {rel} not found under ../shared/fixtures")
        else:
            _unavailable(f"../shared not found (fixture {rel})")
    return path


#: The real cameras of the fixtures: calibration file, a photograph taken with it, model, format.
CAMERAS = [
    ("realfisheye/double-sphere/calibration.json", "realfisheye/double-sphere/sample.jpg", "double_sphere", "basalt"),
    ("realfisheye/ocamcalib/calib_results_0.txt", "realfisheye/ocamcalib/img0.jpg", "ocam", "ocamcalib"),
    ("realfisheye/opencv-fisheye/front.yaml", "realfisheye/opencv-fisheye/front.png", "kannala_brandt", "opencv"),
    ("realfisheye/opencv-fisheye/front-camchain.yaml", "realfisheye/opencv-fisheye/front.png", "kannala_brandt", "kalibr"),
    ("woodscape/front.json", "woodscape/front.jpg", "radial_poly", "woodscape"),
]


@pytest.fixture(scope="session")
def detector():
    """The shipped FisheyeSuperPoint on the CPU in fp32 (the same numbers on every machine)."""
    import fisheye_superpoint as fsp

    return fsp.Detector(device="cpu", precision="fp32")
