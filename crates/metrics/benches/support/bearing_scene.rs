//! The essential-matrix benches' correspondences, shared by `metrics`' `essential` bench and
//! `cv-baselines`' (which adds OpenCV's `findEssentialMat` on the same data): bearings of random
//! points seen by two cameras, every bearing within `max_off_axis_deg` of its camera's axis (so a
//! pinhole can image it), a share of the matches replaced by random bearings.

use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The benches' scene: 1000 correspondences, 30 % inliers, 0.1° noise, within 80° of each axis.
pub const N: usize = 1000;
pub const INLIER_RATIO: f64 = 0.3;
pub const NOISE_DEG: f64 = 0.1;
pub const MAX_OFF_AXIS_DEG: f64 = 80.0;
/// The essential RANSAC's threshold, degrees (and, at the pinhole's axis, its pixel equivalent).
pub const THRESHOLD_DEG: f64 = 0.5;
pub const CONFIDENCE: f64 = 0.99;
pub const MAX_ITERS: usize = 10_000;

fn random_in_cap(rng: &mut ChaCha8Rng, max_off_axis_deg: f64) -> Vector3<f64> {
    // uniform on the spherical cap around +z
    let cos_max = max_off_axis_deg.to_radians().cos();
    let z = rng.random_range(cos_max..1.0);
    let phi = rng.random_range(0.0..std::f64::consts::TAU);
    let s = (1.0 - z * z).sqrt();
    Vector3::new(s * phi.cos(), s * phi.sin(), z)
}

fn jitter(v: Vector3<f64>, sigma_deg: f64, rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let helper = if v[0].abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let b1 = v.cross(&helper).normalize();
    let b2 = v.cross(&b1);
    let g = |rng: &mut ChaCha8Rng| {
        let (u, w): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * w).cos()
    };
    let s = sigma_deg.to_radians();
    (v + b1 * (s * g(rng)) + b2 * (s * g(rng))).normalize()
}

/// A correspondence: the bearing in camera A and its match in camera B.
pub type Pair = ([f64; 3], [f64; 3]);

/// `(bearing in A, bearing in B)` pairs and which are true matches.
pub fn scene(seed: u64) -> (Vec<Pair>, Vec<bool>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r = Rotation3::from_euler_angles(0.1, -0.2, 0.15);
    let t = Vector3::new(0.7, -0.2, 0.3).normalize();
    let cos_max = MAX_OFF_AXIS_DEG.to_radians().cos();
    let (mut pairs, mut truth) = (Vec::with_capacity(N), Vec::with_capacity(N));
    while pairs.len() < N {
        let a = random_in_cap(&mut rng, MAX_OFF_AXIS_DEG);
        let inlier = rng.random_bool(INLIER_RATIO);
        let b = if inlier {
            let xb = r * (a * rng.random_range(2.0..10.0)) + t;
            let b = jitter(xb.normalize(), NOISE_DEG, &mut rng);
            if b[2] < cos_max {
                continue;
            }
            b
        } else {
            random_in_cap(&mut rng, MAX_OFF_AXIS_DEG)
        };
        let a = jitter(a, NOISE_DEG, &mut rng);
        if a[2] < cos_max {
            continue;
        }
        pairs.push(([a[0], a[1], a[2]], [b[0], b[1], b[2]]));
        truth.push(inlier);
    }
    (pairs, truth)
}
