//! Every baseline on a generated textured image; the one-pass Shi–Tomasi map against the
//! reference recipe's 600 `goodFeaturesToTrack` calls.

use cv_baselines::{baseline, shi_tomasi, DenseDetector, DenseKind, BASELINE_NAMES};
use image::GrayImage;
use keypoints::{Descriptors, NMS_IOU};
use opencv::core::{Mat, Point2f, Vector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random filled rectangles and discs of random grey levels, plus mild noise: plenty of corners.
fn textured(width: u32, height: u32, seed: u64) -> GrayImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut img = GrayImage::from_pixel(width, height, image::Luma([128]));
    for _ in 0..120 {
        let (x0, y0) = (rng.random_range(0..width) as i64, rng.random_range(0..height) as i64);
        let (w, h) = (rng.random_range(4..width / 3) as i64, rng.random_range(4..height / 3) as i64);
        let v: u8 = rng.random();
        let disc = rng.random_bool(0.3);
        for y in y0.max(0)..(y0 + h).min(height as i64) {
            for x in x0.max(0)..(x0 + w).min(width as i64) {
                let (dx, dy) =
                    ((x - x0 - w / 2) as f64 / (w as f64 / 2.0), (y - y0 - h / 2) as f64 / (h as f64 / 2.0));
                if !disc || dx * dx + dy * dy <= 1.0 {
                    img.put_pixel(x as u32, y as u32, image::Luma([v]));
                }
            }
        }
    }
    for p in img.pixels_mut() {
        p.0[0] = (p.0[0] as i32 + rng.random_range(-3..=3)).clamp(0, 255) as u8;
    }
    img
}

fn iou(a: [f32; 2], b: [f32; 2], s: f32) -> f32 {
    let inter = (s - (a[0] - b[0]).abs()).max(0.0) * (s - (a[1] - b[1]).abs()).max(0.0);
    inter / (2.0 * s * s - inter)
}

#[test]
fn every_baseline_returns_k_points_inside_with_finite_scores() {
    let img = textured(320, 240, 5);
    let (nms, k) = (4, 100);
    for name in BASELINE_NAMES {
        let det = baseline(name).unwrap();
        let d = det.detect(&img, nms, k).unwrap();
        assert_eq!(d.len(), k, "{name}: expected {k} points");
        assert_eq!(d.scores.len(), k);
        for (i, p) in d.points.iter().enumerate() {
            assert!(p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= 319.0 && p[1] <= 239.0, "{name}: {p:?} outside");
            assert_eq!(p[0].fract(), 0.0, "{name}: integer pixels");
            assert!(d.scores[i].is_finite() && d.scores[i] > 0.0, "{name}: score {}", d.scores[i]);
            if i > 0 {
                assert!(d.scores[i - 1] >= d.scores[i], "{name}: best first");
            }
            for q in &d.points[..i] {
                assert!(iou(*p, *q, nms as f32) <= NMS_IOU, "{name}: overlapping boxes");
            }
        }
        match (name, &d.descriptors) {
            ("sift", Some(Descriptors::Float { dim: 128, data })) => assert_eq!(data.len(), k * 128),
            ("orb", Some(Descriptors::Binary { bytes: 32, data })) => assert_eq!(data.len(), k * 32),
            ("sift" | "orb", other) => panic!("{name}: descriptors {other:?}"),
            (_, d) => assert!(d.is_none(), "{name} has no descriptors"),
        }
        assert_eq!(det.has_descriptors(), d.descriptors.is_some());
        assert_eq!(det.name(), name);
    }
    assert!(baseline("nope").is_err());
}

#[test]
fn shi_tomasi_equals_600_good_features_to_track_calls() {
    let img = textured(96, 72, 9);
    let fast = DenseDetector { kind: DenseKind::ShiTomasi, subpixel: false }.score_map(&img).unwrap();
    // The reference recipe, literally.
    let (w, h) = (img.width() as usize, img.height() as usize);
    let src = Mat::new_rows_cols_with_data(h as i32, w as i32, img.as_raw()).unwrap();
    let mut slow = vec![0f32; w * h];
    for i in 0..shi_tomasi::LEVELS {
        let mut corners: Vector<Point2f> = Vector::new();
        opencv::imgproc::good_features_to_track_def(&src, &mut corners, 600, shi_tomasi::level(i), 5.0)
            .unwrap();
        for c in corners.iter() {
            slow[c.y as usize * w + c.x as usize] = shi_tomasi::level(i) as f32;
        }
    }
    let nz = slow.iter().filter(|&&v| v > 0.0).count();
    assert!(nz > 50, "test image has corners ({nz})");
    assert_eq!(fast, slow);
}
