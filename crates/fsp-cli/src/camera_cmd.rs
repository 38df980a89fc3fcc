//! camera-info, fit-camera.

use anyhow::{Context, Result};
use clap::Args;
use fisheye_camera::io::{load_camera_with_format, robotcar, write_camera_json, CameraFormat};
use fisheye_camera::{fit_lut, Camera, FisheyeCamera};
use serde_json::{json, Map};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct CameraInfoArgs {
    /// Camera file: the project's camera JSON or a WoodScape calibration JSON (auto-detected).
    #[arg(long)]
    camera: PathBuf,
}

/// Print what a camera file describes: size, principal point, coefficients, θ_max, the field of view
/// the image covers, ρ_max and how much of the image the model can unproject.
pub fn camera_info(args: CameraInfoArgs) -> Result<()> {
    print!("{}", camera_info_text(&args.camera)?);
    Ok(())
}

/// The text `camera-info` prints for the camera file at `path`.
fn camera_info_text(path: &Path) -> Result<String> {
    let (cam, format) = load_camera_with_format(path)?;
    let kind = match format {
        CameraFormat::Project => "camera file (radial_poly)",
        CameraFormat::WoodScape => "WoodScape calibration",
    };
    Ok(format!("{}: {kind}\n{}", path.display(), describe_camera(&cam)))
}

fn print_camera(cam: &FisheyeCamera) {
    print!("{}", describe_camera(cam));
}

/// The camera's lines of `camera-info` (and of `fit-camera`'s report).
fn describe_camera(cam: &FisheyeCamera) -> String {
    let [w, h] = cam.size();
    let [cx, cy] = cam.principal_point();
    // The field of view of the image's valid pixels (`docs/conventions.md` §2), not the model's 2·θ_max.
    let fov = cam.field_of_view();
    let deg = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3} deg"));
    let corners =
        [[0.0, 0.0], [w as f64 - 1.0, 0.0], [0.0, h as f64 - 1.0], [w as f64 - 1.0, h as f64 - 1.0]];
    let valid: Vec<&str> =
        corners.iter().map(|&c| if cam.unproject(c).is_some() { "valid" } else { "invalid" }).collect();
    [
        format!("  size:             {w} x {h} px"),
        format!("  principal point:  ({cx:.4}, {cy:.4}) px"),
        format!("  aspect ratio:     {}", cam.aspect_ratio()),
        format!("  coefficients:     {:?} (px / rad^i, k1 first)", cam.coeffs()),
        format!("  theta_max:        {:.6} rad ({:.3} deg)", cam.theta_max(), cam.theta_max().to_degrees()),
        format!(
            "  field of view:    horizontal {}, vertical {}, diagonal {} {}",
            deg(fov.horizontal_deg),
            deg(fov.vertical_deg),
            deg(fov.diagonal_deg),
            "(valid pixels, lines through the principal point)"
        ),
        format!(
            "  max off-axis:     {} (largest angle of a valid pixel from the optical axis)",
            deg(fov.max_off_axis_deg)
        ),
        format!("  rho_max:          {:.3} px", cam.rho_max()),
        format!("  valid pixels:     {:.4} %", 100.0 * cam.valid_pixel_fraction()),
        format!("  corner pixels:    {} (top-left, top-right, bottom-left, bottom-right)", valid.join(", ")),
    ]
    .iter()
    .map(|l| format!("{l}\n"))
    .collect()
}

