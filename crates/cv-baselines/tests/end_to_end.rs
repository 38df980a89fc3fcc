//! Baselines through the metrics on a synthetic homography pair: the image and its warp by a known
//! H (OpenCV `warpPerspective`), so any x/y swap, rounding or alignment bug between detections,
//! descriptors and the metrics shows up as a failed pair.

use cv_baselines::baseline;
use image::GrayImage;
use metrics::{homography_accuracy, repeatability, RansacParams};
use opencv::core::{Mat, Scalar, Size, BORDER_CONSTANT};
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use warp_lut::Homography;

const W: u32 = 320;
const H: u32 = 240;

/// Random filled rectangles and discs of random grey levels over a gentle gradient: many corners
/// and distinctive local structure for descriptors.
fn scene(seed: u64) -> GrayImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut img = GrayImage::from_fn(W, H, |x, y| image::Luma([(60 + (x + y) / 6) as u8]));
    for _ in 0..150 {
        let (x0, y0) = (rng.random_range(0..W) as i64, rng.random_range(0..H) as i64);
        let (w, h) = (rng.random_range(5..40) as i64, rng.random_range(5..40) as i64);
        let v: u8 = rng.random();
        let disc = rng.random_bool(0.3);
        for y in y0.max(0)..(y0 + h).min(H as i64) {
            for x in x0.max(0)..(x0 + w).min(W as i64) {
                let dx = (x - x0 - w / 2) as f64 / (w as f64 / 2.0);
                let dy = (y - y0 - h / 2) as f64 / (h as f64 / 2.0);
                if !disc || dx * dx + dy * dy <= 1.0 {
                    img.put_pixel(x as u32, y as u32, image::Luma([v]));
                }
            }
        }
    }
    img
}

fn warp(img: &GrayImage, h: &[[f64; 3]; 3]) -> GrayImage {
    let src = Mat::new_rows_cols_with_data(H as i32, W as i32, img.as_raw()).unwrap();
    let m = Mat::from_slice_2d(h).unwrap();
    let mut dst = Mat::default();
    opencv::imgproc::warp_perspective(
        &src,
        &mut dst,
        &m,
        Size::new(W as i32, H as i32),
        opencv::imgproc::INTER_LINEAR,
        BORDER_CONSTANT,
        Scalar::all(0.0),
    )
    .unwrap();
    GrayImage::from_raw(W, H, dst.data_bytes().unwrap().to_vec()).unwrap()
}

#[test]
fn baselines_score_well_on_a_known_homography_pair() {
    let h = [[0.97, 0.08, 6.0], [-0.05, 1.02, 4.0], [5e-5, -4e-5, 1.0]];
    let mapping = Homography::new(h, [W, H], [W, H]).unwrap();
    let a = scene(3);
    let b = warp(&a, &h);
    for name in ["harris", "shi-tomasi", "fast", "sift", "orb"] {
        let det = baseline(name).unwrap();
        let (da, db) = (det.detect(&a, 4, 300).unwrap(), det.detect(&b, 4, 300).unwrap());
        let rep = repeatability(&da, &db, &mapping, 300, 3.0).repeatability.unwrap();
        eprintln!("{name}: repeatability {rep:.3} ({} / {} points)", da.len(), db.len());
        // Chance level for 300 random points in 320×240 is about 0.1.
        assert!(rep > 0.3, "{name}: repeatability {rep}");
        if det.has_descriptors() {
            let (da, db) = (det.detect(&a, 4, 1000).unwrap(), det.detect(&b, 4, 1000).unwrap());
            let hc = homography_accuracy(&da, &db, &mapping, 1000, 3.0, &RansacParams::opencv(3.0)).unwrap();
            eprintln!("{name}: {hc:?}");
            assert!(hc.correct, "{name}: {hc:?}");
        }
    }
}
