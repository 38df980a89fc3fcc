//! `export-onnx` through the binary: the exported FisheyeSuperPoint computes, in onnxruntime, what
//! the project's own fp32 forward computes (`detect --dense`) on the real fixture photographs, at a
//! fixed size and with symbolic sizes; bad input fails naming the file and the problem, leaving
//! no file.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The largest absolute difference allowed between onnxruntime's outputs and the forward's.
const TOLERANCE: f64 = 1e-4;

fn fsp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fsp-e2e")).args(args).output().expect("running fsp")
}

fn text(out: &Output) -> String {
    format!("{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
}

fn ok(out: Output, what: &str) -> Output {
    assert!(out.status.success(), "{what} failed:\n{}", text(&out));
    out
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The real fixture photographs: `(name, file)`, or `None` when one is missing (the skip is reported).
fn fixtures() -> Option<Vec<(&'static str, PathBuf)>> {
    [
        ("opencv-fisheye", "realfisheye/opencv-fisheye/front.png"),
        ("double-sphere", "realfisheye/double-sphere/sample.jpg"),
        ("ocamcalib", "realfisheye/ocamcalib/img0.jpg"),
        ("woodscape", "woodscape/front.jpg"),
    ]
    .into_iter()
    .map(|(name, rel)| Some((name, test_support::require_fixture(rel)?)))
    .collect()
}

/// Each photograph as the 8-bit grey image `detect` would compute, area-resized to its size in
/// `sizes` (`None`: its own size), written as `DIR/NAME.png` — a lossless input both sides read
/// exactly.
fn grey_inputs(dir: &Path, photos: &[(&str, PathBuf)], sizes: &[Option<[u32; 2]>]) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    photos
        .iter()
        .zip(sizes)
        .map(|((name, path), size)| {
            let img = datasets::image_file::open(path).unwrap();
            let grey = warp_lut::preprocess::grey_f32(&img);
            let grey = match size {
                Some(s) => warp_lut::preprocess::resize_area(&grey, *s).unwrap(),
                None => grey,
            };
            let out = dir.join(format!("{name}.png"));
            warp_lut::preprocess::round_to_u8(&grey).save(&out).unwrap();
            out
        })
        .collect()
}

/// Export with `shape_args`, compute the references with `detect --dense` in fp32 on the CPU, and
/// compare in onnxruntime; returns the check's report (`docs/bench/onnx_check.py --json`).
fn export_and_check(py: &Path, dir: &Path, shape_args: &[&str], images: &[PathBuf]) -> Value {
    let model = dir.join("model.onnx");
    let out = ok(fsp(&[&["export-onnx", "--out", s(&model)][..], shape_args].concat()), "export-onnx");
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("SuperPoint (rpautrat layout)") && summary.contains("opset 17"), "{summary}");
    let refs = dir.join("reference");
    let mut detect = vec!["detect", "--dense", "--precision", "fp32", "--device", "cpu", "--quiet"];
    for i in images {
        detect.extend(["--image", s(i)]);
    }
    detect.extend(["--out", s(&refs)]);
    ok(fsp(&detect), "detect --dense");
    let report = dir.join("check.json");
    let script = repo().join("docs/bench/onnx_check.py");
    let mut check = Command::new(py);
    check.arg(&script).arg(&model).args(["--tolerance", &TOLERANCE.to_string(), "--json", s(&report)]);
    for i in images {
        let stem = i.file_stem().unwrap().to_str().unwrap();
        check.args(["--image", s(i), "--reference", s(&refs.join(format!("{stem}.npz")))]);
    }
    let out = check.output().expect("running onnx_check.py");
    eprintln!("{}", text(&out));
    assert!(out.status.success(), "onnxruntime differs from the forward:\n{}", text(&out));
    serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap()
}

#[test]
fn exported_fisheye_superpoint_matches_the_forward_in_onnxruntime() {
    let Some(py) = test_support::require_python(&["onnxruntime", "onnx", "numpy", "PIL"]) else { return };
    let Some(photos) = fixtures() else { return };
    let tmp = tempfile::tempdir().unwrap();
    // fixed 640×480: every photograph area-resized to it
    let fixed = tmp.path().join("fixed");
    let images = grey_inputs(&fixed.join("images"), &photos, &[Some([640, 480]); 4]);
    let r = export_and_check(&py, &fixed, &["--size", "640x480"], &images);
    // symbolic N, H, W: other sizes, one graph — WoodScape at its own 1280×966 (padded to 1280×968
    // by both sides, the map cut back to 966 rows), the others smaller
    let dynamic = tmp.path().join("dynamic");
    let sizes = [None, Some([480, 360]), Some([400, 400]), None];
    let images = grey_inputs(&dynamic.join("images"), &photos, &sizes);
    let r2 = export_and_check(&py, &dynamic, &["--dynamic"], &images);
    for r in [&r, &r2] {
        let rows = r["images"].as_array().unwrap();
        assert_eq!(rows.len(), 4);
        for row in rows {
            for out in ["prob", "desc"] {
                let d = row[out].as_f64().unwrap_or_else(|| panic!("{out} not compared: {row}"));
                assert!(d <= TOLERANCE, "{row}");
            }
        }
    }
    let sizes: Vec<&Value> = r2["images"].as_array().unwrap().iter().map(|row| &row["size"]).collect();
    assert_eq!(sizes[0], &serde_json::json!([960, 640]));
    assert_eq!(sizes[3], &serde_json::json!([1280, 966]));
}

