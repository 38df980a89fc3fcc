//! `fsp train` reliability: a SuperPoint training killed mid-run and resumed reproduces the loss log of
//! an uninterrupted run step for step, no checkpoint file is ever truncated, and bad training images
//! are named (or skipped with `--skip-bad`) before anything trains.

use image::GrayImage;
use keypoints::Detections;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SIDE: u32 = 64;

/// Six 80×64 plain images (centre-cropped to 64² for training), their labels, and a fisheye camera.
fn data(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let (images, labels) = (dir.join("images"), dir.join("labels"));
    std::fs::create_dir_all(&images).unwrap();
    std::fs::create_dir_all(&labels).unwrap();
    for k in 0..6u32 {
        let img =
            GrayImage::from_fn(80, 64, |x, y| image::Luma([(((x / 6 + y / 5 + k) % 3) * 90 + 20) as u8]));
        img.save(images.join(format!("{}.png", 100 + k))).unwrap();
        let points: Vec<[f32; 2]> =
            (0..12).map(|i| [((i * 11 + k * 3) % 60) as f32, ((i * 7) % 60) as f32]).collect();
        let scores = vec![1.0; points.len()];
        Detections { points, scores, descriptors: None }
            .write_npz(&labels.join(format!("{}.npz", 100 + k)))
            .unwrap();
    }
    let camera = dir.join("camera.json");
    let cam = r#"{"model": "radial_poly", "coefficients": [60.0, 0.0, -3.0, 0.0], "principal_point": [39.5, 31.5],
                  "aspect_ratio": 1.0, "size": [80, 64]}"#;
    std::fs::write(&camera, cam).unwrap();
    (images, labels, camera)
}

fn config(dir: &Path) -> PathBuf {
    config_with(dir, "tiny.json", 14, "[]")
}

/// The tiny run's configuration with `steps` and the learning-rate schedule `schedule` (JSON).
fn config_with(dir: &Path, name: &str, steps: u64, schedule: &str) -> PathBuf {
    let p = dir.join(name);
    let cfg = format!(
        r#"{{"superpoint": {{"size": {SIDE}, "steps": {steps}, "batch": 2, "checkpoint_every": 3, "bank_warps": 10,
            "threads": 1, "init_from_detector": false, "validation": {{"every": 5, "images": 2}},
            "lr_schedule": {schedule}}}}}"#
    );
    std::fs::write(&p, cfg).unwrap();
    p
}

fn train_cmd(dir: &Path, out: &Path, extra: &[&str]) -> Command {
    train_cmd_with(dir, out, &config(dir), extra)
}

/// `fsp train` of the tiny run with the configuration file `config`.
fn train_cmd_with(dir: &Path, out: &Path, config: &Path, extra: &[&str]) -> Command {
    let (images, labels, camera) = (dir.join("images"), dir.join("labels"), dir.join("camera.json"));
    let mut c = Command::new(env!("CARGO_BIN_EXE_fsp-e2e"));
    c.args([
        "train",
        "--stage",
        "superpoint",
        "--preset",
        "demo",
        "--mode",
        "fisheye",
        "--quiet",
        "--device",
        "cpu",
    ])
    .arg("--config")
    .arg(config)
    .arg("--images")
    .arg(images)
    .arg("--labels")
    .arg(labels)
    .arg("--camera")
    .arg(camera)
    .args(["--every", "2"])
    .arg("--out")
    .arg(out)
    .args(extra);
    c
}

fn run_ok(mut c: Command) {
    let o = c.output().expect("running fsp");
    assert!(o.status.success(), "fsp failed:\n{}", String::from_utf8_lossy(&o.stderr));
}

/// `(step, loss, det_a, det_b, desc)` of every log line, and the validations.
fn log(run: &Path) -> (Vec<[f64; 5]>, Vec<Value>) {
    let text = std::fs::read_to_string(run.join("superpoint").join("log.jsonl")).unwrap();
    let recs: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let losses = recs
        .iter()
        .map(|r| ["step", "loss", "det_a", "det_b", "desc"].map(|k| r[k].as_f64().unwrap()))
        .collect();
    (losses, recs.iter().filter_map(|r| r.get("validation").cloned()).collect())
}

fn log_lines(run: &Path) -> usize {
    std::fs::read_to_string(run.join("superpoint").join("log.jsonl")).map(|t| t.lines().count()).unwrap_or(0)
}

