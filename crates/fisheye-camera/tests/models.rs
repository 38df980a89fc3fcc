//! Every camera model against an independent implementation written here from its published
//! equations (OpenCV's fisheye documentation, Kannala & Brandt 2006, Usenko et al. 2018 for the Double
//! Sphere, Mei 2007 for the unified model, Khomutenko et al. 2016 for EUCM, OCamCalib's
//! `cam2world`/`world2cam`), the exact round trips, and the validity boundary on both sides.

use fisheye_camera::{Camera, CameraModel, FisheyeCamera};
use std::f64::consts::PI;

/// Made-up calibrations of the magnitudes real ones have, each model at least twice (both branches
/// of α where the model has them, skew, an affine OCam).
fn cameras() -> Vec<(&'static str, FisheyeCamera)> {
    let size = [1280, 960];
    let m = |model: CameraModel| FisheyeCamera::from_model(model, size).unwrap();
    vec![
        (
            "kb",
            m(CameraModel::KannalaBrandt {
                focal: [352.1, 351.4],
                principal_point: [641.7, 479.2],
                skew: 0.0,
                k: [-0.0437, 0.0217, -0.0264, 0.0084],
            }),
        ),
        (
            "kb-skew",
            m(CameraModel::KannalaBrandt {
                focal: [302.5, 320.7],
                principal_point: [630.6, 471.2],
                skew: 0.0031,
                k: [0.012, -0.004, 0.0011, -0.0002],
            }),
        ),
        (
            "ds-a>0.5",
            m(CameraModel::DoubleSphere {
                focal: [245.1, 243.6],
                principal_point: [637.7, 471.5],
                xi: -0.0224,
                alpha: 0.5629,
            }),
        ),
        (
            "ds-a<0.5",
            m(CameraModel::DoubleSphere {
                focal: [310.0, 309.0],
                principal_point: [640.2, 480.9],
                xi: 0.3,
                alpha: 0.4,
            }),
        ),
        ("ucm", m(CameraModel::Unified { focal: [520.3, 519.8], principal_point: [639.1, 481.0], xi: 0.85 })),
        (
            "ucm-xi>1",
            m(CameraModel::Unified { focal: [700.0, 701.0], principal_point: [640.0, 480.0], xi: 1.6 }),
        ),
        (
            "eucm",
            m(CameraModel::ExtendedUnified {
                focal: [230.0, 229.5],
                principal_point: [640.5, 479.5],
                alpha: 0.62,
                beta: 1.08,
            }),
        ),
        (
            "eucm-a<0.5",
            m(CameraModel::ExtendedUnified {
                focal: [300.0, 300.0],
                principal_point: [641.0, 478.0],
                alpha: 0.35,
                beta: 0.9,
            }),
        ),
        (
            "ocam",
            m(CameraModel::ocam_from_file(
                vec![-301.2, 0.0, 5.61e-4, -2.9e-7, 4.4e-10],
                vec![],
                [479.3, 640.8],
                [1.0003, -0.00028, -0.00093],
            )),
        ),
    ]
}

/// Directions over the model's whole valid field: θ from 0 to `θ_max − margin`, every azimuth.
fn directions(theta_max: f64, margin: f64) -> Vec<[f64; 3]> {
    let top = (theta_max - margin).min(PI - margin);
    let mut out = vec![[0.0, 0.0, 1.0]];
    for i in 1..=60 {
        let t = top * i as f64 / 60.0;
        for j in 0..48 {
            let p = 2.0 * PI * j as f64 / 48.0 + 0.013;
            out.push([t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]);
        }
    }
    out
}

fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    let n = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    // atan2 is scale-free: no need to normalise either vector
    n(c).atan2(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
}