/// A safetensors file by hand: float32 zeros of the given names and shapes.
fn safetensors_file(path: &Path, tensors: &[(&str, &[usize])]) {
    let mut header = Vec::new();
    let mut offset = 0;
    for (name, shape) in tensors {
        let n = 4 * shape.iter().product::<usize>();
        let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
        header.push(format!(
            "\"{name}\":{{\"dtype\":\"F32\",\"shape\":[{}],\"data_offsets\":[{offset},{}]}}",
            dims.join(","),
            offset + n
        ));
        offset += n;
    }
    let header = format!("{{{}}}", header.join(","));
    let mut bytes = (header.len() as u64).to_le_bytes().to_vec();
    bytes.extend(header.as_bytes());
    bytes.extend(vec![0u8; offset]);
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn bad_input_fails_naming_the_file_and_the_problem_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let pickle = d.join("superpoint_v1.pth");
    std::fs::write(&pickle, b"PK\x03\x04rest-of-a-torch-zip").unwrap();
    let garbage = d.join("garbage.safetensors");
    std::fs::write(&garbage, b"not a safetensors file at all").unwrap();
    let names = d.join("names.safetensors");
    safetensors_file(&names, &[("encoder.weight", &[4, 1, 3, 3])]);
    let file = d.join("file.txt");
    std::fs::write(&file, b"x").unwrap();
    let out = d.join("model.onnx");
    let missing = d.join("missing.safetensors");
    let under_file = file.join("model.onnx");
    let cases: [(Vec<&str>, &[&str]); 7] = [
        (vec!["--weights", s(&missing)], &["missing.safetensors"]),
        (vec!["--weights", s(&pickle)], &["superpoint_v1.pth", "pickle", "safetensors"]),
        (vec!["--weights", s(&garbage)], &["garbage.safetensors", "not a valid safetensors"]),
        (vec!["--weights", s(&names)], &["names.safetensors", "conv1a.weight", "backbone.0.0.conv.weight"]),
        (vec!["--size", "641x480"], &["641x480", "width 641", "multiple of 8", "640x480"]),
        (vec!["--size", "640x484"], &["height 484", "multiple of 8"]),
        (vec!["--out", s(&under_file)], &["file.txt is a file, not a folder"]),
    ];
    for (args, wants) in cases {
        let mut full = vec!["export-onnx", "--quiet"];
        full.extend(&args);
        if !args.contains(&"--out") {
            full.extend(["--out", s(&out)]);
        }
        let r = fsp(&full);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{args:?}: {}", text(&r));
        assert_eq!(err.lines().filter(|l| l.starts_with("error")).count(), 1, "{args:?}: one error: {err}");
        for w in wants {
            assert!(err.contains(w), "{args:?}: {w:?} not in {err}");
        }
        assert!(!out.exists() && !under_file.exists(), "{args:?} wrote a file");
    }
    // an output folder in the way, and flags that do not go together (refused by the parser)
    let r = fsp(&["export-onnx", "--out", s(d)]);
    assert!(
        !r.status.success() && String::from_utf8_lossy(&r.stderr).contains("it is a folder"),
        "{}",
        text(&r)
    );
    for args in [["--size", "640x480", "--dynamic"], ["--batch", "2", "--dynamic"]] {
        let r = fsp(&[&["export-onnx", "--out", s(&out)][..], &args].concat());
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", text(&r));
    }
    // a failed export leaves an earlier file as it was, and no temporary file beside it
    std::fs::write(&out, b"earlier").unwrap();
    assert!(!fsp(&["export-onnx", "--weights", s(&pickle), "--out", s(&out)]).status.success());
    assert_eq!(std::fs::read(&out).unwrap(), b"earlier");
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    // a good export replaces it: a MagicPoint gives the probability map alone
    let mp = repo().join("data/magicpoint/magicpoint.safetensors");
    let r = ok(
        fsp(&["export-onnx", "--weights", s(&mp), "--size", "64x48", "--batch", "2", "--out", s(&out)]),
        "MagicPoint",
    );
    let line = String::from_utf8_lossy(&r.stdout);
    assert!(
        line.contains("MagicPoint") && line.contains("image [2, 1, 48, 64] → prob [2, 48, 64]"),
        "{line}"
    );
    assert!(!line.contains("desc"), "{line}");
    assert!(std::fs::metadata(&out).unwrap().len() > 1000);
}
