//! `render/scene_256`: random fisheye scenes at 256² through the RobotCar-layout sample camera, a
//! batch of 16 pictures rendered in parallel on the rayon pool (throughput in pictures per second).
//! Textures: 16 procedural ones at 1024² (the size photographs are loaded at) and 8 at 256².

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use datasets::samples::robotcar_set;
use datasets::samples::scene::{self, PixelFormat, RayGrid, SceneParams, Texture, TexturePool};
use datasets::samples::sources::procedural_scene;
use rayon::prelude::*;

fn benches(c: &mut Criterion) {
    let big: Vec<Texture> = (0..16).map(|k| Texture::new(&procedural_scene(1024, 1024, k))).collect();
    let small = (0..8).map(|k| Texture::new(&scene::brick_texture(256, 100 + k)));
    let textures: Vec<Texture> = big.into_iter().chain(small).collect();
    let pool = TexturePool { photos: 16, procedural: 8 };
    let camera = robotcar_set::sample_camera(256).expect("sample camera");
    let grid = RayGrid::new(&camera, Some(robotcar_set::LENS_THETA_DEG.to_radians()));
    let batch = 16u64;
    let mut next = 0u64;
    let mut g = c.benchmark_group("render");
    g.throughput(Throughput::Elements(batch));
    g.sample_size(20);
    g.bench_function("scene_256", |b| {
        b.iter(|| {
            let start = next;
            next += batch;
            (start..start + batch)
                .into_par_iter()
                .map(|s| {
                    let p = SceneParams::random(s, &pool, &textures);
                    scene::render(&p, &textures, &grid, PixelFormat::Grey)
                })
                .collect::<Vec<_>>()
        })
    });
    g.finish();
}

criterion_group!(render_benches, benches);
criterion_main!(render_benches);
