//! `Camera::field_of_view` against closed forms: the image's field of view from its valid pixels,
//! measured between the outermost pixel centres (`docs/conventions.md` §1–§2).

mod common;

use fisheye_camera::{Camera, FieldOfView, FisheyeCamera, PinholeCamera};

fn close(got: Option<f64>, want_deg: f64, tol_deg: f64, what: &str) {
    let got = got.unwrap_or_else(|| panic!("{what}: no value"));
    assert!((got - want_deg).abs() <= tol_deg, "{what}: {got} deg, expected {want_deg} deg (±{tol_deg})");
}

fn close_all(fov: FieldOfView, want_rad: [f64; 4], tol_deg: f64) {
    let [h, v, d, m] = want_rad.map(f64::to_degrees);
    close(fov.horizontal_deg, h, tol_deg, "horizontal");
    close(fov.vertical_deg, v, tol_deg, "vertical");
    close(fov.diagonal_deg, d, tol_deg, "diagonal");
    close(fov.max_off_axis_deg, m, tol_deg, "max off-axis");
}

/// Largest angle from the optical axis over every valid pixel centre, by brute force.
fn brute_max_off_axis(cam: &dyn Camera) -> f64 {
    let [w, h] = cam.size();
    let mut best = 0f64;
    for row in 0..h {
        for col in 0..w {
            if let Some(r) = cam.unproject([col as f64, row as f64]) {
                best = best.max(r[0].hypot(r[1]).atan2(r[2]));
            }
        }
    }
    best.to_degrees()
}

/// Equidistant ρ = 100·θ, 400×300, principal point at the image centre (199.5, 149.5): the outermost
/// pixel centres are 199.5 px (horizontally), 149.5 px (vertically) and √(199.5² + 149.5²) px (the
/// corners, on the diagonals) from it, all inside ρ_max = 100π.
#[test]
fn equidistant_centred_gives_closed_form() {
    let cam = FisheyeCamera::new(&[100.0], [199.5, 149.5], 1.0, [400, 300]).unwrap();
    let corner = 199.5f64.hypot(149.5) / 100.0;
    let fov = cam.field_of_view();
    close_all(fov, [2.0 * 1.995, 2.0 * 1.495, 2.0 * corner, corner], 1e-6);
    // 228.61°: wider than 180°, as a fisheye is.
    close(fov.horizontal_deg, 228.610, 0.05, "horizontal (rounded)");
    assert!(fov.horizontal_deg.unwrap() < 2.0 * cam.theta_max().to_degrees());
    // the same through a trait object
    assert_eq!((&cam as &dyn Camera).field_of_view(), fov);
}

/// Off-centre principal point (150, 100): the measuring lines pass through it, the diagonals are
/// clipped by the image, and the bottom-right corner (318.7 px away) lies beyond ρ_max = 100π, so
/// the largest angle from the axis is θ_max = π.
#[test]
fn equidistant_off_centre_clips_lines_and_corner() {
    let cam = FisheyeCamera::new(&[100.0], [150.0, 100.0], 1.0, [400, 300]).unwrap();
    let fov = cam.field_of_view();
    // the line of direction (399, 299) leaves the image at y = 0 and at x = 399
    let up = (100.0 * 399.0 / 299.0f64).hypot(100.0);
    let down = 249.0f64.hypot(249.0 * 299.0 / 399.0);
    assert!(down < 100.0 * std::f64::consts::PI);
    let want = [(150.0 + 249.0) / 100.0, (100.0 + 199.0) / 100.0, (up + down) / 100.0, std::f64::consts::PI];
    close_all(fov, want, 1e-6);
}

/// A model whose valid disc (ρ = 100θ − 10θ³: θ_max = √(10/3), ρ_max ≈ 121.7 px) lies inside the
/// 400×300 image: every line ends at the disc's edge, 2·θ_max.
#[test]
fn disc_inside_image_gives_twice_theta_max() {
    let cam = FisheyeCamera::new(&[100.0, 0.0, -10.0], [199.5, 149.5], 1.0, [400, 300]).unwrap();
    let tmax = (10.0f64 / 3.0).sqrt();
    assert!((cam.theta_max() - tmax).abs() < 1e-12 && cam.rho_max() < 149.5);
    // p'(θ_max) = 0: the disc's edge pins θ to ~1e-5 rad
    close_all(cam.field_of_view(), [2.0 * tmax, 2.0 * tmax, 2.0 * tmax, tmax], 1e-3);
    // ρ = 40θ with θ_max = π inside the image: the model sees the whole sphere, and so does the image
    let whole = FisheyeCamera::new(&[40.0], [199.5, 149.5], 1.0, [400, 300]).unwrap();
    let pi = std::f64::consts::PI;
    close_all(whole.field_of_view(), [2.0 * pi, 2.0 * pi, 2.0 * pi, pi], 1e-6);
}

