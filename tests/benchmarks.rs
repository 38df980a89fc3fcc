//! End to end: both benchmark commands on a tiny generated sample set with classical methods.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn fsp(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp");
    assert!(
        out.status.success(),
        "fsp {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn report(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("report.json")).expect("report.json");
    serde_json::from_str(&text).expect("valid JSON")
}

fn results(r: &Value) -> &Vec<Value> {
    r["results"].as_array().expect("results list")
}

fn check_records(r: &Value, dataset: &str) {
    let recs = results(r);
    assert!(!recs.is_empty());
    for rec in recs {
        for key in ["method", "dataset", "subset", "metric", "nms", "k", "size", "pairs", "value"] {
            assert!(rec.get(key).is_some(), "record lacks {key}: {rec}");
        }
        assert_eq!(rec["dataset"], dataset);
        let v = rec["value"].as_f64().expect("finite value");
        if rec["metric"] != "RMSE" {
            assert!((0.0..=1.0).contains(&v), "value out of [0, 1]: {rec}");
        } else {
            assert!(v >= 0.0);
        }
    }
    assert_eq!(r["sample_data"], true, "the tiny set is sample data");
}

fn value(r: &Value, method: &str, subset: &str, metric: &str, nms: u64) -> f64 {
    results(r)
        .iter()
        .find(|x| x["method"] == method && x["subset"] == subset && x["metric"] == metric && x["nms"] == nms)
        .unwrap_or_else(|| panic!("no record {method} {subset} {metric} {nms}"))["value"]
        .as_f64()
        .unwrap()
}

