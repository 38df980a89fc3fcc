//! `--max-memory` through the binary: a frame too large for the budget is detected in tiles with
//! the keypoints of the whole frame, a budget that cannot hold even one tile is refused naming the
//! flag, and `detect` and `match` report where each image's time went.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn fsp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp")
}

fn ok(out: Output, what: &str) -> Output {
    assert!(out.status.success(), "{what} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn points(v: &Value) -> Vec<(f64, f64, f64)> {
    let (k, s) = (v["keypoints"].as_array().unwrap(), v["scores"].as_array().unwrap());
    k.iter()
        .zip(s)
        .map(|(p, s)| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap(), s.as_f64().unwrap()))
        .collect()
}

#[test]
fn a_frame_in_tiles_gives_the_whole_frames_keypoints() {
    let Some(image) = test_support::require_fixture("realfisheye/ocamcalib/img0.jpg") else { return };
    let tmp = tempfile::tempdir().unwrap();
    let image = image.to_str().unwrap();
    let common = ["detect", "--image", image, "--precision", "fp32", "--device", "cpu", "--size", "800x800"];
    let out = |name: &str| tmp.path().join(name).to_str().unwrap().to_string();
    ok(fsp(&[&common[..], &["--out", &out("whole")]].concat()), "whole frame");
    // 800×800 needs about 0.35 GB: 100 MB forces tiles
    ok(fsp(&[&common[..], &["--out", &out("tiled"), "--max-memory", "100M"]].concat()), "tiles");
    let (whole, tiled) = (json(&tmp.path().join("whole.json")), json(&tmp.path().join("tiled.json")));
    assert_eq!(whole["time"]["tiles"], 1);
    assert!(tiled["time"]["tiles"].as_u64().unwrap() >= 4, "{}", tiled["time"]);
    for t in [&whole["time"], &tiled["time"]] {
        for field in ["read_s", "network_s", "decode_s"] {
            assert!(t[field].as_f64().unwrap() > 0.0, "{field} in {t}");
        }
    }
    let (a, b) = (points(&whole), points(&tiled));
    assert_eq!(a.len(), b.len());
    // the maps agree to fp32 rounding: the same keypoints, scores within 1e-5
    let close = a
        .iter()
        .filter(|p| {
            b.iter().any(|q| (p.0 - q.0).abs() < 1e-3 && (p.1 - q.1).abs() < 1e-3 && (p.2 - q.2).abs() < 1e-5)
        })
        .count();
    assert!(close * 1000 >= 998 * a.len(), "{close} of {} keypoints found again in tiles", a.len());

    // not even the smallest tile fits: one error naming the flag, nothing written
    let e = fsp(&[&common[..], &["--out", &out("none"), "--max-memory", "1M"]].concat());
    assert!(!e.status.success());
    let msg = String::from_utf8_lossy(&e.stderr);
    assert!(msg.contains("--max-memory") && msg.contains("1 MB"), "{msg}");
    assert!(!tmp.path().join("none.json").exists() && !tmp.path().join("none.npz").exists());
    let e = fsp(&[&common[..], &["--out", &out("bad"), "--max-memory", "4X"]].concat());
    assert!(!e.status.success());
    assert!(String::from_utf8_lossy(&e.stderr).contains("unknown unit 'x'"));
}

#[test]
fn match_reports_each_images_detection_time_and_the_matching_time() {
    let Some(image) = test_support::require_fixture("realfisheye/double-sphere/sample.jpg") else { return };
    let tmp = tempfile::tempdir().unwrap();
    let image = image.to_str().unwrap();
    let prefix = tmp.path().join("m");
    let args =
        ["match", "--image", image, "--image", image, "--size", "320x256", "--out", prefix.to_str().unwrap()];
    let out = ok(fsp(&args), "match");
    let v = json(&tmp.path().join("m.json"));
    let t = &v["time"];
    assert!(t["match_s"].as_f64().unwrap() > 0.0, "{t}");
    for i in 0..2 {
        assert!(t["detect"][i]["network_s"].as_f64().unwrap() > 0.0, "{t}");
    }
    assert!(String::from_utf8_lossy(&out.stderr).contains("ms matching"));
}
