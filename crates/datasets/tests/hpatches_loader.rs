//! HPatches loader: the resize-adjusted homography against real resized images, and bad inputs.

use datasets::hpatches::{self, apply_homography};
use image::{Rgb, RgbImage};
use nalgebra::Matrix3;
use std::path::Path;

/// A colour image with Gaussian blobs (σ in pixels) at the given centres.
fn blobs(w: u32, h: u32, centres: &[[f64; 2]], sigma: f64) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let v: f64 = centres
            .iter()
            .map(|c| (-((x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2)) / (2.0 * sigma * sigma)).exp())
            .sum();
        let g = (20.0 + 220.0 * v.min(1.0)).round() as u8;
        Rgb([g, g, g])
    })
}

/// Intensity-weighted centroid (above the background) of the window of radius `r` around `p`.
fn centroid(img: &image::GrayImage, p: [f64; 2], r: i64) -> [f64; 2] {
    let (mut sx, mut sy, mut s) = (0.0, 0.0, 0.0);
    for y in (p[1].round() as i64 - r)..=(p[1].round() as i64 + r) {
        for x in (p[0].round() as i64 - r)..=(p[0].round() as i64 + r) {
            let v = (img[(x as u32, y as u32)][0] as f64 - 20.0).max(0.0);
            sx += v * x as f64;
            sy += v * y as f64;
            s += v;
        }
    }
    [sx / s, sy / s]
}

fn write_sequence(dir: &Path, img1: &RgbImage, others: &[(RgbImage, Matrix3<f64>)]) {
    std::fs::create_dir_all(dir).unwrap();
    img1.save(dir.join("1.ppm")).unwrap();
    for (i, (img, h)) in others.iter().enumerate() {
        img.save(dir.join(format!("{}.ppm", i + 2))).unwrap();
        hpatches::write_homography(&dir.join(format!("H_1_{}", i + 2)), h).unwrap();
    }
}

/// Points mapped before and after resizing agree: blobs at known positions in image 1 (640×480) and,
/// through a known affine H, in image n (1280×960, another size), both resized to 320×240. The
/// blob centroids measured in the resized images are related by the adjusted H' to ≪ 0.1 px, whereas
/// ignoring the half-pixel offsets (the usual `diag(s_n)·H·diag(1/s_1)`) is off by ~0.34 px here.
#[test]
fn adjusted_homography_maps_points_of_the_resized_images() {
    let d = tempfile::tempdir().unwrap();
    let h = Matrix3::new(1.1, 0.05, 37.3, -0.04, 1.15, 21.9, 0.0, 0.0, 1.0);
    let pts1 = [[150.3, 120.7], [400.2, 300.9], [520.6, 180.1], [260.5, 380.4]];
    let pts_n: Vec<[f64; 2]> = pts1.iter().map(|&p| apply_homography(&h, p).unwrap()).collect();
    let img1 = blobs(640, 480, &pts1, 6.0);
    let imgn = blobs(1280, 960, &pts_n, 6.0 * 1.1);
    let seq = d.path().join("v_blobs");
    let rest: Vec<(RgbImage, Matrix3<f64>)> = (0..5).map(|_| (imgn.clone(), h)).collect();
    write_sequence(&seq, &img1, &rest);

    let seqs = hpatches::load_sequences(d.path()).unwrap();
    let pair = hpatches::load_pair(&seqs[0], 3, [320, 240], hpatches::ResizeMode::Stretch).unwrap();
    let naive = Matrix3::new(0.25, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0)
        * h
        * Matrix3::new(2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0);
    let (mut worst, mut worst_naive) = (0.0f64, 0.0f64);
    for p in pts1 {
        let p_small = apply_homography(&hpatches::resize_matrix([640, 480], [320, 240]), p).unwrap();
        let ca = centroid(&pair.image_a, p_small, 8);
        let cb_pred = apply_homography(&pair.h, ca).unwrap();
        let cb = centroid(&pair.image_b, cb_pred, 8);
        worst = worst.max((cb[0] - cb_pred[0]).hypot(cb[1] - cb_pred[1]));
        let cb_naive = apply_homography(&naive, ca).unwrap();
        worst_naive = worst_naive.max((cb[0] - cb_naive[0]).hypot(cb[1] - cb_naive[1]));
    }
    assert!(worst < 0.05, "adjusted H misses by {worst} px");
    assert!(worst_naive > 0.15, "the test cannot tell the conventions apart ({worst_naive} px)");
}