/// The published projection of each model, written independently of the library.
fn reference_project(model: &CameraModel, p: [f64; 3]) -> [f64; 2] {
    let [x, y, z] = p;
    match model {
        CameraModel::KannalaBrandt { focal: [fx, fy], principal_point: [cx, cy], skew, k } => {
            // OpenCV's fisheye documentation: a = x/z, b = y/z, r² = a² + b², θ = atan(r) — for
            // z > 0; Kannala–Brandt's θ = angle from the axis continues it beyond 90°.
            let r = (x * x + y * y).sqrt();
            let theta = if z > 0.0 { (r / z).atan() } else { PI / 2.0 + (-z / r).atan() };
            let t2 = theta * theta;
            let td = theta * (1.0 + k[0] * t2 + k[1] * t2 * t2 + k[2] * t2.powi(3) + k[3] * t2.powi(4));
            let (xd, yd) = if r == 0.0 { (0.0, 0.0) } else { (td * x / r, td * y / r) };
            [fx * (xd + skew * yd) + cx, fy * yd + cy]
        }
        CameraModel::DoubleSphere { focal: [fx, fy], principal_point: [cx, cy], xi, alpha } => {
            // Usenko et al. (2018), eq. (40)–(42).
            let d1 = (x * x + y * y + z * z).sqrt();
            let d2 = (x * x + y * y + (xi * d1 + z).powi(2)).sqrt();
            let den = alpha * d2 + (1.0 - alpha) * (xi * d1 + z);
            [fx * x / den + cx, fy * y / den + cy]
        }
        CameraModel::Unified { focal: [fx, fy], principal_point: [cx, cy], xi } => {
            // Mei & Rives (2007): the point on the unit sphere, seen from (0, 0, −ξ).
            let d = (x * x + y * y + z * z).sqrt();
            let (xs, ys, zs) = (x / d, y / d, z / d);
            [fx * xs / (zs + xi) + cx, fy * ys / (zs + xi) + cy]
        }
        CameraModel::ExtendedUnified { focal: [fx, fy], principal_point: [cx, cy], alpha, beta } => {
            // Khomutenko, Garcia, Martinet (2016), eq. (5)–(6).
            let rho = (beta * (x * x + y * y) + z * z).sqrt();
            let den = alpha * rho + (1.0 - alpha) * z;
            [fx * x / den + cx, fy * y / den + cy]
        }
        CameraModel::OCam { .. } => unreachable!("OCam is checked against cam2world"),
        CameraModel::RadialPoly { .. } => unreachable!(),
    }
}

#[test]
fn each_projection_matches_its_published_equations_to_a_micro_pixel() {
    for (name, cam) in cameras() {
        if matches!(cam.model(), CameraModel::OCam { .. }) {
            continue;
        }
        let mut worst: f64 = 0.0;
        for d in directions(cam.theta_max(), 1e-3) {
            let got = cam.project(d).unwrap_or_else(|| panic!("{name}: {d:?} inside θ_max does not project"));
            let want = reference_project(cam.model(), d);
            worst = worst.max((got[0] - want[0]).hypot(got[1] - want[1]));
        }
        assert!(worst <= 1e-6, "{name}: worst projection difference {worst:e} px");
    }
}

/// OCamCalib's `cam2world` (ocam_functions.c) in its own axes: `point2D = (row, col)`.
fn ocam_cam2world(pol: &[f64], centre_rc: [f64; 2], cde: [f64; 3], p: [f64; 2]) -> [f64; 3] {
    let [c, d, e] = cde;
    let invdet = 1.0 / (c - d * e);
    let xp = invdet * ((p[0] - centre_rc[0]) - d * (p[1] - centre_rc[1]));
    let yp = invdet * (-e * (p[0] - centre_rc[0]) + c * (p[1] - centre_rc[1]));
    let r = (xp * xp + yp * yp).sqrt();
    let zp = pol.iter().rev().fold(0.0, |acc, a| acc * r + a);
    let n = (xp * xp + yp * yp + zp * zp).sqrt();
    [xp / n, yp / n, zp / n]
}

/// OCamCalib's `world2cam` with its inverse polynomial, in its own axes; returns (row, col).
fn ocam_world2cam(invpol: &[f64], centre_rc: [f64; 2], cde: [f64; 3], p: [f64; 3]) -> [f64; 2] {
    let [c, d, e] = cde;
    let norm = (p[0] * p[0] + p[1] * p[1]).sqrt();
    let theta = (p[2] / norm).atan();
    let rho = invpol.iter().rev().fold(0.0, |acc, a| acc * theta + a);
    let (x, y) = (p[0] / norm * rho, p[1] / norm * rho);
    [x * c + y * d + centre_rc[0], x * e + y + centre_rc[1]]
}

