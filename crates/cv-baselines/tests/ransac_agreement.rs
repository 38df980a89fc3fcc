//! The metrics crate's RANSAC homography against OpenCV's `findHomography(RANSAC, 3)`: the H_c
//! decision (mean corner error ≤ 3 px) must agree on ≥ 99 % of generated pairs with outliers.
//!
//! Inlier noise is up to 1 px and inlier ratios are either hopeless or ≥ 30 % (detector localisation); with much larger noise the corner error of
//! *any* RANSAC straddles 3 px at random, and even two seeds of one estimator disagree often (the
//! test prints that noise floor: our estimator against itself with another seed).

use metrics::{corners, find_homography, ransac::apply, RansacParams};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Vector};
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SIZE: [u32; 2] = [320, 240];

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let (u, v): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

/// A random homography that keeps the image roughly in view: rotation, scale, shear, shift and
/// perspective about the image centre.
fn random_h(rng: &mut ChaCha8Rng) -> [[f64; 3]; 3] {
    let (cx, cy) = (SIZE[0] as f64 / 2.0, SIZE[1] as f64 / 2.0);
    let a = rng.random_range(-0.4..0.4f64);
    let s = rng.random_range(0.75..1.3);
    let sh = rng.random_range(-0.15..0.15);
    let (p1, p2) = (rng.random_range(-8e-4..8e-4), rng.random_range(-8e-4..8e-4));
    let (tx, ty) = (rng.random_range(-30.0..30.0), rng.random_range(-30.0..30.0));
    let m = nalgebra::Matrix3::new(
        s * a.cos(),
        -s * a.sin() + sh,
        0.0,
        s * a.sin(),
        s * a.cos(),
        0.0,
        p1,
        p2,
        1.0,
    );
    let t_in = nalgebra::Matrix3::new(1.0, 0.0, -cx, 0.0, 1.0, -cy, 0.0, 0.0, 1.0);
    let t_out = nalgebra::Matrix3::new(1.0, 0.0, cx + tx, 0.0, 1.0, cy + ty, 0.0, 0.0, 1.0);
    let h = t_out * m * t_in;
    std::array::from_fn(|i| std::array::from_fn(|j| h[(i, j)] / h[(2, 2)]))
}

fn corner_error(est: &[[f64; 3]; 3], truth: &[[f64; 3]; 3]) -> f64 {
    corners(SIZE)
        .iter()
        .map(|&c| {
            let (p, q) = (apply(est, c), apply(truth, c));
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
        })
        .sum::<f64>()
        / 4.0
}

fn opencv_h(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<[[f64; 3]; 3]> {
    let to_vec = |p: &[[f64; 2]]| -> Vector<Point2f> {
        p.iter().map(|q| Point2f::new(q[0] as f32, q[1] as f32)).collect()
    };
    let mut mask = Mat::default();
    let h = calib3d::find_homography(&to_vec(src), &to_vec(dst), &mut mask, calib3d::RANSAC, 3.0).ok()?;
    if h.empty() {
        return None;
    }
    Some(std::array::from_fn(|i| std::array::from_fn(|j| *h.at_2d::<f64>(i as i32, j as i32).unwrap())))
}

#[test]
fn rust_ransac_agrees_with_opencv() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let pairs = 300;
    let (mut agree, mut self_agree, mut correct_cv, mut correct_rs) = (0, 0, 0, 0);
    for pair in 0..pairs {
        let h = random_h(&mut rng);
        let n = rng.random_range(8..300);
        // One pair in eight is hopeless (≤ 3 % inliers: both must fail); the rest have 30–100 %
        // inliers. Between those, success within 2000 iterations is a coin toss for any RANSAC.
        let inlier_ratio =
            if pair % 8 == 0 { rng.random_range(0.0..0.03) } else { rng.random_range(0.3..1.0) };
        let sigma = rng.random_range(0.0..1.0);
        let (mut src, mut dst) = (Vec::new(), Vec::new());
        for _ in 0..n {
            let p = [rng.random_range(0.0..SIZE[0] as f64), rng.random_range(0.0..SIZE[1] as f64)];
            let q = if rng.random_bool(inlier_ratio) {
                let q = apply(&h, p);
                [q[0] + sigma * gaussian(&mut rng), q[1] + sigma * gaussian(&mut rng)]
            } else {
                [rng.random_range(0.0..SIZE[0] as f64), rng.random_range(0.0..SIZE[1] as f64)]
            };
            // Detections are f32 pixels: give both estimators the same rounded values.
            src.push(p.map(|v| v as f32 as f64));
            dst.push(q.map(|v| v as f32 as f64));
        }
        let params = RansacParams { seed: pair, ..RansacParams::opencv(3.0) };
        let ours = find_homography(&src, &dst, &params).map(|e| corner_error(&e.h, &h));
        let theirs = opencv_h(&src, &dst).map(|e| corner_error(&e, &h));
        let reseeded = RansacParams { seed: pair + 1_000_000, ..params };
        let ours2 = find_homography(&src, &dst, &reseeded).map(|e| corner_error(&e.h, &h));
        self_agree += (ours2.is_some_and(|e| e <= 3.0) == ours.is_some_and(|e| e <= 3.0)) as usize;
        let ok_rs = ours.is_some_and(|e| e <= 3.0);
        let ok_cv = theirs.is_some_and(|e| e <= 3.0);
        correct_rs += ok_rs as usize;
        correct_cv += ok_cv as usize;
        if ok_rs == ok_cv {
            agree += 1;
        } else {
            eprintln!("pair {pair}: n {n}, inliers {inlier_ratio:.2}, σ {sigma:.2}: ours {ours:?}, OpenCV {theirs:?}");
        }
    }
    let rate = agree as f64 / pairs as f64;
    eprintln!(
        "RANSAC agreement with OpenCV {agree}/{pairs} = {:.1} % (ours vs ours reseeded: {self_agree}/{pairs}); \
         correct: ours {correct_rs}, OpenCV {correct_cv}",
        100.0 * rate
    );
    assert!(correct_cv > pairs as usize / 2 && correct_cv < pairs as usize * 15 / 16, "a mix of outcomes");
    assert!(rate >= 0.99, "agreement {rate}");
}