#[test]
fn resized_homography_composes_with_resizes() {
    // Property: for random H and sizes, H'·S_a(p) = S_b(H·p).
    let h = Matrix3::new(0.9, 0.1, 12.0, -0.05, 1.2, -7.0, 1e-4, -2e-4, 1.0);
    for (sa, ta, sb, tb) in
        [([640, 480], [320, 240], [700, 500], [320, 240]), ([800, 600], [640, 480], [600, 450], [640, 480])]
    {
        let hr = hpatches::resized_homography(&h, sa, ta, sb, tb);
        for p in [[0.0, 0.0], [123.4, 56.7], [599.0, 399.0]] {
            let lhs = apply_homography(&hr, apply_homography(&hpatches::resize_matrix(sa, ta), p).unwrap())
                .unwrap();
            let rhs =
                apply_homography(&hpatches::resize_matrix(sb, tb), apply_homography(&h, p).unwrap()).unwrap();
            assert!((lhs[0] - rhs[0]).abs() < 1e-9 && (lhs[1] - rhs[1]).abs() < 1e-9);
        }
    }
}

#[test]
fn small_images_are_enlarged_and_large_ones_shrunk() {
    let d = tempfile::tempdir().unwrap();
    let small = blobs(200, 150, &[[100.0, 75.0]], 10.0);
    let rest: Vec<(RgbImage, Matrix3<f64>)> = (0..5).map(|_| (small.clone(), Matrix3::identity())).collect();
    write_sequence(&d.path().join("i_small"), &small, &rest);
    let seqs = hpatches::load_sequences(d.path()).unwrap();
    let pair = hpatches::load_pair(&seqs[0], 2, [320, 240], hpatches::ResizeMode::Stretch).unwrap();
    assert_eq!(pair.image_a.dimensions(), (320, 240));
    let c = centroid(&pair.image_a, [159.5, 119.5], 30);
    // Centre of the blob: (100 + 0.5)·1.6 − 0.5 = 160.3, (75 + 0.5)·1.6 − 0.5 = 120.3.
    assert!((c[0] - 160.3).abs() < 0.1 && (c[1] - 120.3).abs() < 0.1, "{c:?}");
}

#[test]
fn missing_files_and_malformed_homographies_are_named() {
    let d = tempfile::tempdir().unwrap();
    let img = RgbImage::from_pixel(16, 12, Rgb([1, 2, 3]));
    let rest: Vec<(RgbImage, Matrix3<f64>)> = (0..5).map(|_| (img.clone(), Matrix3::identity())).collect();
    let seq = d.path().join("v_bad");
    write_sequence(&seq, &img, &rest);
    assert!(hpatches::load_sequences(d.path()).is_ok());

    std::fs::remove_file(seq.join("4.ppm")).unwrap();
    let e = format!("{:#}", hpatches::load_sequences(d.path()).unwrap_err());
    assert!(e.contains("missing image") && e.contains("4.ppm"), "{e}");
    img.save(seq.join("4.ppm")).unwrap();

    std::fs::write(seq.join("H_1_5"), "1 0 0\n0 1 0\n0 0\n").unwrap();
    let e = format!("{:#}", hpatches::load_sequences(d.path()).unwrap_err());
    assert!(e.contains("H_1_5") && e.contains("9 numbers"), "{e}");
    std::fs::remove_file(seq.join("H_1_5")).unwrap();
    let e = format!("{:#}", hpatches::load_sequences(d.path()).unwrap_err());
    assert!(e.contains("missing homography") && e.contains("H_1_5"), "{e}");

    std::fs::write(seq.join("H_1_5"), "1 0 0 0 1 0 0 0 1").unwrap();
    std::fs::write(seq.join("2.ppm"), b"P6 garbage").unwrap();
    let seqs = hpatches::load_sequences(d.path()).unwrap();
    let e =
        format!("{:#}", hpatches::load_pair(&seqs[0], 2, [8, 6], hpatches::ResizeMode::Crop).unwrap_err());
    assert!(e.contains("2.ppm"), "{e}");

    let empty = tempfile::tempdir().unwrap();
    let e = format!("{:#}", hpatches::load_sequences(empty.path()).unwrap_err());
    assert!(e.contains("no HPatches sequence"), "{e}");
}

