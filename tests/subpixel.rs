//! Sub-pixel keypoints through the binary: `detect --subpixel true|false` (the keypoints of the JSON
//! and the npz) and the benchmarks' record of the setting.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn fsp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .expect("valid JSON")
}

fn points(v: &Value) -> Vec<[f64; 2]> {
    v.as_array().unwrap().iter().map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()]).collect()
}

fn is_pixel(p: &[f64; 2]) -> bool {
    p[0].fract() == 0.0 && p[1].fract() == 0.0
}

#[test]
fn detect_subpixel_moves_each_keypoint_within_its_pixel_and_off_keeps_integers() {
    let d = tempfile::tempdir().unwrap();
    let image = d.path().join("board.png");
    // a slanted checkerboard: corners that fall between pixels
    image::GrayImage::from_fn(96, 72, |x, y| {
        let (u, v) = (x as f32 * 0.96 + y as f32 * 0.28, y as f32 * 0.96 - x as f32 * 0.28);
        image::Luma([if ((u / 11.0).floor() + (v / 11.0).floor()) as i32 % 2 == 0 { 40 } else { 210 }])
    })
    .save(&image)
    .unwrap();
    let weights =
        concat!(env!("CARGO_MANIFEST_DIR"), "/../data/fisheye-superpoint/fisheye-superpoint.safetensors");
    let run = |setting: Option<&str>, out: &str| {
        let prefix = d.path().join(out);
        let mut args = vec!["detect", "--weights", weights, "--image", image.to_str().unwrap()];
        args.extend(["--out", prefix.to_str().unwrap(), "--device", "cpu", "--quiet"]);
        if let Some(s) = setting {
            args.extend(["--subpixel", s]);
        }
        let o = fsp(&args);
        assert!(o.status.success(), "--subpixel {setting:?}: {}", text(&o.stderr));
        let j = json(&prefix.with_extension("json"));
        let npz = keypoints::Detections::read_npz(&prefix.with_extension("npz")).unwrap();
        (j, npz)
    };
    let (off, off_npz) = run(Some("false"), "off");
    let (on, on_npz) = run(Some("true"), "on");
    assert_eq!((off["subpixel"].as_bool(), on["subpixel"].as_bool()), (Some(false), Some(true)));
    let (p_off, p_on) = (points(&off["keypoints"]), points(&on["keypoints"]));
    assert!(p_off.len() >= 20, "the board has corners: {}", p_off.len());
    assert!(p_off.iter().all(is_pixel), "off: integer pixels only");
    // on: the same keypoints in the same order, each within half a pixel of its pixel, most moved
    assert_eq!(p_on.len(), p_off.len());
    assert_eq!(on["scores"], off["scores"]);
    for (a, b) in p_on.iter().zip(&p_off) {
        assert!((a[0] - b[0]).abs() <= 0.5 && (a[1] - b[1]).abs() <= 0.5, "{a:?} from {b:?}");
    }
    let moved = p_on.iter().filter(|p| !is_pixel(p)).count();
    assert!(moved * 2 > p_on.len(), "only {moved} of {} keypoints are off the integers", p_on.len());
    // the npz holds the same positions as the JSON (which writes each f32 as its shortest
    // decimal), and the descriptors moved with the points
    let as_f32 = |v: &[[f64; 2]]| -> Vec<[f32; 2]> { v.iter().map(|p| [p[0] as f32, p[1] as f32]).collect() };
    assert_eq!((&on_npz.points, &off_npz.points), (&as_f32(&p_on), &as_f32(&p_off)));
    assert_ne!(on_npz.descriptors, off_npz.descriptors);
    // no flag: the documented default
    let (default, _) = run(None, "default");
    let want = if benchmarks::DEFAULT_SUBPIXEL { &on } else { &off };
    assert_eq!(default["keypoints"], want["keypoints"]);
    // a value other than true or false is refused, naming the flag
    let o = fsp(&["detect", "--image", image.to_str().unwrap(), "--out", "x", "--subpixel", "yes"]);
    let e = text(&o.stderr);
    assert!(!o.status.success() && e.contains("--subpixel") && e.contains("true, false"), "{e}");
}

#[test]
fn bench_hpatches_records_the_setting_and_each_methods_refinement() {
    let d = tempfile::tempdir().unwrap();
    for (setting, harris) in [("true", "cornerSubPix"), ("false", "none")] {
        let out = d.path().join(setting);
        let o = fsp(&[
            "bench-hpatches",
            "--methods",
            "harris,fast",
            "--max-sequences",
            "1",
            "--rep-size",
            "160x120",
            "--hc-size",
            "160x120",
            "--figures",
            "0",
            "--quiet",
            "--subpixel",
            setting,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let r = json(&out.join("report.json"));
        let record = &r["config"]["subpixel"];
        assert_eq!(record["on"].as_bool(), Some(setting == "true"), "{record}");
        assert!(record["methods"]["harris"].as_str().unwrap().contains(harris), "{record}");
        assert_eq!(record["methods"]["fast"], "none", "FAST has no refinement: {record}");
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        let rule =
            if setting == "true" { "sub-pixel keypoints (--subpixel true" } else { "(--subpixel false)" };
        assert!(md.lines().any(|l| l.starts_with("Protocol:") && l.contains(rule)), "{md}");
    }
}
