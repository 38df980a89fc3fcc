//! Every calibration file format (`docs/formats.md` §1): the real fixtures read from their original
//! files (numbers checked by hand against the files), write → read round trips of every format and
//! model it holds, conversions and refusals, and bad files of each format with the error naming the
//! file and the field.

// The calibrations' numbers are written with the files' own digits, to be checked against them by eye.
#![allow(clippy::excessive_precision)]

mod common;

use fisheye_camera::io::{load_camera_as, load_camera_with_format, write_camera_as, CameraFormat};
use fisheye_camera::{load_camera, Camera, CameraModel, FisheyeCamera};
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn assert_names(err: &str, parts: &[&str]) {
    for part in parts {
        assert!(err.contains(part), "error `{err}` does not mention `{part}`");
    }
}

/// The full error chain of loading `text` from a file `name` (auto-detected).
fn load_error(name: &str, text: &str) -> String {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), name, text);
    match load_camera(&p) {
        Ok(c) => panic!("{name} loaded as {:?}", c.model()),
        Err(e) => format!("{e:#}"),
    }
}

/// Same model, every parameter equal to `rel` relative (exactly equal zeros).
fn assert_close(a: &CameraModel, b: &CameraModel, rel: f64) {
    let (pa, pb) = (a.parameters(), b.parameters());
    assert_eq!(a.name(), b.name(), "{a:?} vs {b:?}");
    let na: Vec<&String> = pa.iter().map(|p| &p.0).collect();
    let nb: Vec<&String> = pb.iter().map(|p| &p.0).collect();
    assert_eq!(na, nb, "{a:?} vs {b:?}");
    for ((n, x), (_, y)) in pa.iter().zip(&pb) {
        assert!(x == y || (x - y).abs() <= rel * x.abs().max(y.abs()), "parameter {n}: {x} vs {y}");
    }
}

fn cam(model: CameraModel, size: [u32; 2]) -> FisheyeCamera {
    FisheyeCamera::from_model(model, size).unwrap()
}

fn kb() -> FisheyeCamera {
    cam(
        CameraModel::KannalaBrandt {
            focal: [302.45305983229298, 320.74618594392325],
            principal_point: [496.64001463163459, 331.19980984361649],
            skew: 0.0,
            k: [-0.043735601598704078, 0.021692522970939803, -0.026388839028513571, 0.0084123126605702321],
        },
        [960, 640],
    )
}

fn kb_skew() -> FisheyeCamera {
    cam(
        CameraModel::KannalaBrandt {
            focal: [352.1, 351.4],
            principal_point: [641.7, 479.2],
            skew: 0.0031,
            k: [0.012, -0.004, 0.0011, -0.0002],
        },
        [1280, 960],
    )
}

fn ds() -> FisheyeCamera {
    cam(
        CameraModel::DoubleSphere {
            focal: [122.5533262583915, 121.79271712838818],
            principal_point: [318.86121757059797, 235.7432966284313],
            xi: -0.02235598738719681,
            alpha: 0.562863934931952,
        },
        [640, 480],
    )
}

fn ucm() -> FisheyeCamera {
    cam(
        CameraModel::Unified { focal: [520.3, 519.8], principal_point: [639.1, 481.0], xi: 0.85 },
        [1280, 960],
    )
}

fn eucm() -> FisheyeCamera {
    cam(
        CameraModel::ExtendedUnified {
            focal: [230.0, 229.5],
            principal_point: [640.5, 479.5],
            alpha: 0.62,
            beta: 1.08,
        },
        [1280, 960],
    )
}

/// OCamCalib's file values of the fixture `calib_results_0.txt`.
fn ocam_file_values() -> (Vec<f64>, Vec<f64>, [f64; 2], [f64; 3]) {
    (
        vec![-4.714441e+02, 0.000000e+00, 7.356108e-04, -3.773045e-07, 5.800006e-10],
        vec![
            772.405470, 504.754051, 7.034666, 45.327180, 54.651570, 0.458049, -7.873745, 15.588713,
            13.743404, 2.968883,
        ],
        [794.308657, 798.175741],
        [1.000305, -0.000277, -0.000925],
    )
}

fn ocam() -> FisheyeCamera {
    let (pol, inv, centre, cde) = ocam_file_values();
    cam(CameraModel::ocam_from_file(pol, inv, centre, cde), [1600, 1600])
}

/// An OCam camera in camodocal's gauge (`A[1][1] = 1`).
fn ocam_camodocal() -> FisheyeCamera {
    let (pol, inv, _, _) = ocam_file_values();
    cam(
        CameraModel::OCam {
            cam2world: pol,
            world2cam: inv,
            centre: [798.175741, 794.308657],
            affine: [[1.000305, -0.000277], [-0.000925, 1.0]],
        },
        [1600, 1600],
    )
}

fn radial() -> FisheyeCamera {
    common::woodscape_like()
}

/// A radial polynomial with odd terms only: a Kannala–Brandt camera in disguise.
fn radial_odd() -> FisheyeCamera {
    FisheyeCamera::new(&[330.0, 0.0, -14.2, 0.0, 1.9, 0.0, -0.21], [640.3, 480.9], 1.002, [1280, 960])
        .unwrap()
}

fn all_cameras() -> Vec<(&'static str, FisheyeCamera)> {
    vec![
        ("radial_poly", radial()),
        ("radial_poly_odd", radial_odd()),
        ("kannala_brandt", kb()),
        ("kannala_brandt_skew", kb_skew()),
        ("double_sphere", ds()),
        ("ucm", ucm()),
        ("eucm", eucm()),
        ("ocam", ocam()),
        ("ocam_camodocal", ocam_camodocal()),
    ]
}

/// The file names each format is written to (OpenCV twice: YAML and JSON).
fn file_names(f: CameraFormat) -> &'static [&'static str] {
    match f {
        CameraFormat::Project => &["camera.json"],
        CameraFormat::WoodScape => &["woodscape.json"],
        CameraFormat::OpenCv => &["opencv.yaml", "opencv.json"],
        CameraFormat::Kalibr => &["camchain.yaml"],
        CameraFormat::Basalt => &["calibration.json"],
        CameraFormat::Camodocal => &["camodocal.yaml"],
        CameraFormat::OCamCalib => &["calib_results.txt"],
    }
}

