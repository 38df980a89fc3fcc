//! camera-info, convert-camera, fit-camera.

use crate::stdout::outln;
use anyhow::{Context, Result};
use clap::Args;
use fisheye_camera::io::{convert_camera_file, load_camera_as, robotcar, write_camera_json, CameraFormat};
use fisheye_camera::{fit_lut, Camera, FisheyeCamera};
use serde_json::{json, Map};
use std::path::{Path, PathBuf};

fn parse_format(s: &str) -> Result<CameraFormat, String> {
    s.parse::<CameraFormat>().map_err(|e| e.to_string())
}

#[derive(Args)]
pub struct CameraInfoArgs {
    /// Camera file of any supported format, auto-detected: the project's JSON, WoodScape, OpenCV
    /// FileStorage (YAML or JSON, cv2.fisheye), Kalibr camchain, Basalt, camodocal/VINS, OCamCalib
    /// calib_results.txt (`docs/formats.md` §1). `FILE#cam1` or `FILE#1` picks one camera of a
    /// multi-camera file.
    #[arg(long)]
    camera: PathBuf,
    /// Read the file as this format instead of detecting it: project, woodscape, opencv, kalibr,
    /// basalt, camodocal, ocamcalib.
    #[arg(long, value_parser = parse_format)]
    camera_format: Option<CameraFormat>,
}

/// Print what a camera file describes: format, model and parameters, size, principal point, θ_max,
/// the field of view the image covers, ρ_max and how much of the image the model can unproject.
pub fn camera_info(args: CameraInfoArgs) -> Result<()> {
    crate::stdout::print(&camera_info_text(&args.camera, args.camera_format)?)
}

/// The text `camera-info` prints for the camera file at `path`.
fn camera_info_text(path: &Path, format: Option<CameraFormat>) -> Result<String> {
    let (cam, format) = load_camera_as(path, format)?;
    Ok(format!("{}: {} ({})\n{}", path.display(), format.title(), cam.model().name(), describe_camera(&cam)))
}