#[derive(Args)]
pub struct FitCameraArgs {
    /// RobotCar SDK `models/` folder holding `<camera>.txt` and `<camera>_distortion_lut.bin`.
    #[arg(long)]
    models: PathBuf,
    /// Camera name in that folder, e.g. mono_left, mono_right, mono_rear.
    #[arg(long)]
    camera: String,
    /// Output camera JSON (the project's format, with the fit report as an extra field).
    #[arg(long)]
    out: PathBuf,
    /// Image size WIDTHxHEIGHT; default from the camera name (mono_*: 1024x1024, stereo_*: 1280x960).
    #[arg(long, value_parser = crate::size::parse_camera_size)]
    size: Option<[u32; 2]>,
    /// No summary lines; errors still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

/// Fit the radial polynomial to a RobotCar LUT, print the report and write the camera file.
pub fn fit_camera(args: FitCameraArgs) -> Result<()> {
    let model = robotcar::read_models(&args.models, &args.camera, args.size)?;
    let (cam, report) = fit_lut(&model)?;
    if !args.quiet {
        println!("fit of `{}` ({} LUT entries):", report.camera, report.entries_used);
        println!("  residual:        RMS {:.3e} px, max {:.3e} px", report.rms_px, report.max_px);
        println!(
            "  theta covered:   [{:.4}, {:.4}] rad ([{:.2}, {:.2}] deg)",
            report.theta_range_rad[0],
            report.theta_range_rad[1],
            report.theta_range_deg[0],
            report.theta_range_deg[1]
        );
        let pt = |p: [f64; 2]| format!("({:.4}, {:.4})", p[0], p[1]);
        println!(
            "  distorted pp:    {} -> {} (moved {:.4} px)",
            pt(report.distorted_principal_point_initial),
            pt(report.distorted_principal_point),
            report.distorted_principal_point_shift_px
        );
        println!(
            "  undistorted pp:  {} -> {} (moved {:.4} px)",
            pt(report.undistorted_principal_point_initial),
            pt(report.undistorted_principal_point),
            report.undistorted_principal_point_shift_px
        );
        println!("  iterations:      {}", report.iterations);
        print_camera(&cam);
    }
    let mut extra = Map::new();
    extra.insert("source".into(), json!(format!("RobotCar SDK LUT fit of {}", args.camera)));
    extra.insert("fit_report".into(), serde_json::to_value(&report)?);
    write_camera_json(&args.out, &cam, &extra).with_context(|| format!("writing {}", args.out.display()))?;
    if !args.quiet {
        println!("wrote {}", args.out.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use fisheye_camera::io::read_camera_json;
    use fisheye_camera::PinholeCamera;

    fn args(models: &std::path::Path, out: &std::path::Path) -> FitCameraArgs {
        FitCameraArgs {
            models: models.to_path_buf(),
            camera: "mono_left".into(),
            out: out.to_path_buf(),
            size: Some([256, 256]),
            quiet: true,
        }
    }

    #[test]
    fn fit_camera_writes_camera_file_with_report_and_camera_info_reads_it() {
        let d = tempfile::tempdir().unwrap();
        let truth = FisheyeCamera::new(&[88.0, -4.5, 6.75, -1.0], [128.6, 126.9], 1.0, [256, 256]).unwrap();
        let pinhole = PinholeCamera::new([100.0, 100.0], [125.8, 126.6], [256, 256]).unwrap();
        robotcar::write_models(d.path(), "mono_left", &truth, &pinhole).unwrap();
        let out = d.path().join("out").join("cam.json");
        fit_camera(args(d.path(), &out)).unwrap();
        let cam = read_camera_json(&out).unwrap();
        for (a, b) in cam.coeffs().iter().zip(truth.coeffs()) {
            assert!((a - b).abs() < 1e-4 * b.abs().max(1.0), "{:?}", cam.coeffs());
        }
        let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert!(doc["fit_report"]["rms_px"].as_f64().unwrap() < 0.05);
        camera_info(CameraInfoArgs { camera: out }).unwrap();
    }

    /// A WoodScape-like camera (made-up numbers, θ_max = π) in the project's camera JSON: the model's
    /// range 2·θ_max is 360°, the image covers about 190° across; camera-info prints the latter.
    #[test]
    fn camera_info_prints_the_image_field_of_view_not_360() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("front_like.json");
        let doc = json!({
            "model": "radial_poly",
            "coefficients": [331.5, -24.0, 41.0, -6.5],
            "principal_point": [642.25, 478.375],
            "aspect_ratio": 1.0,
            "size": [1280, 966],
        });
        std::fs::write(&path, doc.to_string()).unwrap();
        let text = camera_info_text(&path).unwrap();
        assert!(!text.contains("360.0"), "{text}");
        let cam = load_camera_with_format(&path).unwrap().0;
        assert!((cam.fov_deg() - 360.0).abs() < 1e-9, "the model's range is the whole sphere");
        // "  field of view:    horizontal H deg, vertical V deg, diagonal D deg (…)"
        let line =
            text.lines().find(|l| l.trim_start().starts_with("field of view:")).expect("field of view line");
        let value = |name: &str| -> f64 {
            let rest = &line[line.find(name).unwrap_or_else(|| panic!("{name} in `{line}`")) + name.len()..];
            rest.split_whitespace().next().unwrap().parse().unwrap()
        };
        let (h, v, diag) = (value("horizontal "), value("vertical "), value("diagonal "));
        assert!((180.0..200.0).contains(&h) && v < h && diag > h && diag < 360.0, "{line}");
        let fov = cam.field_of_view();
        assert!((h - fov.horizontal_deg.unwrap()).abs() < 1e-3, "{line}");
        assert!(
            text.contains("max off-axis:") && text.contains("corner pixels:    valid, valid, valid, valid"),
            "{text}"
        );
    }

    #[test]
    fn fit_camera_bad_input_writes_nothing() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("cam.json");
        let pinhole = PinholeCamera::new([100.0, 100.0], [125.8, 126.6], [256, 256]).unwrap();
        robotcar::write_intrinsics(&robotcar::intrinsics_path(d.path(), "mono_left"), &pinhole).unwrap();
        std::fs::write(robotcar::lut_path(d.path(), "mono_left"), [0u8; 100]).unwrap();
        let e = format!("{:#}", fit_camera(args(d.path(), &out)).unwrap_err());
        assert!(e.contains("mono_left_distortion_lut.bin") && e.contains("file size"), "{e}");
        assert!(!out.exists());
    }
}
