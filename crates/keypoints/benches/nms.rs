//! `keypoints/select_480x640_nms4`: dense score map (every pixel a candidate, as a softmax map)
//! → box NMS (side 4) → top 1000.

use criterion::{criterion_group, criterion_main, Criterion};
use keypoints::select_from_score_map;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn benches(c: &mut Criterion) {
    let (w, h) = (640, 480);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let map: Vec<f32> = (0..w * h).map(|_| rng.random_range(1e-6..1.0)).collect();
    c.bench_function("keypoints/select_480x640_nms4", |b| {
        b.iter(|| select_from_score_map(&map, w, h, 4, 1000, 0))
    });
}

criterion_group!(nms_benches, benches);
criterion_main!(nms_benches);