/// Crop resizing (the default) keeps the aspect ratio and crops the centre; the adjusted H maps the
/// blob centres measured in the cropped images onto each other, for a landscape image 1 with a
/// portrait image n and the other way round, and stretch resizing stays right on the same files.
#[test]
fn crop_and_stretch_homographies_map_measured_blob_centres() {
    use hpatches::ResizeMode;
    // image 1 → image n: a similarity (blobs stay round), n of another size and aspect ratio
    let h = Matrix3::new(0.8, 0.0, 40.0, 0.0, 0.8, 250.0, 0.0, 0.0, 1.0);
    let cases = [([640u32, 480u32], [600u32, 900u32]), ([480, 720], [800, 560])];
    for (size1, size_n) in cases {
        let d = tempfile::tempdir().unwrap();
        // blobs near the centre of image 1, where both crops keep them
        let c1 = [size1[0] as f64 / 2.0, size1[1] as f64 / 2.0];
        let pts1: Vec<[f64; 2]> = [[-60.0, -40.0], [55.0, -30.0], [-35.0, 45.0], [50.0, 35.0]]
            .iter()
            .map(|o| [c1[0] + o[0], c1[1] + o[1]])
            .collect();
        let h_case = {
            // keep the blobs of image n near its centre too: re-centre the translation per case
            let cn = [size_n[0] as f64 / 2.0, size_n[1] as f64 / 2.0];
            Matrix3::new(
                h[(0, 0)],
                0.0,
                cn[0] - 0.8 * c1[0] + 3.7,
                0.0,
                h[(1, 1)],
                cn[1] - 0.8 * c1[1] - 2.3,
                0.0,
                0.0,
                1.0,
            )
        };
        let pts_n: Vec<[f64; 2]> = pts1.iter().map(|&p| apply_homography(&h_case, p).unwrap()).collect();
        let img1 = blobs(size1[0], size1[1], &pts1, 7.0);
        let imgn = blobs(size_n[0], size_n[1], &pts_n, 7.0 * 0.8);
        let rest: Vec<(RgbImage, Matrix3<f64>)> = (0..5).map(|_| (imgn.clone(), h_case)).collect();
        write_sequence(&d.path().join("v_aspect"), &img1, &rest);
        let seqs = hpatches::load_sequences(d.path()).unwrap();
        for mode in [ResizeMode::Crop, ResizeMode::Stretch] {
            let pair = hpatches::load_pair(&seqs[0], 2, [320, 240], mode).unwrap();
            assert_eq!(pair.image_a.dimensions(), (320, 240));
            assert_eq!(pair.image_b.dimensions(), (320, 240));
            let t1 = hpatches::resize_transform(size1, [320, 240], mode);
            let mut worst = 0.0f64;
            for &p in &pts1 {
                let ca = centroid(&pair.image_a, apply_homography(&t1.matrix, p).unwrap(), 7);
                let cb_pred = apply_homography(&pair.h, ca).unwrap();
                let cb = centroid(&pair.image_b, cb_pred, 7);
                worst = worst.max((cb[0] - cb_pred[0]).hypot(cb[1] - cb_pred[1]));
            }
            // stretching squashes the blobs of a portrait image; their centroids still follow H
            assert!(worst < 0.15, "{mode:?} {size1:?} → {size_n:?}: adjusted H misses by {worst} px");
        }
        // crop keeps one scale for both axes: image 1's blob spacing is scaled equally in x and y
        let t = hpatches::resize_transform(size1, [320, 240], ResizeMode::Crop);
        let (sx, sy) = (t.matrix[(0, 0)], t.matrix[(1, 1)]);
        assert!((sx - sy).abs() < 0.01 * sx, "{sx} vs {sy}");
        assert!(t.resized[0] >= 320 && t.resized[1] >= 240 && (t.resized[0] == 320 || t.resized[1] == 240));
    }
    // the crop is centred: 640×480 → 320×240 needs none, 480×720 → 320×480 then rows 120..360
    let t = hpatches::resize_transform([480, 720], [320, 240], ResizeMode::Crop);
    assert_eq!((t.resized, t.crop_origin), ([320, 480], [0, 120]));
    assert_eq!(hpatches::resize_transform([640, 480], [320, 240], ResizeMode::Crop).crop_origin, [0, 0]);
}

#[test]
fn images_too_small_for_the_protocol_are_named_with_the_minimum() {
    let d = tempfile::tempdir().unwrap();
    let img = blobs(200, 150, &[[100.0, 75.0]], 10.0);
    let mut rest: Vec<(RgbImage, Matrix3<f64>)> =
        (0..5).map(|_| (img.clone(), Matrix3::identity())).collect();
    rest[2].0 = blobs(8, 8, &[[4.0, 4.0]], 2.0);
    write_sequence(&d.path().join("v_tiny"), &img, &rest);
    let seqs = hpatches::load_sequences(d.path()).unwrap();
    // 200×150 reaches 320×240 enlarged 1.6×; the 8×8 image 4.ppm would be enlarged 40×
    let e = format!("{:#}", hpatches::check_image_sizes(&seqs, [320, 240], "--rep-size").unwrap_err());
    assert!(e.contains("4.ppm is 8×8") && e.contains("at least 80×60") && e.contains("--rep-size"), "{e}");
    rest[2].0 = img.clone();
    write_sequence(&d.path().join("v_tiny"), &img, &rest);
    hpatches::check_image_sizes(&seqs, [320, 240], "--rep-size").unwrap();
    // at 640×480 the minimum is 160×120: 200×150 still fits, 150×112 would not
    hpatches::check_image_sizes(&seqs, [640, 480], "--hc-size").unwrap();
    assert!(hpatches::check_image_sizes(&seqs, [1000, 800], "--hc-size").is_err());
}