#[derive(Args)]
pub struct ConvertCameraArgs {
    /// Camera file of any supported format (auto-detected; `FILE#cam1` picks one camera).
    #[arg(long)]
    camera: PathBuf,
    /// Read the input as this format instead of detecting it.
    #[arg(long, value_parser = parse_format)]
    camera_format: Option<CameraFormat>,
    /// The format to write: project, woodscape, opencv, kalibr, basalt, camodocal, ocamcalib. A
    /// model the format cannot hold exactly is refused, naming why (docs/formats.md §1).
    #[arg(long, value_parser = parse_format)]
    to: CameraFormat,
    /// Output file (written atomically; an OpenCV file ending in .json is FileStorage JSON, else YAML).
    #[arg(long)]
    out: PathBuf,
    /// No summary line; errors still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

/// Read a camera file and write the same camera in another format, exactly or not at all.
pub fn convert_camera(args: ConvertCameraArgs) -> Result<()> {
    let (cam, from) = convert_camera_file(&args.camera, args.camera_format, &args.out, args.to)?;
    if !args.quiet {
        crate::stdout::print(&format!(
            "{} ({}, {}) → {} ({})\n",
            args.camera.display(),
            from.title(),
            cam.model().name(),
            args.out.display(),
            args.to.title()
        ))?;
    }
    Ok(())
}

fn print_camera(cam: &FisheyeCamera) -> Result<()> {
    crate::stdout::print(&describe_camera(cam))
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
    let params: Vec<String> = cam.model().parameters().iter().map(|(n, v)| format!("{n} = {v}")).collect();
    let rho_max = cam.rho_max();
    [
        format!("  model:            {} ({})", cam.model().name(), cam.model().title()),
        format!("  parameters:       {}", params.join(", ")),
        format!("  size:             {w} x {h} px"),
        format!("  principal point:  ({cx:.4}, {cy:.4}) px"),
        format!("  aspect ratio:     {}", cam.aspect_ratio()),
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
        if rho_max.is_finite() {
            format!("  rho_max:          {rho_max:.3} px (largest valid radius along +x)")
        } else {
            "  rho_max:          unbounded (every radius is valid)".to_string()
        },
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
        outln!("fit of `{}` ({} LUT entries):", report.camera, report.entries_used)?;
        outln!("  residual:        RMS {:.3e} px, max {:.3e} px", report.rms_px, report.max_px)?;
        outln!(
            "  theta covered:   [{:.4}, {:.4}] rad ([{:.2}, {:.2}] deg)",
            report.theta_range_rad[0],
            report.theta_range_rad[1],
            report.theta_range_deg[0],
            report.theta_range_deg[1]
        )?;
        let pt = |p: [f64; 2]| format!("({:.4}, {:.4})", p[0], p[1]);
        outln!(
            "  distorted pp:    {} -> {} (moved {:.4} px)",
            pt(report.distorted_principal_point_initial),
            pt(report.distorted_principal_point),
            report.distorted_principal_point_shift_px
        )?;
        outln!(
            "  undistorted pp:  {} -> {} (moved {:.4} px)",
            pt(report.undistorted_principal_point_initial),
            pt(report.undistorted_principal_point),
            report.undistorted_principal_point_shift_px
        )?;
        outln!("  iterations:      {}", report.iterations)?;
        print_camera(&cam)?;
    }
    let mut extra = Map::new();
    extra.insert("source".into(), json!(format!("RobotCar SDK LUT fit of {}", args.camera)));
    extra.insert("fit_report".into(), serde_json::to_value(&report)?);
    write_camera_json(&args.out, &cam, &extra).with_context(|| format!("writing {}", args.out.display()))?;
    if !args.quiet {
        outln!("wrote {}", args.out.display())?;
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
        camera_info(CameraInfoArgs { camera: out, camera_format: None }).unwrap();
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
        let text = camera_info_text(&path, None).unwrap();
        assert!(!text.contains("360.0"), "{text}");
        let cam = load_camera_as(&path, None).unwrap().0;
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
    fn convert_camera_writes_an_exact_copy_or_nothing() {
        let d = tempfile::tempdir().unwrap();
        let kb = FisheyeCamera::from_model(
            fisheye_camera::CameraModel::KannalaBrandt {
                focal: [302.5, 320.7],
                principal_point: [496.6, 331.2],
                skew: 0.0,
                k: [-0.0437, 0.0217, -0.0264, 0.0084],
            },
            [960, 640],
        )
        .unwrap();
        let src = d.path().join("kb.json");
        write_camera_json(&src, &kb, &Map::new()).unwrap();
        let text = camera_info_text(&src, None).unwrap();
        assert!(text.contains("model:            kannala_brandt") && text.contains("k4 = 0.0084"), "{text}");
        let args = |to: CameraFormat, out: &str| ConvertCameraArgs {
            camera: src.clone(),
            camera_format: None,
            to,
            out: d.path().join(out),
            quiet: true,
        };
        for (to, out) in [
            (CameraFormat::OpenCv, "kb.yaml"),
            (CameraFormat::Kalibr, "camchain.yaml"),
            (CameraFormat::Basalt, "basalt.json"),
        ] {
            convert_camera(args(to, out)).unwrap();
            let (back, format) = load_camera_as(&d.path().join(out), None).unwrap();
            assert_eq!((back.model().name(), format), ("kannala_brandt", to));
            kb.check_same_rays(&back).unwrap();
        }
        // A Kannala–Brandt camera has no OCamCalib form: refused, naming why, nothing written.
        let e = format!("{:#}", convert_camera(args(CameraFormat::OCamCalib, "x.txt")).unwrap_err());
        assert!(e.contains("OCamCalib"), "{e}");
        assert!(!d.path().join("x.txt").exists());
        // Two different cameras are told apart.
        let other = kb.resized([961, 640]).unwrap().cropped([1, 0], [960, 640]).unwrap();
        assert!(kb.check_same_rays(&other).is_err());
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