/// Every checkpoint file present parses completely.
fn checkpoints_intact(run: &Path) {
    let dir = run.join("superpoint").join("checkpoints");
    let state: Value = serde_json::from_slice(&std::fs::read(dir.join("state.json")).unwrap()).unwrap();
    for key in ["weights", "optimizer"] {
        assert!(dir.join(state[key].as_str().unwrap()).exists(), "state.json names a missing {key} file");
    }
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".safetensors") {
            superpoint_net::weights::read_safetensors(&p).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        }
    }
}

#[test]
fn killed_training_resumes_to_the_same_loss_curve() {
    let d = tempfile::tempdir().unwrap();
    data(d.path());
    let full = d.path().join("full");
    run_ok(train_cmd(d.path(), &full, &[]));
    let (want, validations) = log(&full);
    assert_eq!(want.len(), 14);
    assert!(validations.len() == 3, "validation after steps 5, 10 and the last: {validations:?}");
    assert!(validations[0]["repeatability_viewpoint"].is_number(), "{:?}", validations[0]);

    // kill a second run while it trains, then resume it
    let part = d.path().join("part");
    let mut child =
        train_cmd(d.path(), &part, &[]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    while log_lines(&part) < 5 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let killed_at = log_lines(&part);
    assert!(killed_at < 14, "the run finished before it was killed ({killed_at} steps)");
    checkpoints_intact(&part);
    // a rerun without --resume refuses to overwrite it
    let o = train_cmd(d.path(), &part, &[]).output().unwrap();
    assert!(!o.status.success());
    run_ok(train_cmd(d.path(), &part, &["--resume"]));
    checkpoints_intact(&part);
    let (got, _) = log(&part);
    assert_eq!(
        got, want,
        "resumed loss log differs from the uninterrupted one (killed after {killed_at} steps)"
    );
    let wa =
        superpoint_net::weights::read_safetensors(&full.join("superpoint/superpoint.safetensors")).unwrap();
    let wb =
        superpoint_net::weights::read_safetensors(&part.join("superpoint/superpoint.safetensors")).unwrap();
    assert!(wa.iter().all(|(k, v)| v.equal(&wb[k])), "final weights differ");
}

#[test]
fn a_finished_run_continues_to_a_larger_budget_with_a_decayed_learning_rate() {
    let d = tempfile::tempdir().unwrap();
    data(d.path());
    let run = d.path().join("run");
    run_ok(train_cmd(d.path(), &run, &[]));
    let (first, _) = log(&run);
    // the same budget again: finished, nothing retrained
    run_ok(train_cmd(d.path(), &run, &["--resume"]));
    assert_eq!(log(&run).0, first);
    // the framing of the images may not change either
    let o = train_cmd(d.path(), &run, &["--resume", "--crop", "none"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--crop square"), "{err}");
    // … and a run on padded frames trains and records it
    let padded = d.path().join("padded");
    run_ok(train_cmd(d.path(), &padded, &["--crop", "none"]));
    let run_json: Value = serde_json::from_slice(&std::fs::read(padded.join("run.json")).unwrap()).unwrap();
    assert_eq!(run_json["data"]["framing"], "pad");
    assert_eq!(log(&padded).0.len(), 14);
    // a decay that would change steps already taken is refused, naming the learning rate
    let early = config_with(d.path(), "early.json", 18, r#"[{"from_step": 10, "lr": 1e-5}]"#);
    let o = train_cmd_with(d.path(), &run, &early, &["--resume"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("learning rate"), "{err}");
    // 4 more steps at a tenth of the rate: the first 14 are those of the finished run
    let more = config_with(d.path(), "more.json", 18, r#"[{"from_step": 14, "lr": 1e-5}]"#);
    run_ok(train_cmd_with(d.path(), &run, &more, &["--resume"]));
    let (got, _) = log(&run);
    assert_eq!(got.len(), 18);
    assert_eq!(got[..14], first[..]);
    let report: Value =
        serde_json::from_slice(&std::fs::read(run.join("superpoint").join("report.json")).unwrap()).unwrap();
    assert_eq!(report["steps"], 18);
}

#[test]
fn bad_training_images_stop_the_run_before_training_or_are_skipped() {
    let d = tempfile::tempdir().unwrap();
    let (images, _, _) = data(d.path());
    let bytes = std::fs::read(images.join("100.png")).unwrap();
    std::fs::write(images.join("102.png"), &bytes[..bytes.len() / 3]).unwrap();
    let out = d.path().join("run");
    let o = train_cmd(d.path(), &out, &[]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("102.png") && err.contains("--skip-bad"), "{err}");
    assert!(!out.join("superpoint").exists(), "nothing may train when an image is bad");
    run_ok(train_cmd(d.path(), &out, &["--skip-bad"]));
    let run: Value = serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["data"]["training_images"], 2, "3 of 6 selected by --every 2, one skipped");
}