/// How a camera comes back from a format.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Back {
    /// The same `CameraModel`, to 1e-12 relative.
    Exact,
    /// The same camera (projection) as model `.0`: an exact conversion (radial_poly → Kannala–Brandt)
    /// or OCam's affine matrix scaled to the format's gauge (the sensor unit is free).
    SameCamera(&'static str),
    /// Refused.
    No,
}

fn expected(f: CameraFormat, name: &str) -> Back {
    use CameraFormat as F;
    match (f, name) {
        (F::Project, _) => Back::Exact,
        (F::WoodScape, "radial_poly") => Back::Exact,
        (F::OpenCv, "kannala_brandt" | "kannala_brandt_skew") => Back::Exact,
        (F::Kalibr | F::Basalt, "kannala_brandt" | "double_sphere" | "ucm" | "eucm") => Back::Exact,
        (F::Camodocal, "kannala_brandt" | "ucm" | "ocam_camodocal") => Back::Exact,
        (F::OCamCalib, "ocam") => Back::Exact,
        (F::OpenCv | F::Kalibr | F::Basalt | F::Camodocal, "radial_poly_odd") => {
            Back::SameCamera("kannala_brandt")
        }
        (F::Camodocal, "ocam") | (F::OCamCalib, "ocam_camodocal") => Back::SameCamera("ocam"),
        _ => Back::No,
    }
}

/// Projections of a fan of rays agree to `tol` px (NaN where both are invalid).
fn assert_same_projection(a: &FisheyeCamera, b: &FisheyeCamera, tol: f64) {
    assert_eq!(a.size(), b.size());
    for i in 0..40 {
        let t = 0.03 * i as f64;
        let phi = 0.7 * i as f64;
        let ray = [t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos()];
        match (a.project(ray), b.project(ray)) {
            (Some(p), Some(q)) => {
                assert!((p[0] - q[0]).abs() < tol && (p[1] - q[1]).abs() < tol, "ray {ray:?}: {p:?} vs {q:?}")
            }
            (None, None) => {}
            (p, q) => panic!("ray {ray:?}: {p:?} vs {q:?}"),
        }
    }
}

#[test]
fn every_format_round_trips_every_model_it_holds_and_refuses_the_others() {
    let d = tempfile::tempdir().unwrap();
    for format in CameraFormat::ALL {
        for (name, camera) in all_cameras() {
            for file in file_names(format) {
                let path = d.path().join(format!("{name}-{file}"));
                let result = write_camera_as(&path, &camera, format);
                match expected(format, name) {
                    Back::No => {
                        let e = format!("{:#}", result.expect_err(&format!("{name} written as {format}")));
                        assert_names(&e, &[&path.display().to_string(), format.title()]);
                        assert!(!path.exists(), "{} written on error", path.display());
                        assert!(format.check_writable(camera.model()).is_err());
                    }
                    back_as => {
                        result.unwrap_or_else(|e| panic!("{name} as {format}: {e:#}"));
                        let (back, read_as) = load_camera_with_format(&path)
                            .unwrap_or_else(|e| panic!("{name} as {format}: {e:#}"));
                        assert_eq!(read_as, format, "{name}: {}", path.display());
                        assert_eq!(back.size(), camera.size());
                        match back_as {
                            Back::Exact => assert_close(back.model(), camera.model(), 1e-12),
                            Back::SameCamera(model) => {
                                assert_eq!(back.model().name(), model, "{name} as {format}");
                                assert_same_projection(&back, &camera, 1e-9);
                            }
                            Back::No => unreachable!(),
                        }
                        let (again, _) = load_camera_as(&path, Some(format)).unwrap();
                        assert_eq!(again, back);
                    }
                }
            }
        }
    }
}

#[test]
fn project_json_radial_poly_is_byte_identical_and_other_models_list_their_fields() {
    let d = tempfile::tempdir().unwrap();
    let c = FisheyeCamera::new(&[300.5, -10.25], [511.25, 509.75], 1.0, [1024, 1024]).unwrap();
    let p = d.path().join("c.json");
    write_camera_as(&p, &c, CameraFormat::Project).unwrap();
    let want = "{\n  \"model\": \"radial_poly\",\n  \"coefficients\": [\n    300.5,\n    -10.25\n  ],\n  \
                \"principal_point\": [\n    511.25,\n    509.75\n  ],\n  \"aspect_ratio\": 1.0,\n  \"size\": [\n    \
                1024,\n    1024\n  ]\n}\n";
    assert_eq!(std::fs::read_to_string(&p).unwrap(), want);
    let keys = |c: &FisheyeCamera| -> Vec<String> {
        let p = d.path().join("k.json");
        write_camera_as(&p, c, CameraFormat::Project).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        // Top-level keys in file order.
        text.lines()
            .filter(|l| l.starts_with("  \"") && !l.starts_with("    "))
            .map(|l| l.trim().split('"').nth(1).unwrap().to_string())
            .collect()
    };
    assert_eq!(keys(&kb()), ["model", "focal", "principal_point", "skew", "k", "size"]);
    assert_eq!(keys(&ocam()), ["model", "cam2world", "world2cam", "centre", "affine", "size"]);
    assert_eq!(keys(&ds()), ["model", "focal", "principal_point", "xi", "alpha", "size"]);
    assert_eq!(keys(&ucm()), ["model", "focal", "principal_point", "xi", "size"]);
    assert_eq!(keys(&eucm()), ["model", "focal", "principal_point", "alpha", "beta", "size"]);
    // skew and world2cam are optional.
    let kb_doc = r#"{"model": "kannala_brandt", "focal": [300, 301], "principal_point": [480, 320],
        "k": [0.01, 0, 0, 0], "size": [960, 640]}"#;
    let c = load_camera(&write(d.path(), "kb.json", kb_doc)).unwrap();
    assert!(matches!(c.model(), CameraModel::KannalaBrandt { skew, .. } if *skew == 0.0));
    let oc = r#"{"model": "ocam", "cam2world": [-300, 0, 0.001], "centre": [400, 300],
        "affine": [[1, 0], [0, 1]], "size": [800, 600]}"#;
    let c = load_camera(&write(d.path(), "oc.json", oc)).unwrap();
    assert!(matches!(c.model(), CameraModel::OCam { world2cam, .. } if world2cam.is_empty()));
}