#[test]
fn hpatches_and_robotcar_on_tiny_samples() {
    let tmp = tempfile::tempdir().unwrap();
    let samples = tmp.path().join("samples");
    fsp(&["make-samples", "--tiny", "--out", samples.to_str().unwrap()]);

    // HPatches layout, small sizes.
    let hp_out = tmp.path().join("hp");
    let hp = samples.join("hpatches-sequences-release");
    // ORB's 31 px border leaves almost nothing of an 80×64 image: SIFT is the descriptor method here.
    let args = ["bench-hpatches", "--hpatches", hp.to_str().unwrap(), "--methods", "harris,sift"];
    let sizes =
        ["--rep-size", "80x64", "--hc-size", "96x72", "--figures", "1", "--out", hp_out.to_str().unwrap()];
    fsp(&[&args[..], &sizes[..]].concat());
    let r = report(&hp_out);
    check_records(&r, "hpatches");
    for f in ["report.md", "pairs.csv", "timing.json"] {
        assert!(hp_out.join(f).is_file(), "{f} missing");
    }
    assert!(value(&r, "sift", "viewpoint", "H_c", 8).is_finite());
    let md = std::fs::read_to_string(hp_out.join("report.md")).unwrap();
    assert!(md.contains("Table 1") && md.contains("Table 2") && md.contains("**"), "{md}");

    // RobotCar layout with a test bank holding only the identity warp: viewpoint pairs are the same
    // image twice, so a deterministic detector repeats perfectly.
    let bank = tmp.path().join("identity_bank.json");
    std::fs::write(&bank, r#"{"seed": 0, "warps": [{"rotation_deg": [0, 0, 0], "translation": [0, 0, 0]}]}"#)
        .unwrap();
    let rc_out = tmp.path().join("rc");
    let rc = samples.join("robotcar");
    let (images, models) = (rc.join("mono_left"), rc.join("models"));
    let exported = tmp.path().join("pairs");
    let (images, models, bank) = (images.to_str().unwrap(), models.to_str().unwrap(), bank.to_str().unwrap());
    // The same evaluation every time: identity test bank, three classical methods, small sides.
    let rc_args = |out: &Path, extra: &[&str]| {
        let base = ["eval-robotcar", "--robotcar", images, "--models", models, "--test-bank", bank];
        let sides = ["--methods", "fast,harris,sift", "--rep-side", "64", "--match-side", "96"];
        let out = out.to_str().unwrap().to_string();
        let mut all: Vec<String> = base.iter().chain(&sides).chain(extra).map(|s| s.to_string()).collect();
        all.extend(["--out".to_string(), out]);
        all
    };
    let exported_arg = exported.to_str().unwrap();
    let first = rc_args(&rc_out, &["--camera", "mono_left", "--export-pairs", exported_arg]);
    fsp(&first.iter().map(String::as_str).collect::<Vec<_>>());
    let r = report(&rc_out);
    check_records(&r, "robotcar");
    for m in ["fast", "harris"] {
        for nms in [4, 8] {
            assert_eq!(value(&r, m, "viewpoint", "repeatability", nms), 1.0, "{m} NMS {nms}");
        }
    }
    assert_eq!(value(&r, "sift", "viewpoint", "M_c", 8), 1.0, "identical images match perfectly");
    // The identity warp goes through π(π⁻¹(x)): exact to the solver's precision.
    assert!(value(&r, "sift", "viewpoint", "RMSE", 8) < 1e-6);
    assert!(exported.join("pairs.json").is_file());
    assert!(rc_out.join("figure3_warp.png").is_file(), "the Figure 3 warp figure is part of the report");

    // Same inputs and seed → identical report.json.
    let again = tmp.path().join("rc2");
    fsp(&rc_args(&again, &[]).iter().map(String::as_str).collect::<Vec<_>>());
    let a = std::fs::read(rc_out.join("report.json")).unwrap();
    let b = std::fs::read(again.join("report.json")).unwrap();
    assert_eq!(a, b, "report.json must not depend on anything but the inputs and the seed");

    // One side for both measures: the same pairs, each counted once.
    let pairs = |r: &Value, metric: &str| {
        results(r).iter().find(|x| x["method"] == "sift" && x["metric"] == metric).unwrap()["pairs"]
            .as_u64()
            .unwrap()
    };
    let same = tmp.path().join("rc-same");
    let mut one_side = rc_args(&same, &[]);
    let i = one_side.iter().position(|a| a == "--match-side").unwrap();
    one_side[i + 1] = "64".into();
    fsp(&one_side.iter().map(String::as_str).collect::<Vec<_>>());
    let r_same = report(&same);
    assert_eq!(pairs(&r_same, "M_c"), pairs(&r, "M_c"), "pairs at one side are not doubled");
    assert_eq!(pairs(&r_same, "repeatability"), pairs(&r, "repeatability"));

    // A mask that allows the whole frame changes nothing; one of another size is refused by name.
    let frame = std::fs::read_dir(images)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "png"))
        .unwrap();
    let (w, h) = image::image_dimensions(&frame).unwrap();
    let full = tmp.path().join("full-mask.png");
    image::GrayImage::from_pixel(w, h, image::Luma([255])).save(&full).unwrap();
    let masked = tmp.path().join("rc-mask");
    fsp(&rc_args(&masked, &["--mask", full.to_str().unwrap()])
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert_eq!(
        report(&masked)["results"],
        r["results"],
        "an all-allowing mask leaves every number as it was"
    );
    let wrong = tmp.path().join("wrong-mask.png");
    image::GrayImage::from_pixel(w / 2, h, image::Luma([255])).save(&wrong).unwrap();
    let bad = tmp.path().join("rc-bad-mask");
    let o = Command::new(env!("CARGO_BIN_EXE_fsp-e2e"))
        .args(rc_args(&bad, &["--mask", wrong.to_str().unwrap()]))
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && msg.contains("wrong-mask.png") && msg.contains(&format!("{w}×{h}")),
        "{msg}"
    );
    assert!(!bad.join("report.json").exists());

    // Imported features: the exported pairs, described by a detector of our own, evaluate like it.
    let feats = tmp.path().join("feats");
    std::fs::create_dir_all(&feats).unwrap();
    let err = Command::new(env!("CARGO_BIN_EXE_fsp-e2e"))
        .args(["eval-robotcar", "--robotcar", images, "--models", models])
        .args([
            "--methods",
            &format!("features={}", feats.display()),
            "--rep-side",
            "64",
            "--match-side",
            "96",
        ])
        .args(["--out", tmp.path().join("rc3").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!err.status.success(), "missing feature files must fail");
    let msg = String::from_utf8_lossy(&err.stderr);
    assert!(msg.contains(".npz"), "the error names the missing file: {msg}");
    assert!(!tmp.path().join("rc3").join("report.json").exists(), "no partial report");
}

