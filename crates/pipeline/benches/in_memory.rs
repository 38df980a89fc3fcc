//! `in_memory/detect_640x480[_fp32]`: `pipeline::in_memory::ImageDetector::detect` on one decoded
//! 640×480 RGB frame with `fsp detect`'s defaults (the shipped FisheyeSuperPoint, automatic
//! precision; `_fp32`: fp32) — the library call the Python package's `Detector.detect` makes.
//! `docs/bench/python_detect.py` runs this bench and times `Detector.detect` on the same pixels
//! back to back.
//!
//! The frame is `$FSP_BENCH_IMAGE`, else the Double Sphere fixture photograph (640×480).

use criterion::{criterion_group, criterion_main, Criterion};
use pipeline::detect::DetectorOptions;
use pipeline::in_memory::ImageDetector;
use pipeline::{ComputeChoice, PrecisionChoice};
use std::path::PathBuf;
use std::time::Duration;

fn frame() -> Option<image::DynamicImage> {
    let path = match std::env::var_os("FSP_BENCH_IMAGE") {
        Some(p) => PathBuf::from(p),
        None => test_support::require_fixture("realfisheye/double-sphere/sample.jpg")?,
    };
    Some(datasets::image_file::open(&path).unwrap_or_else(|e| panic!("{e:#}")))
}

fn detect(c: &mut Criterion) {
    let Some(img) = frame() else { return };
    let img = image::DynamicImage::ImageRgb8(img.to_rgb8());
    let mut g = c.benchmark_group("in_memory");
    g.sample_size(20).warm_up_time(Duration::from_secs(2)).measurement_time(Duration::from_secs(8));
    for (precision, suffix) in [(PrecisionChoice::Auto, ""), (PrecisionChoice::Fp32, "_fp32")] {
        let options = DetectorOptions {
            compute: ComputeChoice { precision, ..Default::default() },
            ..Default::default()
        };
        let detector = ImageDetector::new(options).expect("the shipped FisheyeSuperPoint");
        let name = format!("detect_{}x{}{suffix}", img.width(), img.height());
        g.bench_function(name, |b| b.iter(|| detector.detect(&img, "frame").unwrap()));
    }
    g.finish();
}

criterion_group!(benches, detect);
criterion_main!(benches);