#[test]
fn real_opencv_fisheye_file_loads() {
    let Some(p) = common::fixture("realfisheye/opencv-fisheye/front.yaml") else { return };
    let (c, f) = load_camera_with_format(&p).unwrap();
    assert_eq!(f, CameraFormat::OpenCv);
    assert_eq!(c.size(), [960, 640]);
    // front.yaml: camera_matrix data [3.0245305983229298e+02, 0., 4.9664001463163459e+02, 0.,
    // 3.2074618594392325e+02, 3.3119980984361649e+02, 0., 0., 1.], dist_coeffs as in `kb()`.
    assert_eq!(c.model(), kb().model());
    // Its own format, and the project's, give it back.
    let d = tempfile::tempdir().unwrap();
    for (name, format) in [
        ("a.yaml", CameraFormat::OpenCv),
        ("a.json", CameraFormat::OpenCv),
        ("p.json", CameraFormat::Project),
    ] {
        let out = d.path().join(name);
        write_camera_as(&out, &c, format).unwrap();
        assert_eq!(load_camera(&out).unwrap(), c, "{name}");
    }
}

#[test]
fn real_kalibr_camchain_is_the_same_camera_as_the_opencv_file() {
    let Some(chain) = common::fixture("realfisheye/opencv-fisheye/front-camchain.yaml") else { return };
    let (c, f) = load_camera_with_format(&chain).unwrap();
    assert_eq!(f, CameraFormat::Kalibr);
    assert_eq!(c.size(), [960, 640]);
    assert_close(c.model(), kb().model(), 1e-12);
    if let Some(cv) = common::fixture("realfisheye/opencv-fisheye/front.yaml") {
        assert_close(c.model(), load_camera(&cv).unwrap().model(), 1e-12);
    }
    // Selectors: by key and by index; a camera the file does not have is named.
    for sel in ["#cam0", "#0"] {
        let with = PathBuf::from(format!("{}{sel}", chain.display()));
        assert_eq!(load_camera(&with).unwrap(), c, "{sel}");
    }
    let e = format!("{:#}", load_camera(Path::new(&format!("{}#cam1", chain.display()))).unwrap_err());
    assert_names(&e, &["front-camchain.yaml#cam1", "no such camera", "cam0"]);
}

#[test]
fn real_basalt_double_sphere_file_loads() {
    let Some(p) = common::fixture("realfisheye/double-sphere/calibration.json") else { return };
    let (c, f) = load_camera_with_format(&p).unwrap();
    assert_eq!(f, CameraFormat::Basalt);
    assert_eq!(c.size(), [640, 480]);
    // calibration.json: fx 122.5533262583915, fy 121.79271712838818, cx 318.86121757059797,
    // cy 235.7432966284313, xi -0.02235598738719681, alpha 0.562863934931952.
    assert_eq!(c.model(), ds().model());
    assert_eq!(load_camera(Path::new(&format!("{}#0", p.display()))).unwrap(), c);
    let d = tempfile::tempdir().unwrap();
    for format in [CameraFormat::Basalt, CameraFormat::Kalibr, CameraFormat::Project] {
        let out = d.path().join(format!("out-{format}"));
        write_camera_as(&out, &c, format).unwrap();
        assert_eq!(load_camera(&out).unwrap(), c, "{format}");
    }
}

#[test]
fn real_ocamcalib_file_loads() {
    let Some(p) = common::fixture("realfisheye/ocamcalib/calib_results_0.txt") else { return };
    let (c, f) = load_camera_with_format(&p).unwrap();
    assert_eq!(f, CameraFormat::OCamCalib);
    assert_eq!(c.size(), [1600, 1600]);
    assert_eq!(c.model(), ocam().model());
    let CameraModel::OCam { cam2world, world2cam, centre, affine } = c.model() else { panic!() };
    assert_eq!(cam2world.len(), 5);
    assert_eq!(world2cam.len(), 10);
    assert_eq!(cam2world[0], -471.4441);
    assert_eq!(world2cam[9], 2.968883);
    // (row, column) = (794.308657, 798.175741) becomes [x, y] = [column, row].
    assert_eq!(*centre, [798.175741, 794.308657]);
    assert_eq!(*affine, [[1.0, -0.000925], [-0.000277, 1.000305]]);
    // The distortion centre looks along the optical axis.
    let r = c.unproject(*centre).unwrap();
    assert!(r[2] > 1.0 - 1e-12, "{r:?}");
    let d = tempfile::tempdir().unwrap();
    for format in [CameraFormat::OCamCalib, CameraFormat::Project] {
        let out = d.path().join(format!("out-{format}"));
        write_camera_as(&out, &c, format).unwrap();
        assert_eq!(&load_camera(&out).unwrap(), &c, "{format}");
    }
    // camodocal's gauge is A[1][1] = 1: the same camera, its sensor unit scaled by c.
    let out = d.path().join("out-camodocal.yaml");
    write_camera_as(&out, &c, CameraFormat::Camodocal).unwrap();
    let back = load_camera(&out).unwrap();
    assert_same_projection(&back, &c, 1e-9);
    let CameraModel::OCam { cam2world: a, affine: m, .. } = back.model() else { panic!() };
    assert!((a[0] - (-471.4441 * 1.000305)).abs() < 1e-9 && m[1][1] == 1.0, "{a:?} {m:?}");
    // Its own format writes OCamCalib's numbers back exactly.
    let out = d.path().join("calib_results.txt");
    write_camera_as(&out, &c, CameraFormat::OCamCalib).unwrap();
    assert_eq!(load_camera(&out).unwrap(), c);
}

#[test]
fn real_woodscape_file_loads_with_its_numbers() {
    let Some(p) = common::fixture("woodscape/front.json") else { return };
    let (c, f) = load_camera_with_format(&p).unwrap();
    assert_eq!(f, CameraFormat::WoodScape);
    assert_eq!(c.size(), [1280, 966]);
    assert_eq!(c.coeffs(), &[339.749, -31.988, 48.275, -7.201]);
    assert_eq!(c.principal_point(), [640.0 + 3.942 - 0.5, 483.0 - 3.093 - 0.5]);
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ws.json");
    write_camera_as(&out, &c, CameraFormat::WoodScape).unwrap();
    assert_close(load_camera(&out).unwrap().model(), c.model(), 1e-12);
}

