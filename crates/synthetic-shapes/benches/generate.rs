//! `shapes/generate_120x160`: images per second of the generator (one image per iteration, one
//! thread, no augmentation) — the rate the training data pipeline can count on per core.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use synthetic_shapes::{generate, GeneratorConfig};

fn bench(c: &mut Criterion) {
    let cfg = GeneratorConfig::default();
    let mut g = c.benchmark_group("shapes");
    g.throughput(Throughput::Elements(1));
    let mut i = 0u64;
    g.bench_function("generate_120x160", |b| {
        b.iter(|| {
            i += 1;
            generate(&cfg, 7, i).unwrap()
        })
    });
    let aug = GeneratorConfig {
        photometric: Default::default(),
        homographic: Default::default(),
        ..GeneratorConfig::default()
    };
    g.bench_function("generate_120x160_augmented", |b| {
        b.iter(|| {
            i += 1;
            generate(&aug, 7, i).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
