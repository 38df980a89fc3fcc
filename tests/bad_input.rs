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