#[test]
fn format_names_parse_and_the_override_is_honoured() {
    for f in CameraFormat::ALL {
        assert_eq!(f.name().parse::<CameraFormat>().unwrap(), f);
        assert_eq!(f.to_string().to_uppercase().parse::<CameraFormat>().unwrap(), f);
    }
    let e = format!("{:#}", "matlab".parse::<CameraFormat>().unwrap_err());
    assert_names(&e, &["matlab", "opencv", "kalibr", "basalt", "camodocal", "ocamcalib"]);
    // Detection is by content: an OpenCV file named .txt and an OCamCalib file named .json load.
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("cam.txt");
    write_camera_as(&p, &kb(), CameraFormat::OpenCv).unwrap();
    assert_eq!(load_camera_with_format(&p).unwrap().1, CameraFormat::OpenCv);
    let p = d.path().join("ocam.json");
    write_camera_as(&p, &ocam(), CameraFormat::OCamCalib).unwrap();
    assert_eq!(load_camera_with_format(&p).unwrap().1, CameraFormat::OCamCalib);
    // The wrong format, named explicitly, fails naming what is missing.
    let e = format!("{:#}", load_camera_as(&p, Some(CameraFormat::Project)).unwrap_err());
    assert_names(&e, &["camera file", "ocam.json", "malformed JSON"]);
    let y = d.path().join("cv.yaml");
    write_camera_as(&y, &kb(), CameraFormat::OpenCv).unwrap();
    let e = format!("{:#}", load_camera_as(&y, Some(CameraFormat::Kalibr)).unwrap_err());
    assert_names(&e, &["Kalibr camchain", "cv.yaml", "cam0"]);
    let e = format!("{:#}", load_camera_as(&y, Some(CameraFormat::Camodocal)).unwrap_err());
    assert_names(&e, &["camodocal", "cv.yaml", "`model_type`", "missing"]);
    // A selector on a single-camera file is refused.
    let e = format!("{:#}", load_camera(Path::new(&format!("{}#1", y.display()))).unwrap_err());
    assert_names(&e, &["cv.yaml#1", "selector"]);
    // A path that exists as given is not split at `#`.
    let odd = d.path().join("a#1.yaml");
    std::fs::copy(&y, &odd).unwrap();
    assert_eq!(load_camera(&odd).unwrap(), kb());
}

#[test]
fn conversions_between_kannala_brandt_and_the_radial_polynomial() {
    let d = tempfile::tempdir().unwrap();
    // KB without skew → radial_poly: fx·[1, 0, k1, 0, k2, 0, k3, 0, k4], aspect fy/fx.
    let c = kb();
    let p = d.path().join("ws.json");
    let e = format!("{:#}", write_camera_as(&p, &c, CameraFormat::WoodScape).unwrap_err());
    assert_names(&e, &["k1…k4", "9 coefficients"]);
    assert!(!p.exists());
    let short = cam(
        CameraModel::KannalaBrandt {
            focal: [300.0, 303.0],
            principal_point: [640.0, 480.0],
            skew: 0.0,
            k: [-0.01, 0.0, 0.0, 0.0],
        },
        [1280, 960],
    );
    write_camera_as(&p, &short, CameraFormat::WoodScape).unwrap();
    let back = load_camera(&p).unwrap();
    assert_eq!(back.coeffs(), &[300.0, 0.0, -3.0, 0.0]);
    assert!((back.aspect_ratio() - 1.01).abs() < 1e-15);
    assert_same_projection(&back, &short, 1e-9);
    // A skewed KB is no radial polynomial; a polynomial with even terms no KB.
    let e = format!("{:#}", write_camera_as(&p, &kb_skew(), CameraFormat::WoodScape).unwrap_err());
    assert_names(&e, &["skew", "WoodScape"]);
    let e = format!(
        "{:#}",
        write_camera_as(&d.path().join("x.yaml"), &radial(), CameraFormat::OpenCv).unwrap_err()
    );
    assert_names(&e, &["radial_poly with non-zero even coefficients", "k2 = -24", "no OpenCV fisheye form"]);
    let e = format!(
        "{:#}",
        write_camera_as(&d.path().join("x.yaml"), &kb_skew(), CameraFormat::Kalibr).unwrap_err()
    );
    assert_names(&e, &["Kalibr", "no skew"]);
    let e =
        format!("{:#}", write_camera_as(&d.path().join("x.yaml"), &ds(), CameraFormat::OpenCv).unwrap_err());
    assert_names(&e, &["a Double Sphere camera is not Kannala–Brandt, so it has no OpenCV fisheye form"]);
    assert!(!d.path().join("x.yaml").exists());
}

// ---------------------------------------------------------------------------------------------
// Bad files, format by format.

const OPENCV_YAML: &str = "%YAML:1.0
---
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 3.0245305983229298e+02, 0., 4.9664001463163459e+02, 0.,
       3.2074618594392325e+02, 3.3119980984361649e+02, 0., 0., 1. ]
dist_coeffs: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ -4.3735601598704078e-02, 2.1692522970939803e-02,
       -2.6388839028513571e-02, 8.4123126605702321e-03 ]
resolution: !!opencv-matrix
   rows: 2
   cols: 1
   dt: i
   data: [ 960, 640 ]
";

