//! Camera files: round trips, WoodScape conversion, auto-detection and every bad-input error.

mod common;

use fisheye_camera::io::{load_camera_with_format, read_camera_json, write_camera_json, CameraFormat};
use fisheye_camera::{load_camera, Camera, FisheyeCamera};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The full error chain of loading `text` as a camera file named `name`.
fn load_error(name: &str, text: &str) -> String {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), name, text);
    format!("{:#}", load_camera(&p).unwrap_err())
}

fn woodscape_doc() -> Value {
    let (k, ox, oy) = common::WOODSCAPE_LIKE;
    json!({"intrinsic": {"aspect_ratio": 1.0, "cx_offset": ox, "cy_offset": oy, "height": 966.0,
        "k1": k[0], "k2": k[1], "k3": k[2], "k4": k[3], "model": "radial_poly", "poly_order": 4,
        "width": 1280.0}, "name": "FV"})
}

fn project_doc() -> Value {
    json!({"model": "radial_poly", "coefficients": [300.5, -10.25, 20.0, -3.0],
        "principal_point": [511.25, 509.75], "aspect_ratio": 1.0, "size": [1024, 1024]})
}

#[test]
fn own_format_round_trip_is_exact_and_keeps_extra_fields() {
    let d = tempfile::tempdir().unwrap();
    let cam = common::flat_end().square_resized(256).unwrap();
    let mut extra = Map::new();
    extra.insert("source".into(), json!("test"));
    let p = d.path().join("cam.json");
    write_camera_json(&p, &cam, &extra).unwrap();
    let back = read_camera_json(&p).unwrap();
    assert_eq!(back, cam);
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    assert_eq!(doc["model"], "radial_poly");
    assert_eq!(doc["size"], json!([256, 256]));
    assert_eq!(doc["source"], "test");
    assert_eq!(doc.as_object().unwrap().len(), 6);
    let (_, fmt) = load_camera_with_format(&p).unwrap();
    assert_eq!(fmt, CameraFormat::Project);
    // Extra fields must not shadow the format's own.
    let mut bad = Map::new();
    bad.insert("size".into(), json!([1, 1]));
    assert!(write_camera_json(&d.path().join("x.json"), &cam, &bad).is_err());
    assert!(!d.path().join("x.json").exists());
}

#[test]
fn reads_hand_written_own_format() {
    let d = tempfile::tempdir().unwrap();
    let mut doc = project_doc();
    doc["fit_report"] = json!({"rms_px": 0.01});
    let cam = load_camera(&write(d.path(), "c.json", &doc.to_string())).unwrap();
    assert_eq!(cam.coeffs(), &[300.5, -10.25, 20.0, -3.0]);
    assert_eq!(cam.principal_point(), [511.25, 509.75]);
    assert_eq!(cam.size(), [1024, 1024]);
}

#[test]
fn woodscape_principal_point_convention() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "front.json", &woodscape_doc().to_string());
    let (cam, fmt) = load_camera_with_format(&p).unwrap();
    assert_eq!(fmt, CameraFormat::WoodScape);
    // cx = 1280/2 + 2.75 − 0.5, cy = 966/2 − 4.125 − 0.5.
    assert_eq!(cam.principal_point(), [642.25, 478.375]);
    assert_eq!(cam, common::woodscape_like());
}

#[test]
fn real_woodscape_file_loads() {
    let Some(p) = common::fixture("woodscape/front.json") else { return };
    let cam = load_camera(&p).unwrap();
    assert_eq!(cam.size(), [1280, 966]);
    assert_eq!(cam.coeffs().len(), 4);
    assert!(cam.fov_deg() > 180.0);
}

fn assert_names(err: &str, parts: &[&str]) {
    for part in parts {
        assert!(err.contains(part), "error `{err}` does not mention `{part}`");
    }
}