/// `eval-robotcar --crop none` on a folder of 96×64 frames: the whole frame, padded to a square;
/// pairs under the identity warp still repeat perfectly, the report records the framing, and the
/// exported images carry the black padding that `--crop square` never shows.
#[test]
fn whole_frames_are_padded_not_cropped() {
    let tmp = tempfile::tempdir().unwrap();
    let images = tmp.path().join("frames");
    std::fs::create_dir_all(&images).unwrap();
    for k in 0..3u32 {
        image::GrayImage::from_fn(96, 64, |x, y| image::Luma([(((x / 7 + y / 6 + k) % 2) * 170 + 40) as u8]))
            .save(images.join(format!("{k}.png")))
            .unwrap();
    }
    let camera = tmp.path().join("camera.json");
    std::fs::write(
        &camera,
        r#"{"model": "radial_poly", "coefficients": [40.0, 0.0, -2.0, 0.0], "principal_point": [47.5, 31.5],
            "aspect_ratio": 1.0, "size": [96, 64]}"#,
    )
    .unwrap();
    let bank = tmp.path().join("identity_bank.json");
    std::fs::write(&bank, r#"{"seed": 0, "warps": [{"rotation_deg": [0, 0, 0], "translation": [0, 0, 0]}]}"#)
        .unwrap();
    let run = |crop: &str| {
        let (out, pairs) = (tmp.path().join(format!("rc-{crop}")), tmp.path().join(format!("pairs-{crop}")));
        fsp(&[
            "eval-robotcar",
            "--images",
            images.to_str().unwrap(),
            "--camera",
            camera.to_str().unwrap(),
            "--test-bank",
            bank.to_str().unwrap(),
            "--methods",
            "harris",
            "--rep-side",
            "64",
            "--match-side",
            "64",
            "--crop",
            crop,
            "--export-pairs",
            pairs.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let index: Value = serde_json::from_slice(&std::fs::read(pairs.join("pairs.json")).unwrap()).unwrap();
        let first = index["pairs"][0]["image_a"].as_str().unwrap().to_string();
        (report(&out), image::open(pairs.join(first)).unwrap().to_luma8())
    };
    let (padded, img) = run("none");
    let (cropped, crop_img) = run("square");
    assert_eq!(padded["config"]["framing"], "pad", "{}", padded["config"]);
    assert_eq!(cropped["config"]["framing"], "crop");
    assert_eq!(value(&padded, "harris", "viewpoint", "repeatability", 4), 1.0);
    // 96×64 in a 96² square at 64²: rows 0..10 and 53..64 are padding
    let blank = |img: &image::GrayImage, y: u32| (0..64).all(|x| img.get_pixel(x, y)[0] == 0);
    assert!(blank(&img, 0) && blank(&img, 63) && !blank(&img, 32), "padding above and below the frame");
    assert!(!blank(&crop_img, 0) && !blank(&crop_img, 63), "the crop has no padding");
}

/// The paper's protocol on each real fisheye camera of the fixtures, read from the calibration file
/// its own tool wrote: WoodScape's JSON (radial polynomial), OpenCV's fisheye YAML and Kalibr's
/// camchain (Kannala–Brandt), OCamCalib's calib_results.txt and Basalt's Double Sphere JSON. The
/// 640×480 Double Sphere frame is smaller than the 512² M_c square, so it is measured at 480², said
/// in the report. One photograph per camera gives two pairs of each subset (`--pairs-per-image 2`,
/// two distinct warps), every per-pair value finite.
#[test]
fn eval_robotcar_runs_on_every_real_camera_with_its_original_calibration_file() {
    let cases = [
        ("woodscape/front.jpg", "woodscape/front.json", [1280, 966]),
        ("realfisheye/opencv-fisheye/front.png", "realfisheye/opencv-fisheye/front.yaml", [960, 640]),
        (
            "realfisheye/opencv-fisheye/front.png",
            "realfisheye/opencv-fisheye/front-camchain.yaml",
            [960, 640],
        ),
        ("realfisheye/ocamcalib/img0.jpg", "realfisheye/ocamcalib/calib_results_0.txt", [1600, 1600]),
        ("realfisheye/double-sphere/sample.jpg", "realfisheye/double-sphere/calibration.json", [640, 480]),
    ];
    let tmp = tempfile::tempdir().unwrap();
    for (i, (image, calib, size)) in cases.iter().enumerate() {
        let (Some(image), Some(calib)) =
            (test_support::require_fixture(image), test_support::require_fixture(calib))
        else {
            continue;
        };
        let folder = tmp.path().join(format!("camera-{i}"));
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::copy(&image, folder.join(image.file_name().unwrap())).unwrap();
        let out = tmp.path().join(format!("report-{i}"));
        let o = fsp(&[
            "eval-robotcar",
            "--images",
            folder.to_str().unwrap(),
            "--camera",
            calib.to_str().unwrap(),
            "--methods",
            "harris,fast",
            "--count",
            "1",
            "--pairs-per-image",
            "2",
            "--figures",
            "0",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        let r = report(&out);
        assert_eq!(r["config"]["pairs_per_image"], 2);
        let viewpoint: Vec<&Value> = r["per_pair"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["subset"] == "viewpoint" && p["metric"] == "repeatability" && p["nms"] == 4)
            .collect();
        assert_eq!(viewpoint.len(), 4, "2 methods × 2 warps of the one photograph: {viewpoint:?}");
        assert!(viewpoint.iter().all(|p| p["value"].as_f64().is_some_and(f64::is_finite)), "{viewpoint:?}");
        let warps: std::collections::BTreeSet<&str> =
            viewpoint.iter().map(|p| p["pair"].as_str().unwrap()).collect();
        assert_eq!(warps.len(), 2, "two distinct pairs: {warps:?}");
        let cam = &r["config"]["camera"];
        assert_eq!(cam["size"], serde_json::json!(size), "{}: {cam}", calib.display());
        let rep = value(&r, "harris", "viewpoint", "repeatability", 4);
        assert!(rep > 0.2 && rep <= 1.0, "{}: harris repeatability {rep}", calib.display());
        let reduced = &r["config"]["sides_reduced"];
        if size[1] < 512 {
            assert_eq!(r["config"]["M_c"]["size"], serde_json::json!([480, 480]), "{}", calib.display());
            let md = std::fs::read_to_string(out.join("report.md")).unwrap();
            assert!(
                md.contains("480²") && reduced["frame_square"] == 480,
                "{md}\n{reduced}\n{}",
                String::from_utf8_lossy(&o.stdout)
            );
        } else {
            assert!(reduced.is_null(), "{reduced}");
        }
    }
}

/// A newcomer's own folder, benchmarked with the shipped FisheyeSuperPoint by name: the report opens
/// with the folder's name, the images used and a warning on the copied frame, cautions at n = 4,
/// and names the data, not the benchmark, in pairs.csv.
#[test]
fn a_users_folder_with_a_copied_frame_and_the_shipped_network_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let images = tmp.path().join("garage-fisheye");
    std::fs::create_dir_all(&images).unwrap();
    for k in [0, 1, 2, 4u32] {
        image::GrayImage::from_fn(96, 64, |x, y| {
            image::Luma([(((x / (5 + k) + y / 6) % 2) * 170 + 40) as u8])
        })
        .save(images.join(format!("{k:03}.png")))
        .unwrap();
    }
    std::fs::copy(images.join("000.png"), images.join("003.png")).unwrap();
    let camera = tmp.path().join("camera.json");
    std::fs::write(
        &camera,
        r#"{"model": "radial_poly", "coefficients": [40.0, 0.0, -2.0, 0.0], "principal_point": [47.5, 31.5],
            "aspect_ratio": 1.0, "size": [96, 64]}"#,
    )
    .unwrap();
    let out = tmp.path().join("rc");
    let (images_arg, camera_arg, out_arg) =
        (images.to_str().unwrap(), camera.to_str().unwrap(), out.to_str().unwrap());
    fsp(&[
        "eval-robotcar",
        "--images",
        images_arg,
        "--camera",
        camera_arg,
        "--methods",
        "fisheye-superpoint,sift",
        "--compare",
        "fisheye-superpoint:sift",
        "--count",
        "4",
        "--rep-side",
        "64",
        "--match-side",
        "64",
        "--figures",
        "1",
        "--device",
        "cpu",
        "--quiet",
        "--out",
        out_arg,
    ]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.starts_with("# eval-robotcar — garage-fisheye\n\n**What was measured.**"), "{md}");
    assert!(md.contains("synthetic copy") && md.contains("Konrad et al."), "{md}");
    // --count 4 of 5 images, evenly: 000 to 003 — and 003 is a copy of 000
    assert!(md.contains("Images used: 4 of the 5 in `garage-fisheye`"), "{md}");
    assert!(md.contains("`000.png`, `001.png`, `002.png`, `003.png`."), "{md}");
    assert!(md.contains("**Warning — duplicate images.**") && md.contains("000.png = 003.png"), "{md}");
    assert!(md.contains("**Caution:** n = 4 < 30: intervals are unreliable"), "{md}");
    assert!(
        md.contains("| garage-fisheye | viewpoint | M_c | 8 |") && md.contains("n = 4 < 30: unreliable"),
        "{md}"
    );
    assert!(md.contains("fisheye-superpoint = the shipped FisheyeSuperPoint"), "{md}");
    assert!(!md.contains("/../"), "paths are printed canonical: {md}");
    let r = report(&out);
    let net = &r["config"]["networks"]["fisheye-superpoint"];
    let weights = net["weights"].as_str().unwrap();
    assert!(weights.ends_with("data/fisheye-superpoint/fisheye-superpoint.safetensors"), "{net}");
    assert!(!weights.contains(".."), "{net}");
    assert_eq!(r["data_used"]["name"], "garage-fisheye");
    assert_eq!(r["data_used"]["images"].as_array().unwrap().len(), 4);
    assert!(r["data_used"]["warning"].as_str().unwrap().contains("000.png = 003.png"), "{}", r["data_used"]);
    assert!(results(&r).iter().all(|x| x["dataset"] == "robotcar"), "report.json keeps its dataset key");
    let csv = std::fs::read_to_string(out.join("pairs.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.split(',').nth(1) == Some("garage-fisheye")), "{csv}");
}
