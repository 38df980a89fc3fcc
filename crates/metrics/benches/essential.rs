//! `essential/ransac_1000_bearings`: the essential matrix by RANSAC (five-point samples, angular
//! error 0.5°, refit on the inliers) on 1000 bearing correspondences, 30 % of them true, to 99 %
//! confidence. `cv-baselines`' `essential` bench runs the same and OpenCV's `findEssentialMat`
//! beside it on the same correspondences.

use criterion::{criterion_group, criterion_main, Criterion};
use metrics::ransac::RansacParams;
use metrics::two_view::find_essential;

#[path = "support/bearing_scene.rs"]
mod bearing_scene;
use bearing_scene::*;

fn benches(c: &mut Criterion) {
    let (pairs, truth) = scene(1);
    let params =
        RansacParams { threshold: THRESHOLD_DEG, confidence: CONFIDENCE, max_iters: MAX_ITERS, seed: 0 };
    let est = find_essential(&pairs, &params).expect("the bench scene has a model");
    let found = (0..N).filter(|&i| truth[i] && est.inliers[i]).count();
    eprintln!(
        "essential: {} inliers ({found} of {} true), {} samples",
        est.inliers.iter().filter(|&&b| b).count(),
        truth.iter().filter(|&&b| b).count(),
        est.iterations
    );
    let mut g = c.benchmark_group("essential");
    g.sample_size(10);
    g.bench_function("ransac_1000_bearings", |b| b.iter(|| find_essential(&pairs, &params)));
    g.finish();
}

criterion_group!(essential_benches, benches);
criterion_main!(essential_benches);
