//! RobotCar models folder: LUT files in the SDK's binary format, and the model fit recovering a known
//! fisheye camera from them.

mod common;

use fisheye_camera::io::robotcar::{
    lut_path, read_distortion_lut, read_intrinsics, read_models, synthesize_lut, write_distortion_lut,
    write_intrinsics, write_models, DistortionLut, RobotCarModel,
};
use fisheye_camera::{fit_lut, Camera, FisheyeCamera, PinholeCamera};
use std::path::Path;

/// Our own fisheye for a 1024×1024 RobotCar-like camera (θ_max = π).
fn known_fisheye() -> FisheyeCamera {
    FisheyeCamera::new(&[352.0, -18.5, 27.0, -4.25], [514.6, 507.3], 1.0, [1024, 1024]).unwrap()
}

/// f = 400 and a principal point of the magnitude of the SDK's mono cameras (our own numbers).
fn own_pinhole() -> PinholeCamera {
    PinholeCamera::new([400.0, 400.0], [503.25, 506.75], [1024, 1024]).unwrap()
}

fn assert_recovers(truth: &FisheyeCamera, fitted: &FisheyeCamera, report: &fisheye_camera::FitReport) {
    assert!(report.rms_px <= 0.05, "RMS {} px", report.rms_px);
    assert!(report.max_px <= 0.05, "max {} px", report.max_px);
    for (a, b) in fitted.coeffs().iter().zip(truth.coeffs()) {
        assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "{:?} vs {:?}", fitted.coeffs(), truth.coeffs());
    }
    let (p, q) = (fitted.principal_point(), truth.principal_point());
    assert!((p[0] - q[0]).abs() < 1e-4 && (p[1] - q[1]).abs() < 1e-4, "{p:?} vs {q:?}");
    assert_eq!(fitted.size(), truth.size());
    assert_eq!(fitted.aspect_ratio(), 1.0);
}

fn fit_from_folder(pinhole: &PinholeCamera) {
    let d = tempfile::tempdir().unwrap();
    let truth = known_fisheye();
    write_models(d.path(), "mono_left", &truth, pinhole).unwrap();
    assert_eq!(std::fs::metadata(lut_path(d.path(), "mono_left")).unwrap().len(), 2 * 8 * 1024 * 1024);
    let model = read_models(d.path(), "mono_left", None).unwrap();
    assert_eq!(model.pinhole, *pinhole);
    let (fitted, report) = fit_lut(&model).unwrap();
    assert_recovers(&truth, &fitted, &report);
    assert!(report.undistorted_principal_point_shift_px < 1e-4, "{report:?}");
    // The pinhole's corners are ~61° off-axis.
    assert!(report.theta_range_rad[0] < 0.01 && report.theta_range_deg[1] > 60.0, "{report:?}");
    serde_json::to_string(&report).unwrap();
}

#[test]
fn lut_file_in_sdk_format_fit_recovers_model() {
    fit_from_folder(&own_pinhole());
}

#[test]
fn fit_recovers_model_with_robotcar_intrinsics() {
    let Some(path) = common::fixture("robotcar/mono_left.txt") else { return };
    fit_from_folder(&read_intrinsics(&path, [1024, 1024]).unwrap());
}

/// The SDK does not say whether its principal point is 0- or 1-based: a LUT made with the pinhole
/// shifted by (1, 1) must be explained by moving the undistorted principal point by √2.
#[test]
fn fit_refines_an_off_by_one_undistorted_principal_point() {
    let truth = known_fisheye();
    let stated = own_pinhole();
    let mut shifted = stated.clone();
    shifted.principal_point = [stated.principal_point[0] + 1.0, stated.principal_point[1] + 1.0];
    let lut = synthesize_lut(&truth, &shifted).unwrap().resample_every(2);
    let model = RobotCarModel { name: "mono_rear".into(), pinhole: stated.clone(), lut };
    let (fitted, report) = fit_lut(&model).unwrap();
    assert_recovers(&truth, &fitted, &report);
    assert!((report.undistorted_principal_point_shift_px - 2f64.sqrt()).abs() < 1e-4, "{report:?}");
}

trait Resample {
    fn resample_every(self, step: usize) -> Self;
}

impl Resample for DistortionLut {
    /// Keep the full size but invalidate (NaN) all entries except every `step`-th row and column:
    /// the fit must skip non-finite entries.
    fn resample_every(mut self, step: usize) -> Self {
        let w = self.size[0] as usize;
        for i in 0..self.x.len() {
            if !(i % w).is_multiple_of(step) || !(i / w).is_multiple_of(step) {
                self.x[i] = f64::NAN;
                self.y[i] = f64::NAN;
            }
        }
        self
    }
}

/// A small LUT of a radial map with an arbitrary ρ(θ) (which need not be a valid camera).
fn radial_lut(rho: impl Fn(f64) -> f64) -> RobotCarModel {
    let pinhole = PinholeCamera::new([50.0, 50.0], [63.5, 64.25], [128, 128]).unwrap();
    let (mut x, mut y) = (vec![], vec![]);
    for row in 0..128 {
        for col in 0..128 {
            let (a, b) = ((col as f64 - 63.5) / 50.0, (row as f64 - 64.25) / 50.0);
            let r = a.hypot(b);
            let g = if r == 0.0 { 0.0 } else { rho(r.atan()) / r };
            x.push(62.0 + g * a);
            y.push(65.0 + g * b);
        }
    }
    RobotCarModel { name: "mono_right".into(), pinhole, lut: DistortionLut { size: [128, 128], x, y } }
}

