//! Bad input through the binary (issue classes of `docs/reliability.md`): one clear error naming the
//! file and the problem, a non-zero exit, no panic and no output written.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn fsp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn jpeg(path: &Path) -> Vec<u8> {
    let img = image::GrayImage::from_fn(96, 64, |x, y| image::Luma([((x * 7 + y * 13) % 251) as u8]));
    img.save(path).unwrap();
    std::fs::read(path).unwrap()
}

#[test]
fn a_truncated_jpeg_is_refused_by_detect_with_its_name_and_nothing_written() {
    let d = tempfile::tempdir().unwrap();
    let full = d.path().join("full.jpg");
    let bytes = jpeg(&full);
    let cut = d.path().join("cut.jpg");
    std::fs::write(&cut, &bytes[..bytes.len() / 50]).unwrap();
    let out = d.path().join("out");
    let weights = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/magicpoint/magicpoint.safetensors");
    let o = fsp(&[
        "detect",
        "--weights",
        weights,
        "--image",
        cut.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert!(!o.status.success(), "a truncated JPEG was accepted: {e}");
    assert!(e.contains("cut.jpg") && e.contains("truncated JPEG"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!d.path().join("out.json").exists() && !d.path().join("out.npz").exists());
    // the complete file goes through
    let o = fsp(&[
        "detect",
        "--weights",
        weights,
        "--image",
        full.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.path().join("out.json").exists());
}

#[test]
fn images_sharing_a_name_are_refused_before_any_label_is_written() {
    let d = tempfile::tempdir().unwrap();
    let images = d.path().join("images");
    std::fs::create_dir(&images).unwrap();
    jpeg(&images.join("x.jpg"));
    image::GrayImage::from_pixel(96, 64, image::Luma([90])).save(images.join("x.png")).unwrap();
    let labels = d.path().join("labels");
    let weights = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/magicpoint/magicpoint.safetensors");
    let o = fsp(&[
        "adapt",
        "--weights",
        weights,
        "--images",
        images.to_str().unwrap(),
        "--mode",
        "homographic",
        "--num",
        "2",
        "--size",
        "64",
        "--out",
        labels.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(e.contains("x.jpg") && e.contains("x.png") && e.contains("share the name"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!labels.join("x.npz").exists());
}

#[test]
fn detect_checks_every_output_before_writing_any() {
    let d = tempfile::tempdir().unwrap();
    let img = d.path().join("a.jpg");
    jpeg(&img);
    // x.json is a folder: the command must fail before x.npz is written
    std::fs::create_dir(d.path().join("x.json")).unwrap();
    let weights = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/magicpoint/magicpoint.safetensors");
    let out = d.path().join("x");
    let o = fsp(&[
        "detect",
        "--weights",
        weights,
        "--image",
        img.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert!(!o.status.success() && e.contains("x.json") && e.contains("is a folder"), "{e}");
    assert!(!d.path().join("x.npz").exists(), "x.npz written before the failing x.json");
}

#[test]
fn a_single_stage_without_its_inputs_is_refused_before_the_run_directory_is_made() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let missing = d.path().join("nowhere.safetensors");
    let no_labels = d.path().join("no-labels");
    let cases: [(Vec<&str>, &str); 4] = [
        (vec!["--stage", "superpoint"], "--labels"),
        (vec!["--stage", "superpoint", "--labels", no_labels.to_str().unwrap()], "no-labels"),
        (vec!["--stage", "adapt", "--weights", missing.to_str().unwrap()], "nowhere.safetensors"),
        (vec!["--magicpoint", missing.to_str().unwrap()], "nowhere.safetensors"),
    ];
    for (extra, want) in cases {
        let mut args =
            vec!["train", "--mode", "homographic", "--preset", "demo", "--out", out.to_str().unwrap()];
        args.extend(extra.iter().copied());
        let o = fsp(&args);
        let e = stderr(&o);
        assert!(!o.status.success(), "{extra:?} was accepted: {e}");
        assert!(e.contains(want) && !e.contains("panicked"), "{extra:?}: {e}");
        assert!(!out.exists(), "{extra:?}: the run directory was made before the check");
    }
}

/// `fsp args` must fail with an error line holding `want`: exit code 1 (an error) or 2 (a refused
/// command line), never an abort or a panic.
fn refused(args: &[&str], want: &str) {
    let o = fsp(args);
    let e = stderr(&o);
    assert!(matches!(o.status.code(), Some(1 | 2)), "{args:?} exited {:?}: {e}", o.status.code());
    assert!(e.contains(want) && !e.contains("panicked") && !e.contains("memory allocation"), "{args:?}: {e}");
}

#[test]
fn limits_degenerate_models_bad_numbers_and_empty_work_are_refused_through_the_binary() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    common::write_frame_camera(d.path());
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("cam.json")).unwrap()).unwrap();
    // class 3: sizes and counts beyond the documented limits, before anything is allocated
    refused(&["make-luts", "--camera", &p("cam.json"), "--size", "100000", "--out", &p("l")], "16 to");
    refused(&["make-luts", "--camera", &p("cam.json"), "--train", "100000000", "--out", &p("l")], "limit");
    let mut huge = good.clone();
    let text = huge.to_string().replace("1280", "4294967295").replace("966", "4294967295");
    huge = serde_json::from_str(&text).unwrap();
    std::fs::write(p("huge.json"), huge.to_string()).unwrap();
    refused(&["camera-info", "--camera", &p("huge.json")], "huge.json");
    // class 4: a degenerate model is refused at load, naming the file
    let text = good.to_string().replacen("330", "1e300", 1);
    std::fs::write(p("degenerate.json"), text).unwrap();
    refused(&["camera-info", "--camera", &p("degenerate.json")], "degenerate.json");
    // class 5: NaN, infinite and negative numbers
    refused(&["eval-robotcar", "--eps", "NaN", "--out", &p("e")], "--eps");
    refused(&["eval-robotcar", "--eps=-1", "--out", &p("e")], "--eps");
    refused(&["detect", "--image", "a.png", "--out", &p("o"), "--threshold", "inf"], "--threshold");
    // class 6: empty work
    refused(&["shapes", "--count", "0", "--out", &p("s")], "at least 1");
    refused(&["bench-hpatches", "--max-sequences", "0", "--out", &p("h")], "nothing to do");
    for out in ["l", "e", "o", "s", "h"] {
        assert!(!d.path().join(out).exists(), "{out} was written by a refused command");
    }
}

#[test]
fn labels_made_at_another_size_are_refused_by_train_with_both_sizes_named() {
    let d = tempfile::tempdir().unwrap();
    let (images, labels) = (d.path().join("images"), d.path().join("labels"));
    std::fs::create_dir(&images).unwrap();
    std::fs::create_dir(&labels).unwrap();
    for k in 0..4u32 {
        let img =
            image::GrayImage::from_fn(300, 300, |x, y| image::Luma([((x * (3 + k) + y * 7) % 251) as u8]));
        img.save(images.join(format!("{k}.png"))).unwrap();
        let det = keypoints::Detections { points: vec![[10.0, 12.0]], scores: vec![0.9], descriptors: None };
        keypoints::feature_file::write_labels(&labels.join(format!("{k}.npz")), &det, [128, 128]).unwrap();
    }
    let out = d.path().join("run");
    let o = fsp(&[
        "train",
        "--stage",
        "superpoint",
        "--mode",
        "homographic",
        "--preset",
        "demo",
        "--images",
        images.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("128") && e.contains("256") && e.contains(".npz") && !e.contains("panicked"), "{e}");
    assert!(!out.join("superpoint").join("superpoint.safetensors").exists());
}

/// The run folder of `train --resume` must be a run: a path that does not exist, an empty folder,
/// a folder of other files and a benchmark report are refused, naming what was found, and nothing
/// is written into them.
#[test]
fn train_resume_refuses_a_folder_that_is_not_a_run() {
    let d = tempfile::tempdir().unwrap();
    let missing = d.path().join("missing");
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let other = d.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "not a run").unwrap();
    let report = d.path().join("report");
    std::fs::create_dir(&report).unwrap();
    std::fs::write(report.join("report.json"), "{}").unwrap();
    std::fs::write(report.join("report.md"), "# report\n").unwrap();
    let listing = |p: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(p)
            .map(|r| r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect())
            .unwrap_or_default();
        v.sort();
        v
    };
    let cases = [
        (&missing, "does not exist"),
        (&empty, "is empty"),
        (&other, "notes.txt"),
        (&report, "benchmark report"),
    ];
    for (run, want) in cases {
        let before = listing(run);
        let o = fsp(&[
            "train",
            "--mode",
            "homographic",
            "--preset",
            "demo",
            "--resume",
            "--quiet",
            "--out",
            run.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert!(!o.status.success(), "{}: --resume was accepted: {e}", run.display());
        assert!(
            e.contains(want) && e.contains("--resume") && !e.contains("panicked"),
            "{}: {e}",
            run.display()
        );
        assert_eq!(listing(run), before, "{}: written into by a refused --resume", run.display());
    }
    assert!(!missing.exists(), "the missing run folder was made");
}

/// A camera file `camera-info` reads.
fn camera(d: &Path) -> String {
    common::write_frame_camera(d);
    d.join("cam.json").to_str().unwrap().to_string()
}

#[test]
fn output_to_a_closed_pipe_or_a_full_disk_ends_without_a_panic() {
    let d = tempfile::tempdir().unwrap();
    let cam = camera(d.path());
    let bin = env!("CARGO_BIN_EXE_fsp-e2e");
    // a pipe whose reader is gone before the command writes: status 141, nothing on stderr
    for args in [&["camera-info", "--camera", cam.as_str()][..], &["completions", "zsh"], &["--help"]] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(bin).args(args).stdout(writer).output().unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(141), "{args:?} to a closed pipe: {e}");
        assert!(!e.contains("panicked"), "{args:?}: {e}");
    }
    // a full disk: one error line, status 1
    for args in [&["camera-info", "--camera", cam.as_str()][..], &["completions", "zsh"], &["--help"]] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(bin).args(args).stdout(full).output().unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?} to a full disk: {e}");
        assert!(!e.contains("panicked") && e.trim().lines().count() == 1, "{args:?}: {e}");
        assert!(e.contains("standard output"), "{args:?}: {e}");
    }
    // help and version still exit 0, a refused command line 2
    let o = fsp(&["--version"]);
    assert!(o.status.success() && !o.stdout.is_empty());
    let o = fsp(&["camera-info", "--help"]);
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("--camera"));
    assert_eq!(fsp(&["camera-info", "--no-such-flag"]).status.code(), Some(2));
    assert_eq!(fsp(&[]).status.code(), Some(2));
}

#[test]
fn a_folder_with_an_undecodable_image_sorted_last_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let frames = d.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    for (k, name) in ["a.png", "b.png"].iter().enumerate() {
        let img = image::GrayImage::from_fn(96, 64, |x, y| {
            image::Luma([((x * (7 + k as u32) + y * 13) % 251) as u8])
        });
        img.save(frames.join(name)).unwrap();
    }
    let good = std::fs::read(frames.join("a.png")).unwrap();
    std::fs::write(frames.join("z.png"), &good[..good.len() / 2]).unwrap();
    let weights = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/magicpoint/magicpoint.safetensors");
    let shipped =
        concat!(env!("CARGO_MANIFEST_DIR"), "/../data/fisheye-superpoint/fisheye-superpoint.safetensors");
    let frames = frames.to_str().unwrap();
    let out = d.path().join("det");
    let viz = d.path().join("viz");
    let o = fsp(&[
        "detect",
        "--weights",
        weights,
        "--image",
        frames,
        "--out",
        out.to_str().unwrap(),
        "--viz",
        viz.to_str().unwrap(),
        "--quiet",
    ]);
    let e = stderr(&o);
    assert!(!o.status.success() && e.contains("z.png") && !e.contains("panicked"), "{e}");
    assert!(!out.exists() && !viz.exists(), "detect left an output folder behind");
    let m = d.path().join("m");
    let o = fsp(&["match", "--weights", shipped, "--image", frames, "--out", m.to_str().unwrap(), "--quiet"]);
    let e = stderr(&o);
    assert!(!o.status.success() && e.contains("z.png") && !e.contains("panicked"), "{e}");
    assert!(!m.exists(), "match left its output folder behind");
}