#[test]
fn ocam_follows_cam2world_exactly_and_world2cam_within_its_fit() {
    let pol = vec![-301.2, 0.0, 5.61e-4, -2.9e-7, 4.4e-10];
    let (centre, cde) = ([479.3, 640.8], [1.0003, -0.00028, -0.00093]);
    let cam =
        FisheyeCamera::from_model(CameraModel::ocam_from_file(pol.clone(), vec![], centre, cde), [1280, 960])
            .unwrap();
    // OCamCalib's frame: x = row (down), y = column (right), z backwards; ours: (y_o, x_o, −z_o).
    let to_ours = |r: [f64; 3]| [r[1], r[0], -r[2]];
    let mut worst: f64 = 0.0;
    for row in (0..960).step_by(37) {
        for col in (0..1280).step_by(41) {
            let px = [col as f64, row as f64];
            let Some(ours) = cam.unproject(px) else { continue };
            let want = to_ours(ocam_cam2world(&pol, centre, cde, [px[1], px[0]]));
            worst = worst.max(angle(ours, want));
        }
    }
    assert!(worst <= 1e-12, "cam2world differs by {worst:e} rad");

    // world2cam's inverse polynomial is OCamCalib's approximation of the exact inverse: fit one here
    // (as OCamCalib does, least squares in t = θ − π/2) and check the exact projection agrees with
    // it within the fit's own residual.
    let ts: Vec<f64> = (0..400).map(|i| -PI / 2.0 + 1.9 * i as f64 / 399.0).collect();
    let rhos: Vec<f64> = ts
        .iter()
        .map(|&t| {
            let theta = t + PI / 2.0;
            let p = cam.project([theta.sin(), 0.0, theta.cos()]).unwrap();
            let (dx, dy) = (p[0] - cam.principal_point()[0], p[1] - cam.principal_point()[1]);
            // the sensor radius: undo the (almost identity) affine matrix along this direction
            (dx * dx + dy * dy).sqrt() / cde[2].hypot(1.0).max(1.0)
        })
        .collect();
    let deg = 12;
    let a = nalgebra::DMatrix::from_fn(ts.len(), deg + 1, |i, j| ts[i].powi(j as i32));
    let b = nalgebra::DVector::from_vec(rhos.clone());
    let inv = a.clone().svd(true, true).solve(&b, 1e-14).unwrap();
    let invpol: Vec<f64> = inv.iter().copied().collect();
    let fit_residual = (a * &inv - b).amax();
    let mut worst: f64 = 0.0;
    for d in directions(1.9, 0.0).into_iter().skip(1) {
        let ours = cam.project(d).unwrap();
        let w = ocam_world2cam(&invpol, centre, cde, [d[1], d[0], -d[2]]);
        worst = worst.max((ours[0] - w[1]).hypot(ours[1] - w[0]));
    }
    assert!(
        worst <= 10.0 * fit_residual + 2e-3,
        "world2cam differs by {worst} px (fit residual {fit_residual})"
    );
}

#[test]
fn unprojection_inverts_projection_to_a_nano_radian_over_the_valid_field() {
    for (name, cam) in cameras() {
        let mut worst: f64 = 0.0;
        for d in directions(cam.theta_max(), 1e-4) {
            let px = cam.project(d).unwrap();
            let back =
                cam.unproject(px).unwrap_or_else(|| panic!("{name}: {px:?} of {d:?} does not unproject"));
            worst = worst.max(angle(d, back));
            let n = (back[0] * back[0] + back[1] * back[1] + back[2] * back[2]).sqrt();
            assert!((n - 1.0).abs() < 1e-12, "{name}: ray norm {n}");
        }
        assert!(worst <= 1e-9, "{name}: round trip {worst:e} rad");
    }
}

