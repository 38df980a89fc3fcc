//! Projection and unprojection against independent formulas, round trips and validity.

mod common;

use fisheye_camera::{Camera, FisheyeCamera};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// WoodScape's projection written out from the raw calibration values, independently of the crate:
/// ρ = Σ k_i θ^i, u = ρ·X/χ + width/2 + cx_offset − 0.5, v = a·ρ·Y/χ + height/2 + cy_offset − 0.5.
fn woodscape_formula(k: [f64; 4], off: [f64; 2], aspect: f64, size: [f64; 2], p: [f64; 3]) -> [f64; 2] {
    let chi = p[0].hypot(p[1]);
    let theta = chi.atan2(p[2]);
    let rho: f64 = k.iter().enumerate().map(|(i, ki)| ki * theta.powi(i as i32 + 1)).sum();
    [
        rho * p[0] / chi + size[0] / 2.0 + off[0] - 0.5,
        aspect * rho * p[1] / chi + size[1] / 2.0 + off[1] - 0.5,
    ]
}

fn random_points(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let s = rng.random_range(0.01..100.0);
            [
                rng.random_range(-1.0..1.0) * s,
                rng.random_range(-1.0..1.0) * s,
                rng.random_range(-1.0..1.0) * s,
            ]
        })
        .collect()
}

#[test]
fn projection_matches_independent_woodscape_formula() {
    let (k, ox, oy) = common::WOODSCAPE_LIKE;
    let cam = common::woodscape_like();
    for p in random_points(20_000, 1) {
        let want = woodscape_formula(k, [ox, oy], 1.0, [1280.0, 966.0], p);
        let got = cam.project(p).expect("θ_max = π: every point but the origin projects");
        assert!(
            (got[0] - want[0]).abs() <= 1e-9 && (got[1] - want[1]).abs() <= 1e-9,
            "{p:?}: {got:?} vs {want:?}"
        );
    }
}

#[test]
fn projection_of_origin_and_axis() {
    let cam = common::woodscape_like();
    let pp = cam.principal_point();
    assert_eq!(cam.project([0.0, 0.0, 0.0]), None);
    assert_eq!(cam.project([0.0, 0.0, 2.0]), Some(pp));
    assert_eq!(cam.project([f64::NAN, 0.0, 1.0]), None);
    // Behind the camera on the axis is θ = π: valid only when θ_max = π.
    assert_eq!(cam.project([0.0, 0.0, -1.0]), Some(pp));
    assert_eq!(common::flat_end().project([0.0, 0.0, -1.0]), None);
    assert_eq!(cam.unproject(pp), Some([0.0, 0.0, 1.0]));
}

#[test]
fn points_beyond_theta_max_are_invalid() {
    let cam = common::flat_end();
    let tm = cam.theta_max();
    assert!(tm > 2.5 && tm < 2.6, "θ_max {tm}");
    for p in random_points(20_000, 2) {
        let theta = p[0].hypot(p[1]).atan2(p[2]);
        assert_eq!(cam.project(p).is_some(), theta <= tm, "{p:?} θ = {theta}");
    }
}

/// Every pixel centre: valid exactly when ρ ≤ p(θ_max), and then π(π⁻¹(x)) = x within 1e-6 px,
/// the ray is a unit vector, and |p(θ) − ρ| ≤ 1e-9·ρ.
fn check_round_trip_every_pixel(cam: &FisheyeCamera) -> usize {
    let [w, h] = cam.size();
    let [cx, cy] = cam.principal_point();
    let rays = cam.unproject_grid_f64();
    let rays32 = cam.unproject_grid();
    let mut invalid = 0;
    for row in 0..h {
        for col in 0..w {
            let i = (row * w + col) as usize;
            let px = [col as f64, row as f64];
            let rho = (px[0] - cx).hypot((px[1] - cy) / cam.aspect_ratio());
            let ray = rays[i];
            assert_eq!(cam.unproject(px).unwrap_or([f64::NAN; 3]).map(f64::to_bits), ray.map(f64::to_bits));
            if rho > cam.rho_max() {
                assert!(ray.iter().all(|v| v.is_nan()) && rays32[i].iter().all(|v| v.is_nan()), "{px:?}");
                invalid += 1;
                continue;
            }
            assert!(ray[0].is_finite(), "{px:?} with ρ = {rho} ≤ ρ_max = {} is invalid", cam.rho_max());
            let norm = (ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]).sqrt();
            assert!((norm - 1.0).abs() < 1e-14);
            let theta = ray[0].hypot(ray[1]).atan2(ray[2]);
            assert!((cam.poly().unwrap().eval(theta) - rho).abs() <= 1e-9 * rho.max(1.0), "{px:?}");
            let back = cam.project(ray).expect("unprojected ray projects");
            let err = (back[0] - px[0]).hypot(back[1] - px[1]);
            assert!(err <= 1e-6, "{px:?}: reprojection error {err:e}");
            for k in 0..3 {
                assert!((rays32[i][k] as f64 - ray[k]).abs() < 1e-7);
            }
        }
    }
    invalid
}