#[test]
fn opencv_yaml_variants_and_bad_files() {
    assert_eq!(
        load_camera(&write(tempfile::tempdir().unwrap().path(), "c.yaml", OPENCV_YAML)).unwrap(),
        kb()
    );
    let d = tempfile::tempdir().unwrap();
    // Other spellings: `K`, `D`, `image_width`/`image_height`, plain lists (ROS camera_info style).
    let alt = "K: [302.45305983229298, 0, 496.64001463163459, 0, 320.74618594392325, 331.19980984361649, 0, 0, 1]\n\
               D: [-0.043735601598704078, 0.021692522970939803, -0.026388839028513571, 0.0084123126605702321]\n\
               width: 960\nheight: 640\n";
    assert_eq!(load_camera(&write(d.path(), "alt.yaml", alt)).unwrap(), kb());
    // A BOM is accepted.
    assert_eq!(load_camera(&write(d.path(), "bom.yaml", &format!("\u{feff}{OPENCV_YAML}"))).unwrap(), kb());
    let cases: [(&str, &str, &[&str]); 8] = [
        ("camera_matrix: !!opencv-matrix", "cm: !!opencv-matrix", &["`camera_matrix`", "`K`", "missing"]),
        ("dist_coeffs:", "dist:", &["`dist_coeffs`", "`distortion_coefficients`", "`D`"]),
        ("resolution:", "res:", &["image size", "`resolution`", "`image_width`", "`width`"]),
        ("0., 4.96", "abc, 4.96", &["`camera_matrix.data[1]`", "expected a number", "`abc`"]),
        ("-2.6388839028513571e-02", ".nan", &["`dist_coeffs.data[2]`", "not finite"]),
        ("3.0245305983229298e+02, 0.", "0., 0.", &["`camera_matrix`", "singular", "fx"]),
        ("   rows: 4\n", "   rows: 5\n", &["`dist_coeffs.data`", "5×1"]),
        ("data: [ 960, 640 ]", "data: [ 960.5, 640 ]", &["`resolution`", "960.5"]),
    ];
    for (from, to, want) in cases {
        let text = OPENCV_YAML.replacen(from, to, 1);
        assert_ne!(text, OPENCV_YAML, "{from}");
        let e = load_error("bad.yaml", &text);
        assert_names(&e, &["bad.yaml", "OpenCV calibration"]);
        assert_names(&e, want);
    }
    // Five coefficients: OpenCV's pinhole radial-tangential model.
    let five = OPENCV_YAML.replacen("   rows: 4\n", "   rows: 5\n", 1).replacen(
        "8.4123126605702321e-03 ]",
        "8.4123126605702321e-03, 0.001 ]",
        1,
    );
    assert_names(
        &load_error("rt.yaml", &five),
        &["rt.yaml", "`dist_coeffs`", "5 coefficients", "radial-tangential", "not a fisheye model"],
    );
    let e = load_error("dup.yaml", &format!("{OPENCV_YAML}dist_coeffs: [0, 0, 0, 0]\n"));
    assert_names(&e, &["dup.yaml", "duplicated key"]);
}

#[test]
fn opencv_json_shares_the_reader() {
    let d = tempfile::tempdir().unwrap();
    let json = r#"{
    "camera_matrix": {"type_id": "opencv-matrix", "rows": 3, "cols": 3, "dt": "d",
        "data": [302.45305983229298, 0.0, 496.64001463163459, 0.0, 320.74618594392325, 331.19980984361649, 0.0, 0.0, 1.0]},
    "dist_coeffs": {"type_id": "opencv-matrix", "rows": 4, "cols": 1, "dt": "d",
        "data": [-0.043735601598704078, 0.021692522970939803, -0.026388839028513571, 0.0084123126605702321]},
    "image_width": 960,
    "image_height": 640
}"#;
    assert_eq!(
        load_camera_with_format(&write(d.path(), "c.json", json)).unwrap(),
        (kb(), CameraFormat::OpenCv)
    );
    let cases: [(&str, &str, &[&str]); 5] = [
        ("\"image_height\": 640", "\"image_h\": 640", &["`image_height`", "missing"]),
        ("\"rows\": 4", "\"rows\": \"4\"", &["`dist_coeffs.rows`", "expected a number"]),
        ("0.021692522970939803", "NaN", &["malformed JSON", "no NaN"]),
        (
            "\"type_id\": \"opencv-matrix\", \"rows\": 3",
            "\"type_id\": \"opencv-matrix\", \"rows\": 3, \"rows\": 3",
            &["`rows` appears twice"],
        ),
        (
            "331.19980984361649, 0.0, 0.0, 1.0",
            "331.19980984361649, 0.0, 0.0, 2.0",
            &["`camera_matrix`", "[[fx, s, cx]"],
        ),
    ];
    for (from, to, want) in cases {
        let text = json.replacen(from, to, 1);
        assert_ne!(text, json, "{from}");
        let e = load_error("bad.json", &text);
        assert_names(&e, &["bad.json"]);
        assert_names(&e, want);
    }
}

const KALIBR: &str = "cam0:
  camera_model: ds
  intrinsics: [-0.02235598738719681, 0.562863934931952, 122.5533262583915, 121.79271712838818, 318.86121757059797, 235.7432966284313]
  distortion_model: none
  distortion_coeffs: []
  resolution: [640, 480]
cam1:
  camera_model: pinhole
  intrinsics: [302.45305983229298, 320.74618594392325, 496.64001463163459, 331.19980984361649]
  distortion_model: equidistant
  distortion_coeffs: [-0.043735601598704078, 0.021692522970939803, -0.026388839028513571, 0.0084123126605702321]
  resolution: [960, 640]
  T_cn_cnm1:
  - [1.0, 0.0, 0.0, 0.1]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
";