/// Corners beyond ρ_max, axes inside it, aspect ratio ≠ 1: the axes give θ(left) + θ(right), the
/// diagonals 2·θ_max; the brute-force maximum over pixel centres is at most one pixel short of θ_max.
#[test]
fn invalid_corners_and_aspect_ratio() {
    let cam = common::flat_end();
    let [cx, cy] = cam.principal_point();
    let a = cam.aspect_ratio();
    let th = |rho: f64| cam.poly().unwrap().inverse(rho).unwrap();
    let fov = cam.field_of_view();
    let want =
        [th(cx) + th(1279.0 - cx), th(cy / a) + th((965.0 - cy) / a), 2.0 * cam.theta_max(), cam.theta_max()];
    close_all(fov, want, 1e-3);
    let brute = brute_max_off_axis(&cam);
    let got = fov.max_off_axis_deg.unwrap();
    assert!(brute <= got + 1e-9 && got - brute < 0.5, "brute force {brute} vs {got}");
}

/// The principal point left of the image: the row's points all lie on one side, and the field of
/// view is the plain angle between the end rays, atan2(|a×b|, a·b) = θ_far − θ_near.
#[test]
fn principal_point_outside_gives_angle_between_end_rays() {
    let pi = std::f64::consts::PI;
    let cam = FisheyeCamera::new(&[100.0], [-50.0, 149.5], 1.0, [400, 300]).unwrap();
    let fov = cam.field_of_view();
    close(fov.horizontal_deg, (pi - 0.5).to_degrees(), 1e-6, "horizontal");
    let a = cam.unproject([0.0, 149.5]).unwrap();
    let b = cam.unproject([-50.0 + 100.0 * pi - 1e-6, 149.5]).unwrap();
    let cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let between = (cross[0].hypot(cross[1]).hypot(cross[2])).atan2(dot);
    close(fov.horizontal_deg, between.to_degrees(), 1e-4, "horizontal vs atan2(|a×b|, a·b)");
    // the column through the principal point misses the image
    assert_eq!(fov.vertical_deg, None);
    assert!(fov.max_off_axis_deg.unwrap() <= 180.0);
}

#[test]
fn pinhole_gives_arctangents() {
    let cam = PinholeCamera::new([100.0, 100.0], [199.5, 149.5], [400, 300]).unwrap();
    let corner = (199.5f64.hypot(149.5) / 100.0).atan();
    let want = [2.0 * 1.995f64.atan(), 2.0 * 1.495f64.atan(), 2.0 * corner, corner];
    close_all(cam.field_of_view(), want, 1e-6);
}

/// The made-up WoodScape-like camera: θ_max = π (so 2·θ_max = 360°), but the image covers about
/// 190° horizontally; all pixels are valid, so the farthest corner is the largest angle.
#[test]
fn woodscape_like_is_a_190_degree_fisheye_not_360() {
    let cam = common::woodscape_like();
    assert!((cam.fov_deg() - 360.0).abs() < 1e-9);
    let [cx, cy] = cam.principal_point();
    let th = |rho: f64| cam.poly().unwrap().inverse(rho).unwrap();
    let fov = cam.field_of_view();
    close(fov.horizontal_deg, (th(cx) + th(1279.0 - cx)).to_degrees(), 1e-6, "horizontal");
    close(fov.vertical_deg, (th(cy) + th(965.0 - cy)).to_degrees(), 1e-6, "vertical");
    let far = th(cx.max(1279.0 - cx).hypot(cy.max(965.0 - cy)));
    close(fov.max_off_axis_deg, far.to_degrees(), 1e-6, "max off-axis");
    close(Some(brute_max_off_axis(&cam)), far.to_degrees(), 1e-9, "brute force");
    let h = fov.horizontal_deg.unwrap();
    assert!((180.0..200.0).contains(&h), "horizontal {h}");
    let d = fov.diagonal_deg.unwrap();
    assert!(d > h && d <= 2.0 * far.to_degrees() + 1e-9, "diagonal {d}");
}

#[test]
fn real_woodscape_front_camera() {
    let Some(p) = common::fixture("woodscape/front.json") else { return };
    let cam = fisheye_camera::load_camera(&p).unwrap();
    let fov = cam.field_of_view();
    let h = fov.horizontal_deg.unwrap();
    assert!((180.0..220.0).contains(&h), "{fov:?}");
    assert!(fov.vertical_deg.unwrap() < h && fov.diagonal_deg.unwrap() > h, "{fov:?}");
    assert!(fov.max_off_axis_deg.unwrap() < 180.0, "{fov:?}");
}