#[test]
fn missing_and_bad_fields_are_named() {
    for field in ["model", "coefficients", "principal_point", "aspect_ratio", "size"] {
        let mut doc = project_doc();
        doc.as_object_mut().unwrap().remove(field);
        let e = load_error("mine.json", &doc.to_string());
        if field == "model" {
            assert_names(&e, &["mine.json", "neither"]);
        } else {
            assert_names(&e, &["mine.json", &format!("`{field}`"), "missing"]);
        }
    }
    let cases: [(&str, Value, &str); 7] = [
        ("model", json!("pinhole"), "`model`"),
        ("coefficients", json!([300.0, "x"]), "`coefficients[1]`"),
        ("coefficients", json!([1, 2, 3, 4, 5, 6, 7, 8, 9, 10]), "`coefficients`"),
        ("coefficients", json!([-300.0, 1.0]), "k1"),
        ("principal_point", json!([1.0]), "`principal_point`"),
        ("aspect_ratio", json!(0.0), "`aspect_ratio`"),
        ("size", json!([1024.5, 10]), "`size[0]`"),
    ];
    for (field, value, want) in cases {
        let mut doc = project_doc();
        doc[field] = value;
        assert_names(&load_error("mine.json", &doc.to_string()), &["mine.json", want]);
    }
    for field in ["k1", "k4", "width", "height", "aspect_ratio", "cx_offset", "cy_offset"] {
        let mut doc = woodscape_doc();
        doc["intrinsic"].as_object_mut().unwrap().remove(field);
        assert_names(&load_error("ws.json", &doc.to_string()), &["ws.json", &format!("`intrinsic.{field}`")]);
    }
    let mut doc = woodscape_doc();
    doc["intrinsic"]["k1"] = json!(0.0);
    assert_names(&load_error("ws.json", &doc.to_string()), &["ws.json", "k1", "not invertible"]);
    doc["intrinsic"] = json!(3);
    assert_names(&load_error("ws.json", &doc.to_string()), &["ws.json", "intrinsic"]);
}

#[test]
fn malformed_and_missing_files() {
    assert_names(
        &load_error("broken.json", "{\"model\": \"radial_poly\", "),
        &["broken.json", "malformed JSON"],
    );
    assert_names(&load_error("list.json", "[1, 2]"), &["list.json", "neither"]);
    let e = format!("{:#}", load_camera(Path::new("/nonexistent/dir/cam.json")).unwrap_err());
    assert_names(&e, &["cam.json"]);
}

#[test]
fn non_monotone_polynomial_with_tiny_range_still_loads_but_reports_theta_max() {
    // p' = 300 − 600θ → θ_max = 0.5: a valid (if narrow) model, not an error; validity says so.
    let cam = FisheyeCamera::new(&[300.0, -300.0], [10.0, 10.0], 1.0, [20, 20]).unwrap();
    assert!((cam.theta_max() - 0.5).abs() < 1e-12);
    assert!((cam.fov_deg() - 2.0 * 0.5f64.to_degrees()).abs() < 1e-9);
}

#[test]
fn degenerate_cameras_are_refused_with_the_field_named() {
    use fisheye_camera::FisheyeCamera;
    let ok = FisheyeCamera::new(&[330.0, -10.0, 20.0, -3.0], [512.0, 510.0], 1.0, [1024, 1024]);
    assert!(ok.is_ok());
    let e = |r: anyhow::Result<FisheyeCamera>| format!("{:#}", r.unwrap_err());
    assert!(e(FisheyeCamera::new(&[1e300, 0.0], [512.0, 512.0], 1.0, [1024, 1024])).contains("k1"));
    assert!(e(FisheyeCamera::new(&[330.0, 5e9], [512.0, 512.0], 1.0, [1024, 1024])).contains("k2"));
    assert!(e(FisheyeCamera::new(&[330.0], [1e9, 512.0], 1.0, [1024, 1024])).contains("principal point"));
    assert!(e(FisheyeCamera::new(&[330.0], [512.0, 512.0], 1.0, [u32::MAX, u32::MAX])).contains("image size"));
}

/// Each validation error names the field of the file that holds the offending value — not one
/// field for every error of the model.
#[test]
fn a_bad_principal_point_aspect_or_size_is_blamed_on_its_own_field() {
    let mut doc = project_doc();
    doc["principal_point"] = json!([99999.0, 480.0]);
    let e = load_error("cam.json", &doc.to_string());
    assert!(e.contains("field `principal_point`") && !e.contains("`coefficients`"), "{e}");
    assert!(e.contains("expected x in [-1024, 2048]"), "{e}");
    let mut doc = project_doc();
    doc["aspect_ratio"] = json!(1e9);
    let e = load_error("cam.json", &doc.to_string());
    assert!(e.contains("field `aspect_ratio`") && e.contains("[0.001, 1000]"), "{e}");
    let mut doc = project_doc();
    doc["coefficients"] = json!([-5.0]);
    assert!(load_error("cam.json", &doc.to_string()).contains("field `coefficients`: coefficient k1"));
    let doc = json!({"model": "double_sphere", "focal": [300.0, 300.0], "principal_point": [320.0, -9000.0],
        "xi": -0.2, "alpha": 0.6, "size": [640, 480]});
    let e = load_error("ds.json", &doc.to_string());
    assert!(e.contains("field `principal_point`") && e.contains("principal point"), "{e}");
    // WoodScape: the offsets that make the principal point are named
    let mut ws = woodscape_doc();
    ws["intrinsic"]["cx_offset"] = json!(99999.0);
    let e = load_error("ws.json", &ws.to_string());
    assert!(e.contains("`intrinsic.cx_offset`") && !e.contains("`intrinsic.k1`"), "{e}");
}
