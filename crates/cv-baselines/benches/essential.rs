//! The `essential` group beside OpenCV: `essential/ransac_1000_bearings` (the metrics crate's
//! essential RANSAC on 1000 bearing correspondences, 30 % true, 99 % confidence, 0.5°) and
//! `essential/opencv_find_essential_mat_1000`: OpenCV's `findEssentialMat` (five-point RANSAC,
//! 99 %) on the same correspondences normalised to a pinhole — every bearing is within 80° of its
//! camera's axis — with focal length 1000 px and the threshold's pixel equivalent on the axis,
//! `1000·tan 0.5°` ≈ 8.7 px. The `_100_samples` cases run both for exactly 100 samples: the cost of
//! a sample, apart from how many each needs.

use criterion::{criterion_group, criterion_main, Criterion};
use metrics::ransac::RansacParams;
use metrics::two_view::find_essential;
use opencv::calib3d;
use opencv::core::{Mat, Point2d, Vector};
use opencv::prelude::*;

#[path = "../../metrics/benches/support/bearing_scene.rs"]
mod bearing_scene;
use bearing_scene::*;

const FOCAL: f64 = 1000.0;

fn pinhole(pairs: &[Pair]) -> (Vector<Point2d>, Vector<Point2d>) {
    let project = |v: &[f64; 3]| Point2d::new(FOCAL * v[0] / v[2], FOCAL * v[1] / v[2]);
    (pairs.iter().map(|p| project(&p.0)).collect(), pairs.iter().map(|p| project(&p.1)).collect())
}

fn opencv_essential(p1: &Vector<Point2d>, p2: &Vector<Point2d>, k: &Mat, max_iters: usize) -> (Mat, Mat) {
    let mut mask = Mat::default();
    let threshold_px = FOCAL * THRESHOLD_DEG.to_radians().tan();
    let e = calib3d::find_essential_mat(
        p1,
        p2,
        k,
        calib3d::RANSAC,
        CONFIDENCE,
        threshold_px,
        max_iters as i32,
        &mut mask,
    )
    .expect("findEssentialMat");
    (e, mask)
}

fn benches(c: &mut Criterion) {
    let (pairs, truth) = scene(1);
    let params =
        RansacParams { threshold: THRESHOLD_DEG, confidence: CONFIDENCE, max_iters: MAX_ITERS, seed: 0 };
    let ours = find_essential(&pairs, &params).expect("the bench scene has a model");
    let (p1, p2) = pinhole(&pairs);
    let k = Mat::from_slice_2d(&[[FOCAL, 0.0, 0.0], [0.0, FOCAL, 0.0], [0.0, 0.0, 1.0]]).unwrap();
    let (e, mask) = opencv_essential(&p1, &p2, &k, MAX_ITERS);
    let cv_inliers: Vec<bool> = (0..pairs.len()).map(|i| *mask.at::<u8>(i as i32).unwrap() != 0).collect();
    let true_of = |m: &[bool]| (0..pairs.len()).filter(|&i| truth[i] && m[i]).count();
    eprintln!(
        "ours: {} inliers ({} true); OpenCV: {} inliers ({} true), E {}×{}; {} true matches",
        ours.inliers.iter().filter(|&&b| b).count(),
        true_of(&ours.inliers),
        cv_inliers.iter().filter(|&&b| b).count(),
        true_of(&cv_inliers),
        e.rows(),
        e.cols(),
        truth.iter().filter(|&&b| b).count()
    );
    let mut g = c.benchmark_group("essential");
    g.sample_size(10);
    g.bench_function("ransac_1000_bearings", |b| b.iter(|| find_essential(&pairs, &params)));
    g.bench_function("opencv_find_essential_mat_1000", |b| {
        b.iter(|| opencv_essential(&p1, &p2, &k, MAX_ITERS))
    });
    // the cost of a sample, whatever the inlier counts: exactly 100 samples each (30 % inliers
    // need far more, so neither stops early)
    let hundred = RansacParams { max_iters: 100, ..params };
    g.bench_function("ransac_1000_bearings_100_samples", |b| b.iter(|| find_essential(&pairs, &hundred)));
    g.bench_function("opencv_find_essential_mat_1000_100_samples", |b| {
        b.iter(|| opencv_essential(&p1, &p2, &k, 100))
    });
    g.finish();
}

criterion_group!(essential_benches, benches);
criterion_main!(essential_benches);