#[test]
fn round_trip_every_pixel_made_up_camera() {
    assert_eq!(check_round_trip_every_pixel(&common::woodscape_like()), 0);
    let invalid = check_round_trip_every_pixel(&common::flat_end());
    assert!(invalid > 1000, "the flat-end camera's corners are invalid ({invalid} pixels)");
}

#[test]
fn round_trip_every_pixel_real_woodscape_camera() {
    let Some(path) = common::fixture("woodscape/front.json") else { return };
    let cam = fisheye_camera::load_camera(&path).unwrap();
    assert_eq!(cam.size(), [1280, 966]);
    check_round_trip_every_pixel(&cam);
}

/// `docs/conventions.md` §1: resizing by s maps x to (x + 0.5)·s − 0.5 and leaves rays unchanged.
#[test]
fn scaling_1024_to_256_commutes_with_projection() {
    let big = common::woodscape_like().square_resized(1024).unwrap();
    let small = big.resized([256, 256]).unwrap();
    let also_small = common::woodscape_like().square_resized(256).unwrap();
    assert_eq!(small.theta_max(), big.theta_max());
    let s = 0.25;
    for p in random_points(10_000, 3) {
        let a = big.project(p).unwrap();
        let b = small.project(p).unwrap();
        let c = also_small.project(p).unwrap();
        for k in 0..2 {
            assert!(((a[k] + 0.5) * s - 0.5 - b[k]).abs() < 1e-9, "{p:?}");
            assert!((b[k] - c[k]).abs() < 1e-9, "{p:?}");
        }
        let ray_small = small.unproject(b).unwrap();
        let ray_big = big.unproject(a).unwrap();
        for k in 0..3 {
            assert!((ray_small[k] - ray_big[k]).abs() < 1e-9);
        }
    }
    // Hand-computed: the centre of the 1024 image's pixel (511.5, 511.5) is (127.5, 127.5) at 256.
    let [cx, cy] = big.principal_point();
    let [cx2, cy2] = small.principal_point();
    assert!(((cx + 0.5) / 4.0 - 0.5 - cx2).abs() < 1e-12 && ((cy + 0.5) / 4.0 - 0.5 - cy2).abs() < 1e-12);
    assert!((small.coeffs()[0] - big.coeffs()[0] / 4.0).abs() < 1e-12);
}

#[test]
fn bulk_operations_match_single_point_ones() {
    let cam = common::flat_end();
    let pts = random_points(50_000, 4);
    let proj = cam.project_points(&pts);
    for (p, q) in pts.iter().zip(&proj) {
        assert_eq!(cam.project(*p).unwrap_or([f64::NAN; 2]).map(f64::to_bits), q.map(f64::to_bits));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let px: Vec<[f64; 2]> =
        (0..50_000).map(|_| [rng.random_range(-200.0..1500.0), rng.random_range(-200.0..1200.0)]).collect();
    let rays = cam.unproject_points(&px);
    for (p, r) in px.iter().zip(&rays) {
        assert_eq!(cam.unproject(*p).unwrap_or([f64::NAN; 3]).map(f64::to_bits), r.map(f64::to_bits));
    }
    let frac = cam.valid_pixel_fraction();
    assert!(frac > 0.9 && frac < 1.0, "{frac}");
    assert_eq!(common::woodscape_like().valid_pixel_fraction(), 1.0);
}

/// `SquareFraming`: a point projects to the same frame pixel, moved by the square's corner and
/// scaled (`docs/conventions.md` §1 and §8), whether the square crops the frame or pads it.
#[test]
fn square_framing_moves_and_scales_projections() {
    use fisheye_camera::SquareFraming;
    let cam = common::woodscape_like();
    let [w, h] = cam.size();
    assert_eq!(SquareFraming::Crop.square([1280, 966]), ([157, 0], 966));
    assert_eq!(SquareFraming::Pad.square([1280, 966]), ([0, -157], 1280));
    assert_eq!(SquareFraming::Pad.square([5, 8]), ([-1, 0], 8));
    assert_eq!(cam.square_framed(256, SquareFraming::Crop).unwrap(), cam.square_resized(256).unwrap());
    for framing in [SquareFraming::Crop, SquareFraming::Pad] {
        let ([x0, y0], side) = framing.square([w, h]);
        let sq = cam.square_framed(512, framing).unwrap();
        assert_eq!(sq.size(), [512, 512]);
        let s = 512.0 / side as f64;
        for p in random_points(2000, 5) {
            let (Some(a), Some(b)) = (cam.project(p), sq.project(p)) else { continue };
            let want = [(a[0] - x0 as f64 + 0.5) * s - 0.5, (a[1] - y0 as f64 + 0.5) * s - 0.5];
            assert!((want[0] - b[0]).abs() < 1e-9 && (want[1] - b[1]).abs() < 1e-9, "{framing:?} {p:?}");
        }
    }
    // padding keeps the whole frame: its corners stay inside the square
    let pad = cam.square_framed(1280, SquareFraming::Pad).unwrap();
    let corner =
        cam.unproject([0.0, 0.0]).or_else(|| cam.unproject([w as f64 / 4.0, h as f64 / 4.0])).unwrap();
    let q = pad.project(corner).unwrap();
    assert!(q[1] >= 157.0 - 1e-9, "{q:?}");
}
