//! `--precision` through the binary: bf16 evaluates like fp32 on the demo's fisheye test split, and a CPU
//! without native bf16 falls back (auto) or refuses (explicit bf16) as `docs/precision.md` says.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use superpoint_net::tch::Device;
use superpoint_net::{Arch, LayoutChoice, PrecisionChoice, SuperPointNet};

fn fsp(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fsp-e2e"));
    c.args(args);
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().expect("running fsp")
}

fn ok(out: Output, what: &str) -> Output {
    assert!(
        out.status.success(),
        "{what} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A SuperPoint with descriptors: the committed MagicPoint's encoder and detector, and a seeded
/// descriptor head (so the descriptor path is exercised with real detector weights).
fn weights(dir: &Path) -> PathBuf {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mp = SuperPointNet::load(
        &repo.join("data/magicpoint/magicpoint.safetensors"),
        LayoutChoice::Auto,
        Device::Cpu,
    )
    .unwrap();
    superpoint_net::tch::manual_seed(11);
    let net = SuperPointNet::new(Arch { descriptor: true, ..mp.arch }, Device::Cpu);
    let from = mp.vs.variables();
    superpoint_net::tch::no_grad(|| {
        for (name, var) in net.vs.variables() {
            if let Some(src) = from.get(&name) {
                var.shallow_clone().copy_(src);
            }
        }
    });
    let path = dir.join("sp.safetensors");
    net.save(&path).unwrap();
    path
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

#[test]
fn bf16_evaluates_like_fp32_on_the_sample_set() {
    let test = datasets::fisheye_set::ensure_demo().unwrap().test;
    let models = test.models.clone().expect("the test split is in the RobotCar layout");
    let camera = datasets::samples::robotcar_set::CAMERA_NAME;
    if !test_support::require_bf16_hardware(PrecisionChoice::Bf16.resolve(Device::Cpu)) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let w = weights(tmp.path());
    let method = format!("net={}", w.display());
    let mut reports = Vec::new();
    for p in ["fp32", "bf16"] {
        let out = tmp.path().join(p);
        let args = ["eval-robotcar", "--methods", &method, "--precision", p, "--device", "cpu"];
        let data = ["--robotcar", test.images.to_str().unwrap(), "--models", models.to_str().unwrap()];
        let rest = ["--camera", camera, "--figures", "0", "--out", out.to_str().unwrap()];
        ok(fsp(&[&args[..], &data[..], &rest[..]].concat(), &[]), p);
        let r = report(&out);
        assert_eq!(r["config"]["networks"]["net"]["precision"], p, "the report names the precision");
        reports.push(r);
    }
    let records = |r: &Value| r["results"].as_array().unwrap().clone();
    let (a, b) = (records(&reports[0]), records(&reports[1]));
    assert_eq!(a.len(), b.len());
    let mut compared = 0;
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((&x["subset"], &x["metric"], &x["nms"]), (&y["subset"], &y["metric"], &y["nms"]));
        let metric = x["metric"].as_str().unwrap();
        let (u, v) = (x["value"].as_f64().unwrap(), y["value"].as_f64().unwrap());
        if metric.starts_with("RMSE") {
            // Localisation errors are in pixels, not shares: within 5 % of each other.
            assert!((u - v).abs() <= 0.05 * u.max(v), "{} {metric}: fp32 {u} px vs bf16 {v} px", x["subset"]);
            continue;
        }
        eprintln!("{} {metric} NMS {}: fp32 {u:.4}, bf16 {v:.4}", x["subset"], x["nms"]);
        assert!((u - v).abs() <= 0.01, "{} {metric}: fp32 {u} vs bf16 {v}", x["subset"]);
        compared += 1;
    }
    assert!(compared >= 6, "repeatability and M_c of both subsets compared");
}

#[test]
fn without_native_bf16_auto_falls_back_and_bf16_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let w = weights(tmp.path());
    let img = tmp.path().join("a.png");
    image::GrayImage::from_fn(64, 48, |x, y| image::Luma([((x * 9 + y * 5 + x * y) % 256) as u8]))
        .save(&img)
        .unwrap();
    let no_bf16 = [(superpoint_net::precision::NO_BF16_ENV, "1")];
    let detect = |p: &str, out: &str| {
        let out = tmp.path().join(out);
        let args = ["detect", "--weights", w.to_str().unwrap(), "--image", img.to_str().unwrap()];
        (
            fsp(
                &[&args[..], &["--device", "cpu", "--precision", p, "--out", out.to_str().unwrap()]].concat(),
                &no_bf16,
            ),
            out,
        )
    };
    let (res, out) = detect("bf16", "b");
    assert!(!res.status.success(), "explicit bf16 without native support must fail");
    let msg = String::from_utf8_lossy(&res.stderr);
    assert!(msg.contains("--precision bf16") && msg.lines().count() <= 2, "{msg}");
    assert!(!out.with_extension("json").exists() && !out.with_extension("npz").exists(), "no output");
    let (res, out) = detect("auto", "a");
    let res = ok(res, "detect --precision auto");
    let msg = String::from_utf8_lossy(&res.stderr);
    let notes: Vec<&str> = msg.lines().filter(|l| l.contains("precision auto")).collect();
    assert_eq!(notes.len(), 1, "one line says why fp32 is used: {msg}");
    let json: Value = serde_json::from_slice(&std::fs::read(out.with_extension("json")).unwrap()).unwrap();
    assert_eq!(json["precision"], "fp32");
}