#[test]
fn projection_inverts_unprojection_on_every_valid_pixel_of_a_grid() {
    for (name, cam) in cameras() {
        let mut worst: f64 = 0.0;
        let mut valid = 0;
        for row in (0..960).step_by(23) {
            for col in (0..1280).step_by(29) {
                let px = [col as f64 + 0.25, row as f64 - 0.125];
                let Some(ray) = cam.unproject(px) else { continue };
                valid += 1;
                let back =
                    cam.project(ray).unwrap_or_else(|| panic!("{name}: ray of {px:?} does not project"));
                worst = worst.max((back[0] - px[0]).hypot(back[1] - px[1]));
            }
        }
        assert!(valid > 500, "{name}: only {valid} valid pixels");
        assert!(worst <= 1e-6, "{name}: pixel round trip {worst:e} px");
    }
}

#[test]
fn the_validity_boundary_holds_on_both_sides() {
    for (name, cam) in cameras() {
        let tm = cam.theta_max();
        assert!(tm > 1.0 && tm <= PI, "{name}: θ_max {tm}");
        for phi in [0.1, 1.3, 2.9, 4.4] {
            let ray = |t: f64| [t.sin() * f64::cos(phi), t.sin() * f64::sin(phi), t.cos()];
            let inside = cam.project(ray(tm - 1e-7));
            if tm < PI - 1e-6 {
                assert!(inside.is_some(), "{name}: just inside θ_max does not project");
                assert!(cam.project(ray(tm + 1e-7)).is_none(), "{name}: just beyond θ_max projects");
            }
        }
        // Along +x from the principal point, the valid pixels end at rho_max (where finite).
        let rm = cam.rho_max();
        let [cx, cy] = cam.principal_point();
        if rm.is_finite() {
            let (inner, outer) = (rm * (1.0 - 1e-6), rm * (1.0 + 1e-6));
            // OCam's affine matrix bends the x axis slightly: step along its first column.
            let dir = match cam.model() {
                CameraModel::OCam { affine, .. } => {
                    let n = affine[0][0].hypot(affine[1][0]);
                    [affine[0][0] / n, affine[1][0] / n]
                }
                _ => [1.0, 0.0],
            };
            let at = |r: f64| [cx + r * dir[0], cy + r * dir[1]];
            assert!(cam.unproject(at(inner)).is_some(), "{name}: just inside ρ_max = {rm} is invalid");
            assert!(cam.unproject(at(outer)).is_none(), "{name}: just beyond ρ_max = {rm} is valid");
        }
        // Behind the camera and non-finite input are invalid everywhere.
        assert!(cam.project([0.0, 0.0, 0.0]).is_none(), "{name}: origin");
        assert!(cam.project([f64::NAN, 0.0, 1.0]).is_none(), "{name}: NaN");
        assert!(cam.unproject([f64::NAN, 3.0]).is_none(), "{name}: NaN pixel");
        assert_eq!(cam.project([0.0, 0.0, 1.0]).unwrap(), cam.principal_point(), "{name}: the axis");
    }
}

#[test]
fn resize_crop_and_square_framing_keep_every_model_consistent() {
    for (name, cam) in cameras() {
        let half = cam.resized([640, 480]).unwrap();
        let square = cam.square_resized(512).unwrap();
        let crop = cam.cropped([100, 50], [1000, 800]).unwrap();
        for d in directions(cam.theta_max().min(1.4), 0.0).into_iter().step_by(7) {
            let p = cam.project(d).unwrap();
            // x' = (x + 0.5)·s − 0.5
            let h = half.project(d).unwrap();
            assert!((h[0] - ((p[0] + 0.5) * 0.5 - 0.5)).abs() < 1e-9, "{name} resize x");
            assert!((h[1] - ((p[1] + 0.5) * 0.5 - 0.5)).abs() < 1e-9, "{name} resize y");
            let c = crop.project(d).unwrap();
            assert!(
                (c[0] - (p[0] - 100.0)).abs() < 1e-9 && (c[1] - (p[1] - 50.0)).abs() < 1e-9,
                "{name} crop"
            );
            let s = square.project(d).unwrap();
            let sc = 512.0 / 960.0;
            assert!((s[0] - ((p[0] - 160.0 + 0.5) * sc - 0.5)).abs() < 1e-9, "{name} square x");
            assert!((s[1] - ((p[1] + 0.5) * sc - 0.5)).abs() < 1e-9, "{name} square y");
        }
        assert_eq!(square.model().name(), cam.model().name());
    }
}