#[test]
fn kalibr_selectors_and_bad_files() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "chain.yaml", KALIBR);
    let at = |sel: &str| load_camera(Path::new(&format!("{}{sel}", p.display())));
    assert_eq!(at("#cam0").unwrap(), ds());
    assert_eq!(at("#0").unwrap(), ds());
    assert_eq!(at("#cam1").unwrap(), kb());
    assert_eq!(at("#1").unwrap(), kb());
    let e = format!("{:#}", load_camera(&p).unwrap_err());
    assert_names(&e, &["chain.yaml", "2 cameras", "#0 = cam0", "#1 = cam1", "selector", "FILE#cam1"]);
    assert_names(&format!("{:#}", at("#2").unwrap_err()), &["chain.yaml#2", "no such camera", "cam1"]);
    assert_names(&format!("{:#}", at("#left").unwrap_err()), &["#left", "no such camera"]);
    // Cameras are ordered by N, not by their place in the file.
    let swapped =
        KALIBR.replacen("cam0:", "cam9:", 1).replacen("cam1:", "cam0:", 1).replacen("cam9:", "cam1:", 1);
    let p2 = write(d.path(), "swapped.yaml", &swapped);
    assert_eq!(load_camera(Path::new(&format!("{}#0", p2.display()))).unwrap(), kb());
    let one = |text: &str| format!("{}#cam0", write(d.path(), "one.yaml", text).display());
    let err = |text: &str| format!("{:#}", load_camera(Path::new(&one(text))).unwrap_err());
    let cases: [(&str, &str, &[&str]); 8] = [
        ("  intrinsics: [-0.0223", "  intr: [-0.0223", &["`cam0.intrinsics`", "missing"]),
        ("  camera_model: ds", "  camera_model: [ds]", &["`cam0.camera_model`", "expected a string"]),
        ("[-0.02235598738719681,", "[.nan,", &["`cam0.intrinsics[0]`", "not finite"]),
        ("[-0.02235598738719681,", "[abc,", &["`cam0.intrinsics[0]`", "`abc`"]),
        ("  camera_model: ds", "  camera_model: fov", &["`cam0.camera_model`", "fov", "not supported"]),
        ("  distortion_model: none", "  distortion_model: radtan", &["`cam0.distortion_model`", "radtan"]),
        (
            "122.5533262583915, 121.79271712838818",
            "0.0, 121.79271712838818",
            &["`cam0.intrinsics`", "fx", "> 0"],
        ),
        ("  resolution: [640, 480]", "  resolution: 640", &["`cam0.resolution`", "expected a list"]),
    ];
    for (from, to, want) in cases {
        let text = KALIBR.replacen(from, to, 1);
        assert_ne!(text, KALIBR, "{from}");
        let e = err(&text);
        assert_names(&e, &["one.yaml#cam0", "Kalibr camchain"]);
        assert_names(&e, want);
    }
    // Radial-tangential distortion, on a pinhole or an omni camera, is refused naming why.
    let rt =
        "cam0:\n  camera_model: pinhole\n  intrinsics: [300, 300, 320, 240]\n  distortion_model: radtan\n  \
              distortion_coeffs: [0.1, 0.01, 0.001, 0.001]\n  resolution: [640, 480]\n";
    assert_names(
        &load_error("rt.yaml", rt),
        &["rt.yaml", "`cam0.distortion_model`", "radial-tangential", "not a fisheye model"],
    );
    let omni = rt.replace("pinhole", "omni").replace("[300, 300", "[0.9, 300, 300");
    assert_names(&load_error("omni.yaml", &omni), &["omni.yaml", "`omni`", "radial-tangential"]);
    let omni_ok = omni.replace("radtan", "none");
    let c = load_camera(&write(d.path(), "omni.yaml", &omni_ok)).unwrap();
    assert_eq!(
        c.model(),
        &CameraModel::Unified { focal: [300.0, 300.0], principal_point: [320.0, 240.0], xi: 0.9 }
    );
    let eucm_chain =
        "cam0:\n  camera_model: eucm\n  intrinsics: [0.62, 1.08, 230.0, 229.5, 640.5, 479.5]\n  \
                      distortion_model: none\n  distortion_coeffs: []\n  resolution: [1280, 960]\n";
    assert_eq!(load_camera(&write(d.path(), "eucm.yaml", eucm_chain)).unwrap(), eucm());
}

const BASALT: &str = r#"{"value0": {
    "T_imu_cam": [],
    "intrinsics": [
        {"camera_type": "ds", "intrinsics": {"fx": 122.5533262583915, "fy": 121.79271712838818,
            "cx": 318.86121757059797, "cy": 235.7432966284313, "xi": -0.02235598738719681, "alpha": 0.562863934931952}},
        {"camera_type": "kb4", "intrinsics": {"fx": 302.45305983229298, "fy": 320.74618594392325,
            "cx": 496.64001463163459, "cy": 331.19980984361649, "k1": -0.043735601598704078,
            "k2": 0.021692522970939803, "k3": -0.026388839028513571, "k4": 0.0084123126605702321}}
    ],
    "resolution": [[640, 480], [960, 640]]
}}"#;

#[test]
fn basalt_selectors_models_and_bad_files() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "calib.json", BASALT);
    let at = |sel: &str| load_camera(Path::new(&format!("{}{sel}", p.display())));
    assert_eq!(at("#0").unwrap(), ds());
    assert_eq!(at("#1").unwrap(), kb());
    assert_eq!(at("#cam1").unwrap(), kb());
    assert_names(
        &format!("{:#}", load_camera(&p).unwrap_err()),
        &["calib.json", "2 cameras", "#0, #1", "FILE#1"],
    );
    assert_names(&format!("{:#}", at("#5").unwrap_err()), &["calib.json#5", "no such camera"]);
    // ucm in Basalt's α form: ξ = α/(1 − α), f = f_α/(1 − α).
    let ucm_doc = r#"{"value0": {"intrinsics": [{"camera_type": "ucm", "intrinsics":
        {"fx": 250.0, "fy": 251.0, "cx": 320.0, "cy": 240.0, "alpha": 0.6}}], "resolution": [[640, 480]]}}"#;
    let c = load_camera(&write(d.path(), "ucm.json", ucm_doc)).unwrap();
    assert_close(
        c.model(),
        &CameraModel::Unified { focal: [625.0, 627.5], principal_point: [320.0, 240.0], xi: 1.5 },
        1e-15,
    );
    let cases: [(&str, &str, &[&str]); 6] = [
        (", \"alpha\": 0.562863934931952", "", &["`value0.intrinsics[0].intrinsics.alpha`", "missing"]),
        (
            "\"camera_type\": \"ds\"",
            "\"camera_type\": 3",
            &["`value0.intrinsics[0].camera_type`", "expected a string"],
        ),
        (
            "\"camera_type\": \"ds\"",
            "\"camera_type\": \"pinhole\"",
            &["`value0.intrinsics[0].camera_type`", "pinhole", "not a fisheye camera"],
        ),
        (
            "\"fx\": 122.5533262583915",
            "\"fx\": \"x\"",
            &["`value0.intrinsics[0].intrinsics.fx`", "expected a number"],
        ),
        ("\"fx\": 122.5533262583915", "\"fx\": 0", &["`value0.intrinsics[0].intrinsics`", "fx", "> 0"]),
        ("[[640, 480], [960, 640]]", "[[640, 480]]", &["`value0.resolution`", "camera 1 has no resolution"]),
    ];
    for (from, to, want) in cases {
        let text = BASALT.replacen(from, to, 1);
        assert_ne!(text, BASALT, "{from}");
        let sel = if want[0].contains("[0]") { "#0" } else { "#1" };
        let p = write(d.path(), "bad.json", &text);
        let e = format!("{:#}", load_camera(Path::new(&format!("{}{sel}", p.display()))).unwrap_err());
        assert_names(&e, &["bad.json", "Basalt calibration"]);
        assert_names(&e, want);
    }
    let e = load_error("ucm.json", &ucm_doc.replace("0.6}", "1.0}"));
    assert_names(&e, &["ucm.json", "`alpha`", "[0, 1)"]);
}