#[test]
fn fit_of_small_radial_lut_is_exact() {
    let (cam, rep) =
        fit_lut(&radial_lut(|t| 40.0 * t - 2.0 * t * t + 3.0 * t.powi(3) - 0.5 * t.powi(4))).unwrap();
    assert!(rep.rms_px < 1e-6, "{rep:?}");
    assert!((cam.coeffs()[0] - 40.0).abs() < 1e-5 && (cam.coeffs()[3] + 0.5).abs() < 1e-5, "{rep:?}");
    assert_eq!(cam.principal_point().map(|v| (v * 1e6).round() / 1e6), [62.0, 65.0]);
}

#[test]
fn non_invertible_fit_is_an_error() {
    // ρ decreasing in θ (points mirrored through the centre): k1 < 0.
    let e = format!("{:#}", fit_lut(&radial_lut(|t| -40.0 * t)).unwrap_err());
    assert!(e.contains("mono_right") && e.contains("k1"), "{e}");
    // p' = 40 − 120θ² vanishes at θ ≈ 0.577 < the data's θ_max ≈ 1.07 rad.
    let e = format!("{:#}", fit_lut(&radial_lut(|t| 40.0 * t - 40.0 * t.powi(3))).unwrap_err());
    assert!(e.contains("mono_right") && e.contains("not monotone"), "{e}");
}

fn err_of<T: std::fmt::Debug>(r: anyhow::Result<T>) -> String {
    format!("{:#}", r.unwrap_err())
}

#[test]
fn bad_models_folders_are_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    // Missing files.
    assert!(err_of(read_models(dir, "mono_left", None)).contains("mono_left.txt"));
    // Unknown camera without a size.
    assert!(err_of(read_models(dir, "fisheye_x", None)).contains("unknown image size"));
    // Intrinsics: malformed, non-finite, too short, empty.
    for (text, want) in [
        ("400 400 abc 500\n", "`cx`"),
        ("400 400 500 inf\n", "`cy`"),
        ("400 400 500\n", "expected 4 numbers"),
        ("", "empty"),
        ("-400 400 500 500\n", "focal"),
    ] {
        let p = dir.join("mono_left.txt");
        std::fs::write(&p, text).unwrap();
        let e = err_of(read_intrinsics(&p, [1024, 1024]));
        assert!(e.contains("mono_left.txt") && e.contains(want), "`{text}` gave `{e}`");
    }
    // LUT: wrong size, NaN and inf.
    let pinhole = PinholeCamera::new([20.0, 20.0], [7.5, 7.5], [16, 16]).unwrap();
    let cam = FisheyeCamera::new(&[20.0, -1.0], [7.0, 8.0], 1.0, [16, 16]).unwrap();
    let mut lut = synthesize_lut(&cam, &pinhole).unwrap();
    let p = dir.join("mono_left_distortion_lut.bin");
    write_distortion_lut(&p, &lut).unwrap();
    assert_eq!(read_distortion_lut(&p, [16, 16]).unwrap(), lut);
    let e = err_of(read_distortion_lut(&p, [16, 17]));
    assert!(
        e.contains("mono_left_distortion_lut.bin") && e.contains("file size") && e.contains("4096 bytes"),
        "{e}"
    );
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 8]).unwrap();
    assert!(err_of(read_distortion_lut(&p, [16, 16])).contains("found 4088 bytes"));
    lut.y[3 * 16 + 5] = f64::NAN;
    write_distortion_lut(&p, &lut).unwrap();
    let e = err_of(read_distortion_lut(&p, [16, 16]));
    assert!(
        e.contains("mono_left_distortion_lut.bin") && e.contains("distorted y of undistorted pixel (5, 3)"),
        "{e}"
    );
    lut.y[3 * 16 + 5] = 1.0;
    lut.x[0] = f64::INFINITY;
    write_distortion_lut(&p, &lut).unwrap();
    assert!(err_of(read_distortion_lut(&p, [16, 16])).contains("distorted x of undistorted pixel (0, 0)"));
    let missing = Path::new("/nonexistent/mono_left_distortion_lut.bin");
    assert!(err_of(read_distortion_lut(missing, [16, 16])).contains("mono_left_distortion_lut.bin"));
}

#[test]
fn lut_maps_undistorted_to_distorted() {
    // Hand check of the direction and indexing: entry row·W + col is the fisheye projection of the
    // pinhole ray through undistorted pixel (col, row).
    let pinhole = PinholeCamera::new([20.0, 25.0], [7.5, 8.5], [16, 12]).unwrap();
    let cam = FisheyeCamera::new(&[20.0, -1.0], [7.0, 6.0], 1.0, [16, 12]).unwrap();
    let lut = synthesize_lut(&cam, &pinhole).unwrap();
    let (col, row) = (13u32, 2u32);
    let ray = [(col as f64 - 7.5) / 20.0, (row as f64 - 8.5) / 25.0, 1.0];
    let want = cam.project(ray).unwrap();
    let got = [lut.x[(row * 16 + col) as usize], lut.y[(row * 16 + col) as usize]];
    assert!((got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12);
    assert_eq!(lut.at(col, row), got);
    // The principal point of the undistorted image maps to the distorted principal point.
    let c = lut.interpolate([7.5, 8.5]).unwrap();
    assert!((c[0] - 7.0).abs() < 0.05 && (c[1] - 6.0).abs() < 0.05, "{c:?}");
}

#[test]
fn intrinsics_file_round_trip() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("mono_left.txt");
    let pinhole = PinholeCamera::new([400.0, 401.5], [500.107605, 511.461426], [1024, 1024]).unwrap();
    write_intrinsics(&p, &pinhole).unwrap();
    assert_eq!(std::fs::read_to_string(&p).unwrap().lines().count(), 5);
    assert_eq!(read_intrinsics(&p, [1024, 1024]).unwrap(), pinhole);
}