#[test]
fn ucm_in_basalt_alpha_form_is_the_same_camera() {
    let xi_form = CameraModel::Unified { focal: [520.0, 518.0], principal_point: [640.0, 480.0], xi: 0.8 };
    let (f_alpha, alpha) = xi_form.unified_alpha().unwrap();
    assert!((alpha - 0.8 / 1.8).abs() < 1e-15 && (f_alpha[0] - 520.0 / 1.8).abs() < 1e-12);
    let back = CameraModel::unified_from_alpha(f_alpha, [640.0, 480.0], alpha).unwrap();
    let (a, b) = (
        FisheyeCamera::from_model(xi_form, [1280, 960]).unwrap(),
        FisheyeCamera::from_model(back, [1280, 960]).unwrap(),
    );
    for d in directions(2.0, 0.0) {
        let (p, q) = (a.project(d).unwrap(), b.project(d).unwrap());
        assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
    }
    // UCM with β = 1 is EUCM: the same pixels.
    let eucm = FisheyeCamera::from_model(
        CameraModel::ExtendedUnified { focal: f_alpha, principal_point: [640.0, 480.0], alpha, beta: 1.0 },
        [1280, 960],
    )
    .unwrap();
    for d in directions(2.0, 0.0) {
        let (p, q) = (a.project(d).unwrap(), eucm.project(d).unwrap());
        assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
    }
}

#[test]
fn out_of_range_parameters_are_refused_naming_them() {
    let size = [640, 480];
    let err = |m: CameraModel| format!("{:#}", FisheyeCamera::from_model(m, size).unwrap_err());
    let ds = |xi: f64, alpha: f64| CameraModel::DoubleSphere {
        focal: [200.0, 200.0],
        principal_point: [320.0, 240.0],
        xi,
        alpha,
    };
    assert!(err(ds(0.0, 1.5)).contains("alpha"));
    assert!(err(ds(-1.5, 0.5)).contains("xi"));
    assert!(err(ds(f64::NAN, 0.5)).contains("`xi`"));
    let e = err(CameraModel::KannalaBrandt {
        focal: [0.0, 300.0],
        principal_point: [320.0, 240.0],
        skew: 0.0,
        k: [0.0; 4],
    });
    assert!(e.contains("fx"), "{e}");
    let e = err(CameraModel::ExtendedUnified {
        focal: [200.0, 200.0],
        principal_point: [320.0, 240.0],
        alpha: 0.6,
        beta: -1.0,
    });
    assert!(e.contains("beta"), "{e}");
    let e =
        err(CameraModel::ocam_from_file(vec![300.0, 0.0, -1e-3], vec![], [240.0, 320.0], [1.0, 0.0, 0.0]));
    assert!(e.contains("a0"), "{e}");
    let e =
        err(CameraModel::ocam_from_file(vec![-300.0, 0.0, 1e-3], vec![], [240.0, 320.0], [1.0, 1.0, 1.0]));
    assert!(e.contains("singular"), "{e}");
    // A principal point far outside the image leaves no valid pixel in it, or is refused outright.
    let e = err(CameraModel::Unified { focal: [100.0, 100.0], principal_point: [5000.0, 240.0], xi: 2.0 });
    assert!(e.contains("principal point"), "{e}");
    // Kannala–Brandt whose θ_d turns back almost at once still has a valid centre; one whose
    // valid disc is far from the frame has no valid pixel.
    let e = err(CameraModel::Unified { focal: [100.0, 100.0], principal_point: [-600.0, -450.0], xi: 2.0 });
    assert!(e.contains("no valid pixel"), "{e}");
}