const CAMODOCAL_KB: &str = "%YAML:1.0
---
model_type: KANNALA_BRANDT
camera_name: camera
image_width: 960
image_height: 640
projection_parameters:
   k2: -4.3735601598704078e-02
   k3: 2.1692522970939803e-02
   k4: -2.6388839028513571e-02
   k5: 8.4123126605702321e-03
   mu: 3.0245305983229298e+02
   mv: 3.2074618594392325e+02
   u0: 4.9664001463163459e+02
   v0: 3.3119980984361649e+02
";

const CAMODOCAL_MEI: &str = "%YAML:1.0
---
model_type: MEI
camera_name: camera
image_width: 1280
image_height: 960
mirror_parameters:
   xi: 0.85
distortion_parameters:
   k1: 0
   k2: 0
   p1: 0
   p2: 0
projection_parameters:
   gamma1: 520.3
   gamma2: 519.8
   u0: 639.1
   v0: 481.0
";

#[test]
fn camodocal_models_and_bad_files() {
    let d = tempfile::tempdir().unwrap();
    let (c, f) = load_camera_with_format(&write(d.path(), "kb.yaml", CAMODOCAL_KB)).unwrap();
    assert_eq!(f, CameraFormat::Camodocal);
    assert_eq!(c, kb());
    assert_eq!(load_camera(&write(d.path(), "mei.yaml", CAMODOCAL_MEI)).unwrap(), ucm());
    // SCARAMUZZA: centre (cx, cy) and affine [[ac, ad], [ae, 1]] as they are, in (column, row) order.
    let mut sc = String::from(
        "%YAML:1.0\n---\nmodel_type: scaramuzza\ncamera_name: camera\nimage_width: 1600\nimage_height: 1600\npoly_parameters:\n",
    );
    for (i, v) in [-471.4441, 0.0, 7.356108e-04, -3.773045e-07, 5.800006e-10].iter().enumerate() {
        sc += &format!("   p{i}: {v:e}\n");
    }
    sc += "inv_poly_parameters:\n";
    let inv = [
        772.40547, 504.754051, 7.034666, 45.32718, 54.65157, 0.458049, -7.873745, 15.588713, 13.743404,
        2.968883,
    ];
    for i in 0..20 {
        sc += &format!("   p{i}: {:e}\n", inv.get(i).copied().unwrap_or(0.0));
    }
    sc += "affine_parameters:\n   ac: 1.000305\n   ad: -0.000277\n   ae: -0.000925\n   cx: 798.175741\n   cy: 794.308657\n";
    let c = load_camera(&write(d.path(), "sc.yaml", &sc)).unwrap();
    let want = CameraModel::OCam {
        cam2world: vec![-471.4441, 0.0, 7.356108e-04, -3.773045e-07, 5.800006e-10],
        world2cam: inv.to_vec(),
        centre: [798.175741, 794.308657],
        affine: [[1.000305, -0.000277], [-0.000925, 1.0]],
    };
    assert_eq!(c.model(), &want);
    let cases: [(&str, &str, &str, &[&str]); 6] = [
        (CAMODOCAL_KB, "   mu: ", "   mx: ", &["`projection_parameters.mu`", "missing"]),
        (CAMODOCAL_KB, "image_width: 960", "image_width: wide", &["`image_width`", "expected a number"]),
        (
            CAMODOCAL_KB,
            "   k3: 2.1692522970939803e-02",
            "   k3: .NaN",
            &["`projection_parameters.k3`", "not finite"],
        ),
        (CAMODOCAL_KB, "KANNALA_BRANDT", "PINHOLE", &["`model_type`", "PINHOLE", "not a fisheye model"]),
        (CAMODOCAL_MEI, "   p1: 0", "   p1: 0.002", &["`distortion_parameters`", "radial-tangential"]),
        (CAMODOCAL_MEI, "   gamma1: 520.3", "   gamma1: 0", &["`projection_parameters`", "fx", "> 0"]),
    ];
    for (base, from, to, want) in cases {
        let text = base.replacen(from, to, 1);
        assert_ne!(text, base, "{from}");
        let e = load_error("bad.yaml", &text);
        assert_names(&e, &["bad.yaml", "camodocal calibration"]);
        assert_names(&e, want);
    }
    // The OCam writer needs an inverse polynomial and at most 5 + 20 coefficients.
    let no_inv = cam(
        CameraModel::OCam {
            cam2world: vec![-300.0, 0.0, 0.001],
            world2cam: vec![],
            centre: [400.0, 300.0],
            affine: [[1.0, 0.0], [0.0, 1.0]],
        },
        [800, 600],
    );
    for f in [CameraFormat::Camodocal, CameraFormat::OCamCalib] {
        let p = d.path().join(format!("noinv-{f}"));
        let e = format!("{:#}", write_camera_as(&p, &no_inv, f).unwrap_err());
        assert_names(&e, &["inverse polynomial (world2cam)"]);
        assert!(!p.exists());
    }
}

const OCAMCALIB: &str = "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world

5 -4.714441e+02 0.000000e+00 7.356108e-04 -3.773045e-07 5.800006e-10 

#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam

10 772.405470 504.754051 7.034666 45.327180 54.651570 0.458049 -7.873745 15.588713 13.743404 2.968883 

#center: \"row\" and \"column\", starting from 0 (C convention)

794.308657 798.175741

#affine parameters \"c\", \"d\", \"e\"

1.000305 -0.000277 -0.000925

#image size: \"height\" and \"width\"

1600 1600
";

