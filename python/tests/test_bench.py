"""`fisheye_superpoint.bench_hpatches` and `eval_robotcar`: the CLI's options as keywords, the
report folder written and its report.json returned; bad options raise with the CLI's message."""

import json

import pytest

import fisheye_superpoint as fsp
from conftest import fixture


def test_eval_robotcar_on_a_real_camera_returns_report_json(tmp_path):
    calibration = fixture("realfisheye/double-sphere/calibration.json")
    out = tmp_path / "report"
    options = dict(
        images=calibration.parent,
        camera=calibration,
        methods=["fast", "fisheye-superpoint"],
        count=1,
        figures=0,
        device="cpu",
        precision="fp32",
        compare=["fisheye-superpoint:fast"],
    )
    report = fsp.eval_robotcar(out=out, **options)
    assert report == json.loads((out / "report.json").read_text())
    assert (out / "report.md").is_file() and (out / "pairs.csv").is_file()
    assert {r["method"] for r in report["results"]} == {"fast", "fisheye-superpoint"}
    assert report["comparisons"], "--compare added A − B"
    # 640×480 frames: measured at the largest square that fits, and said so
    assert "480" in json.dumps(report["config"])
    again = fsp.eval_robotcar(out=tmp_path / "again", **options)
    assert again["results"] == report["results"], "the same inputs and seed give the same report"


def test_bench_hpatches_on_the_embedded_sample(tmp_path):
    report = fsp.bench_hpatches(out=tmp_path / "hp", methods="fast,harris", max_sequences=1, figures=0)
    assert {r["method"] for r in report["results"]} == {"fast", "harris"}
    metrics = {r["metric"] for r in report["results"]}
    assert "repeatability" in metrics, metrics
    assert report == json.loads((tmp_path / "hp" / "report.json").read_text())


def test_bad_options_raise_with_the_clis_message(tmp_path):
    out = tmp_path / "x"
    with pytest.raises(fsp.Error, match='unknown method "nope" in --methods'):
        fsp.bench_hpatches(out=out, methods=["nope"])
    with pytest.raises(TypeError, match="missing the option out"):
        fsp.bench_hpatches(methods=["fast"])
    with pytest.raises(TypeError, match="unexpected keyword argument 'hc_sise'"):
        fsp.bench_hpatches(out=out, hc_sise=(640, 480))
    with pytest.raises(TypeError, match="option eps='a'"):
        fsp.bench_hpatches(out=out, eps="a")
    with pytest.raises(fsp.Error, match="--compare fast:sift: no method named sift among --methods"):
        fsp.bench_hpatches(out=out, methods=["fast"], compare=[("fast", "sift")])
    with pytest.raises(fsp.Error, match="--images needs --camera CAMERA_FILE"):
        fsp.eval_robotcar(out=out, images=tmp_path)
    with pytest.raises(fsp.Error, match="--robotcar and --images name two folders"):
        fsp.eval_robotcar(out=out, images=tmp_path, robotcar=tmp_path, models=tmp_path)
    with pytest.raises(ValueError, match="split"):
        fsp.eval_robotcar(out=out, split="test")
    assert not out.exists(), "nothing is written by a refused run"