// ---- issue T, second sweep: silent empty results, late failures, closed descriptors, unclear messages

/// A textured grey image (`k` varies the texture).
fn textured(w: u32, h: u32, k: u32) -> image::GrayImage {
    image::GrayImage::from_fn(w, h, |x, y| {
        let v = ((x / 6 + y / 6 + k) % 2) * 150 + (x * (7 + k) + y * 13) % 60;
        image::Luma([v as u8])
    })
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn a_mask_that_allows_nothing_is_refused_and_a_16_bit_mask_is_read_at_its_depth() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    textured(96, 64, 0).save(p("a.png")).unwrap();
    image::GrayImage::new(96, 64).save(p("zeros.png")).unwrap();
    refused(
        &["detect", "--image", &p("a.png"), "--mask", &p("zeros.png"), "--out", &p("z")],
        "zeros.png allows no pixel",
    );
    assert!(!d.path().join("z.json").exists());
    // 0/1 in 16 bits, the right half allowed: nonzero allows, at the file's own depth
    let m16 = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(96, 64, |x, _| {
        image::Luma([(x >= 48) as u16])
    });
    image::DynamicImage::ImageLuma16(m16).save(p("m16.png")).unwrap();
    let o = fsp(&["detect", "--image", &p("a.png"), "--mask", &p("m16.png"), "--out", &p("m"), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let points = json(&d.path().join("m.json"))["keypoints"].as_array().unwrap().clone();
    assert!(!points.is_empty(), "a 16-bit 0/1 mask was read as all zero");
    assert!(points.iter().all(|q| q[0].as_f64().unwrap() >= 47.5), "a point on the masked half: {points:?}");
}

#[test]
fn numbers_the_metrics_cannot_use_are_refused_with_the_flag_named() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    textured(96, 64, 0).save(p("a.png")).unwrap();
    textured(96, 64, 1).save(p("b.png")).unwrap();
    let (a, b) = (p("a.png"), p("b.png"));
    for (flag, value) in [("--top-k", "0"), ("--nms", "0"), ("--threshold", "1"), ("--batch", "0")] {
        refused(&["detect", "--image", &a, "--out", &p("o"), flag, value], flag);
    }
    refused(&["match", "--image", &a, "--image", &b, "--out", &p("o"), "--ratio", "0"], "--ratio");
    refused(&["match", "--image", &a, "--image", &b, "--out", &p("o"), "--ratio", "1.5"], "--ratio");
    // a border that leaves no pixel of the image the network sees: refused naming the image
    refused(&["detect", "--image", &a, "--out", &p("o"), "--border", "100000"], "a.png");
    refused(&["bench-hpatches", "--out", &p("h"), "--jobs", "0"], "--jobs");
    refused(
        &["bench-hpatches", "--out", &p("h"), "--border", "500", "--methods", "harris"],
        "border of 500 px",
    );
    common::write_frame_camera(d.path());
    refused(
        &["make-luts", "--camera", &p("cam.json"), "--out", &p("l"), "--max-rotation-deg", "1e300"],
        "--max-rotation-deg",
    );
    for out in ["o.json", "o", "h", "l"] {
        assert!(!d.path().join(out).exists(), "{out} was written by a refused command");
    }
}

#[test]
fn a_black_frame_yields_no_keypoint_and_a_match_of_two_black_frames_is_unsupported() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    image::GrayImage::new(128, 96).save(p("black.png")).unwrap();
    image::GrayImage::new(128, 96).save(p("black2.png")).unwrap();
    let o = fsp(&["detect", "--image", &p("black.png"), "--out", &p("b"), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        json(&d.path().join("b.json"))["keypoints"].as_array().unwrap().len(),
        0,
        "keypoints on black"
    );
    let args = ["match", "--image", &p("black.png"), "--image", &p("black2.png"), "--out", &p("m")];
    let o = fsp(&[&args[..], &["--verify", "homography", "--quiet"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let m = json(&d.path().join("m.json"));
    assert_eq!(m["inliers"].as_u64(), Some(0), "{m}");
    assert_eq!(m["verdict"]["supported"], false, "{}", m["verdict"]);
    // and a required verdict fails the run
    let o = fsp(&[&args[..], &["--verify", "homography", "--min-inliers", "15", "--quiet"]].concat());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
}

#[test]
fn frames_whose_square_leaves_no_pixel_to_measure_are_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let images = d.path().join("thin");
    std::fs::create_dir(&images).unwrap();
    for k in 0..2 {
        textured(1, 2000, k).save(images.join(format!("{k}.png"))).unwrap();
    }
    let cam = fisheye_camera::FisheyeCamera::new(&[330.0, -25.0, 40.0, -6.5], [0.0, 999.5], 1.0, [1, 2000])
        .unwrap();
    fisheye_camera::io::write_camera_json(&d.path().join("thin.json"), &cam, &serde_json::Map::new())
        .unwrap();
    let args = ["eval-robotcar", "--images", images.to_str().unwrap(), "--camera", &p("thin.json")];
    let rest = ["--methods", "harris", "--count", "2", "--quiet", "--out", &p("r")];
    refused(&[&args[..], &["--crop", "none"], &rest[..]].concat(), "1×2000 frames, padded to 2000×2000");
    refused(&[&args[..], &rest[..]].concat(), "frames, centre-cropped (--crop square) to a 1×1 square");
    assert!(!d.path().join("r").exists(), "a report of nothing was written");
    // adaptation at a size the frames' square cannot reach names the image and the crop
    let weights = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/magicpoint/magicpoint.safetensors");
    let adapt =
        ["adapt", "--weights", weights, "--images", images.to_str().unwrap(), "--mode", "homographic"];
    refused(
        &[&adapt[..], &["--num", "2", "--size", "64", "--out", &p("labels")]].concat(),
        "0.png is 1×2000, centre-cropped (--crop square) to a 1×1 square",
    );
    assert!(!d.path().join("labels").exists());
}

/// An HPatches-layout folder of one viewpoint sequence of 160×120 images (image `small` replaced
/// by an 8×8 one when given), identity homographies.
fn hpatches(root: &Path, small: Option<usize>) -> String {
    let seq = root.join("v_test");
    std::fs::create_dir_all(&seq).unwrap();
    for n in 1..=6usize {
        let (w, h) = if small == Some(n) { (8, 8) } else { (160, 120) };
        image::DynamicImage::ImageLuma8(textured(w, h, n as u32))
            .to_rgb8()
            .save(seq.join(format!("{n}.ppm")))
            .unwrap();
        if n > 1 {
            datasets::hpatches::write_homography(
                &seq.join(format!("H_1_{n}")),
                &nalgebra::Matrix3::identity(),
            )
            .unwrap();
        }
    }
    root.to_str().unwrap().to_string()
}

/// `features=DIR` files for the six images of [`hpatches`] at 160×120, each from `file(n)`.
fn features(dir: &Path, file: impl Fn(usize) -> Vec<(&'static str, keypoints::npz::NpyArray)>) -> String {
    std::fs::create_dir_all(dir).unwrap();
    for n in 1..=6 {
        keypoints::npz::write_npz(&dir.join(format!("v_test_{n}_160x120.npz")), &file(n), false).unwrap();
    }
    format!("features={}", dir.display())
}

fn arrays(
    points: usize,
    scores: Vec<f32>,
    dim: Option<usize>,
) -> Vec<(&'static str, keypoints::npz::NpyArray)> {
    use keypoints::npz::{NpyArray, NpyData};
    let kp: Vec<f32> =
        (0..points).flat_map(|i| [20.0 + (i % 10) as f32 * 12.0, 20.0 + (i / 10) as f32 * 9.0]).collect();
    let mut v = vec![
        ("keypoints", NpyArray::new(vec![points, 2], NpyData::F32(kp)).unwrap()),
        ("scores", NpyArray::new(vec![points], NpyData::F32(scores)).unwrap()),
    ];
    if let Some(dim) = dim {
        let data = (0..points * dim).map(|i| (i % 7) as f32).collect();
        v.push(("descriptors", NpyArray::new(vec![points, dim], NpyData::F32(data)).unwrap()));
    }
    v
}

#[test]
fn imported_features_that_cannot_be_measured_are_refused_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let root = hpatches(&d.path().join("hp"), None);
    let out = d.path().join("report");
    let bench = |methods: &str| {
        let sizes = ["--rep-size", "160x120", "--hc-size", "160x120", "--figures", "0", "--quiet"];
        let args =
            ["bench-hpatches", "--hpatches", &root, "--methods", methods, "--out", out.to_str().unwrap()];
        fsp(&[&args[..], &sizes[..]].concat())
    };
    let check = |methods: String, want: &str| {
        let o = bench(&format!("harris,{methods}"));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{methods}: {e}");
        assert!(e.contains(want) && !e.contains("panicked"), "{methods}: {e}");
        assert!(!out.exists(), "{methods}: a report was written");
    };
    // zero-width descriptors, an infinite score: the file is named
    check(
        features(&d.path().join("n0"), |_| arrays(40, vec![0.5; 40], Some(0))),
        "v_test_1_160x120.npz: array 'descriptors'",
    );
    check(
        features(&d.path().join("inf"), |n| {
            let mut s = vec![0.5; 40];
            if n == 4 {
                s[7] = f32::INFINITY;
            }
            arrays(40, s, Some(8))
        }),
        "v_test_4_160x120.npz: array 'scores': score 7 is inf",
    );
    // no keypoint in any file: nothing to measure
    check(features(&d.path().join("empty"), |_| arrays(0, vec![], Some(8))), "none of the 6 feature files");
    // descriptors in some files only
    check(
        features(&d.path().join("mixed"), |n| arrays(40, vec![0.5; 40], (n != 3).then_some(8))),
        "has none",
    );
    // a file given as the folder
    check(format!("features={}", d.path().join("hp/v_test/H_1_2").display()), "this is a file");
    // one image without keypoints is legitimate
    let one_empty = features(&d.path().join("one-empty"), |n| {
        if n == 2 {
            arrays(0, vec![], Some(8))
        } else {
            arrays(40, vec![0.5; 40], Some(8))
        }
    });
    let o = bench(&format!("harris,{one_empty}"));
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn comparisons_that_cannot_be_made_and_images_too_small_for_the_protocol_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let root = hpatches(&d.path().join("hp"), None);
    let out = d.path().join("report");
    let args =
        ["bench-hpatches", "--hpatches", &root, "--figures", "0", "--quiet", "--out", out.to_str().unwrap()];
    refused(
        &[&args[..], &["--methods", "harris,fast", "--compare", "harris:harris"]].concat(),
        "compared with itself",
    );
    refused(
        &[&args[..], &["--methods", "harris,fast", "--compare", "harris:sift"]].concat(),
        "no method named sift",
    );
    // one 8×8 image in the folder: named, with the smallest size the protocol can use
    let small = hpatches(&d.path().join("hp8"), Some(4));
    let args8 = [
        "bench-hpatches",
        "--hpatches",
        &small,
        "--methods",
        "harris",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    refused(&args8, "4.ppm is 8×8");
    refused(&args8, "at least 80×60");
    assert!(!out.exists());
}

#[test]
fn homography_files_say_what_is_wrong_with_them() {
    let d = tempfile::tempdir().unwrap();
    let root = hpatches(&d.path().join("hp"), None);
    let h = d.path().join("hp/v_test/H_1_3");
    let out = d.path().join("report");
    let args = [
        "bench-hpatches",
        "--hpatches",
        &root,
        "--methods",
        "harris",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    std::fs::write(&h, "one two\n").unwrap();
    refused(&args, "(`one`) is not a number");
    // a translation of 10 000 px is a homography, but the pair shares no view
    std::fs::write(&h, "1 0 10000\n0 1 0\n0 0 1\n").unwrap();
    let o = fsp(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("share no view") && e.contains("H_1_3") && !e.contains("singular"), "{e}");
}

#[test]
fn a_warp_bank_rotation_beyond_half_a_turn_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    common::write_frame_camera(d.path());
    textured(1280, 966, 0).save(p("frame.png")).unwrap();
    std::fs::write(
        p("bank.json"),
        r#"{"seed": 1, "warps": [{"rotation_deg": [0, 1e300, 0], "translation": [0.1, 0, 0]}]}"#,
    )
    .unwrap();
    let args = ["warp-image", "--camera", &p("cam.json"), "--bank", &p("bank.json"), "--index", "0"];
    refused(&[&args[..], &["--image", &p("frame.png"), "--out", &p("w.png")]].concat(), "warps[0]");
    refused(
        &[&args[..], &["--image", &p("frame.png"), "--out", &p("w.png")]].concat(),
        "outside [-180°, 180°]",
    );
    assert!(!d.path().join("w.png").exists());
}

#[cfg(unix)]
#[test]
fn a_broken_or_looping_link_in_an_image_folder_is_an_error_naming_it() {
    let d = tempfile::tempdir().unwrap();
    for (k, link) in [(0, "nowhere.png"), (1, "loop.png")] {
        let frames = d.path().join(format!("frames{k}"));
        std::fs::create_dir(&frames).unwrap();
        textured(96, 64, 0).save(frames.join("a.png")).unwrap();
        textured(96, 64, 1).save(frames.join("b.png")).unwrap();
        let name = if k == 0 { "c.png" } else { "loop.png" };
        std::os::unix::fs::symlink(link, frames.join(name)).unwrap();
        let out = d.path().join(format!("out{k}"));
        let o =
            fsp(&["detect", "--image", frames.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(e.contains(name) && e.contains("symbolic link"), "{e}");
        assert!(!out.exists(), "outputs written despite the broken link");
    }
}

#[cfg(unix)]
#[test]
fn a_standard_output_closed_by_the_shell_is_an_error_not_a_silent_success() {
    let d = tempfile::tempdir().unwrap();
    let cam = camera(d.path());
    let bin = env!("CARGO_BIN_EXE_fsp-e2e");
    for args in ["completions bash", "--help", &format!("camera-info --camera {cam}")] {
        let o =
            Command::new("sh").arg("-c").arg(format!("exec \"$0\" {args} >&-")).arg(bin).output().unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args} with stdout closed: {e}");
        assert!(e.contains("standard output") && e.trim().lines().count() == 1, "{args}: {e}");
    }
    // > /dev/null is an ordinary, successful destination
    let null = std::fs::OpenOptions::new().write(true).open("/dev/null").unwrap();
    let o = Command::new(bin).args(["completions", "bash"]).stdout(null).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn messages_name_the_file_the_field_and_what_was_expected() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    // a principal point far outside: blamed on `principal_point`, not on `coefficients`
    common::write_frame_camera(d.path());
    let mut cam = json(&d.path().join("cam.json"));
    cam["principal_point"] = serde_json::json!([640.0, -5000.0]);
    std::fs::write(p("pp.json"), cam.to_string()).unwrap();
    let o = fsp(&["camera-info", "--camera", &p("pp.json")]);
    let e = stderr(&o);
    assert!(
        e.contains("pp.json") && e.contains("field `principal_point`") && !e.contains("coefficients"),
        "{e}"
    );
    assert!(e.contains("expected x in"), "{e}");
    // WoodScape: the offsets that make the principal point
    let ws = serde_json::json!({"intrinsic": {"k1": 339.7, "k2": -32.0, "k3": 48.3, "k4": -7.2, "width": 1280,
        "height": 966, "aspect_ratio": 1.0, "cx_offset": 99999.0, "cy_offset": 2.0}});
    std::fs::write(p("ws.json"), ws.to_string()).unwrap();
    refused(&["camera-info", "--camera", &p("ws.json")], "`intrinsic.cx_offset`");
    // a file where a folder is needed, a folder where a file is: said so, not as a bare os error
    std::fs::write(p("file"), "").unwrap();
    textured(96, 64, 0).save(p("a.png")).unwrap();
    textured(96, 64, 1).save(p("b.png")).unwrap();
    for (args, want) in [
        (
            vec!["detect", "--image", &p("a.png"), "--image", &p("b.png"), "--out", &p("file/sub")],
            "file is a file, not a folder",
        ),
        (
            vec!["bench-hpatches", "--methods", "harris", "--out", &p("file"), "--max-sequences", "1"],
            "file is a file, not a folder",
        ),
        (vec!["make-mask", "--image", &p("a.png"), "--out", d.path().to_str().unwrap()], "is a folder"),
        (
            vec!["detect", "--image", &p("a.png"), "--out", &format!("{}/", d.path().display())],
            "names a folder",
        ),
        (
            vec!["bench-hpatches", "--methods", &format!("features={}", p("a.png")), "--out", &p("r")],
            "a.png: this is a file",
        ),
    ] {
        let o = fsp(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains(want) && !e.contains("os error"), "{args:?}: {e}");
    }
    assert!(!d.path().join(".json").exists(), "detect wrote .json beside the folder");
    // a mask of another size than one of the images: the image is named, before anything is written
    let frames = d.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    textured(96, 64, 0).save(frames.join("a.png")).unwrap();
    textured(48, 32, 1).save(frames.join("z.png")).unwrap();
    image::GrayImage::from_pixel(96, 64, image::Luma([255])).save(p("mask.png")).unwrap();
    let out = d.path().join("det");
    let args = [
        "detect",
        "--image",
        frames.to_str().unwrap(),
        "--mask",
        &p("mask.png"),
        "--out",
        out.to_str().unwrap(),
    ];
    refused(&args, "z.png is 48×32");
    assert!(!out.exists());
}