#[test]
fn ocamcalib_text_and_bad_files() {
    let d = tempfile::tempdir().unwrap();
    assert_eq!(load_camera(&write(d.path(), "calib_results.txt", OCAMCALIB)).unwrap(), ocam());
    assert_eq!(load_camera(&write(d.path(), "bom.txt", &format!("\u{feff}{OCAMCALIB}"))).unwrap(), ocam());
    // Height and width are read in that order.
    let c =
        load_camera(&write(d.path(), "wide.txt", &OCAMCALIB.replace("\n1600 1600", "\n1500 1700"))).unwrap();
    assert_eq!(c.size(), [1700, 1500]);
    let cases: [(&str, &str, &[&str]); 6] = [
        (
            "7.356108e-04",
            "abc",
            &["direct polynomial", "line 3", "expected 5 numbers after the length, found token `abc`"],
        ),
        (
            "10 772.405470",
            "x 772.405470",
            &["inverse polynomial", "expected the number of coefficients, found token `x`"],
        ),
        ("1.000305 -0.000277", "1.000305 nan", &["affine parameters", "`nan` is not finite"]),
        ("\n1600 1600", "\n1600", &["image size (height, width)", "found 1 before the end of the file"]),
        ("\n1600 1600", "\n1600 1600 7", &["unexpected token `7`"]),
        ("\n1600 1600", "\n1600.5 1600", &["image size", "1600.5"]),
    ];
    for (from, to, want) in cases {
        let text = OCAMCALIB.replacen(from, to, 1);
        assert_ne!(text, OCAMCALIB, "{from}");
        let e = load_error("bad.txt", &text);
        assert_names(&e, &["bad.txt", "OCamCalib calibration"]);
        assert_names(&e, want);
    }
}

#[test]
fn woodscape_poly_order_must_match_the_coefficients() {
    let doc = |extra: &str| {
        format!(
            r#"{{"intrinsic": {{"aspect_ratio": 1.0, "cx_offset": 3.942, "cy_offset": -3.093, "height": 966.0,
            "k1": 339.749, "k2": -31.988, "k3": 48.275, "k4": -7.201, "model": "radial_poly", "width": 1280.0{extra}}}}}"#
        )
    };
    let d = tempfile::tempdir().unwrap();
    assert_eq!(
        load_camera(&write(d.path(), "ws.json", &doc(", \"poly_order\": 4"))).unwrap().coeffs().len(),
        4
    );
    assert_eq!(load_camera(&write(d.path(), "ws.json", &doc(""))).unwrap().coeffs().len(), 4);
    let e = load_error("ws.json", &doc(", \"poly_order\": 5"));
    assert_names(
        &e,
        &["ws.json", "`intrinsic.poly_order`", "5", "4 coefficients", "`intrinsic.k5` is missing"],
    );
    let five = doc(", \"k5\": 0.5, \"poly_order\": 5");
    assert_eq!(load_camera(&write(d.path(), "ws5.json", &five)).unwrap().coeffs().len(), 5);
    let e = load_error("ws.json", &doc(", \"k5\": 0.5, \"poly_order\": 4"));
    assert_names(&e, &["`intrinsic.poly_order`", "5 coefficients"]);
    let e = load_error("ws.json", &doc(", \"poly_order\": \"four\""));
    assert_names(&e, &["`intrinsic.poly_order`", "expected a number"]);
}

#[test]
fn project_json_bad_files_for_each_model() {
    let cases: [(&str, &[&str]); 6] = [
        (
            r#"{"model": "double_sphere", "focal": [100, 100], "principal_point": [320, 240], "alpha": 0.5, "size": [640, 480]}"#,
            &["`xi`", "missing"],
        ),
        (
            r#"{"model": "ucm", "focal": [100, "a"], "principal_point": [320, 240], "xi": 0.5, "size": [640, 480]}"#,
            &["`focal[1]`", "expected a number"],
        ),
        (
            r#"{"model": "eucm", "focal": [100, 100], "principal_point": [320, 240], "alpha": 0.5, "beta": -1, "size": [640, 480]}"#,
            &["`beta`", "> 0"],
        ),
        (
            r#"{"model": "kannala_brandt", "focal": [0, 100], "principal_point": [320, 240], "k": [0, 0, 0, 0], "size": [640, 480]}"#,
            &["fx", "> 0"],
        ),
        (
            r#"{"model": "kannala_brandt", "focal": [100, 100], "principal_point": [320, 240], "k": [0, 0, 0], "size": [640, 480]}"#,
            &["`k`", "expected 4 numbers"],
        ),
        (
            r#"{"model": "ocam", "cam2world": [-300, 0, 0.001], "centre": [400, 300], "affine": [[1, 0]], "size": [800, 600]}"#,
            &["`affine`", "rows"],
        ),
    ];
    for (text, want) in cases {
        let e = load_error("bad.json", text);
        assert_names(&e, &["bad.json", "camera file"]);
        assert_names(&e, want);
    }
    let dup = r#"{"model": "ucm", "focal": [100, 100], "principal_point": [320, 240], "xi": 0.5, "xi": 0.6, "size": [640, 480]}"#;
    assert_names(
        &load_error("dup.json", dup),
        &["dup.json", "malformed JSON", "`xi` appears twice", "line 1"],
    );
    let e = load_error("bad.json", r#"{"model": "pinhole", "size": [640, 480]}"#);
    assert_names(&e, &["`model`", "radial_poly", "kannala_brandt", "double_sphere", "ucm", "eucm", "ocam"]);
}

#[test]
fn unknown_files_say_what_was_looked_for() {
    assert_names(
        &load_error("x.json", r#"{"camera": 1}"#),
        &["x.json", "neither", "`model`", "`intrinsic`", "`value0`", "`camera_matrix`"],
    );
    assert_names(
        &load_error("x.yaml", "camera: 1\n"),
        &["x.yaml", "neither", "`model_type`", "`cam0`", "`camera_matrix`"],
    );
    assert_names(&load_error("x.yaml", "a: [1, 2\n"), &["x.yaml", "not YAML", "malformed YAML"]);
    let e = format!("{:#}", load_camera(Path::new("/nonexistent/dir/cam.yaml#cam0")).unwrap_err());
    assert_names(&e, &["/nonexistent/dir/cam.yaml"]);
}

#[test]
fn empty_files_and_kalibr_entries_without_a_model() {
    assert_names(&load_error("empty.yaml", "\u{feff}\n  \n"), &["empty.yaml", "empty"]);
    let e = load_error("chain.yaml", "cam0:\n  intrinsics: [1, 2, 3, 4]\n  resolution: [640, 480]\n");
    assert_names(&e, &["chain.yaml", "Kalibr camchain", "`cam0.camera_model`", "missing"]);
}
