//! Sub-pixel positions of the classical baselines: Harris and Shi–Tomasi by `cornerSubPix` on
//! corners drawn at known sub-pixel positions, SIFT at its own positions, FAST and ORB unchanged.

use cv_baselines::{baseline, baseline_with, BASELINE_NAMES};
use image::GrayImage;

/// Dark squares of side 12 px on a bright ground, their top-left corners at the sub-pixel
/// positions returned, drawn with exact area coverage (pixel `(i, j)` covers
/// `[i − 0.5, i + 0.5] × [j − 0.5, j + 0.5]`, `docs/conventions.md` §1).
fn squares() -> (GrayImage, Vec<[f64; 2]>) {
    let (w, h) = (160u32, 120u32);
    // fractional parts spread over (−0.5, 0.5) along each axis
    let fx = [0.1, 0.3, 0.45, -0.2, -0.4, 0.0, 0.25, -0.35, 0.15, -0.1, 0.4, -0.45];
    let fy = [-0.3, 0.2, -0.45, 0.35, 0.05, -0.15, 0.4, -0.05, 0.3, -0.4, 0.15, 0.45];
    let corners: Vec<[f64; 2]> = (0..12)
        .map(|k| [20.0 + 36.0 * (k % 4) as f64 + fx[k], 18.0 + 34.0 * (k / 4) as f64 + fy[k]])
        .collect();
    let cover = |lo: f64, hi: f64, i: f64| ((i + 0.5).min(hi) - (i - 0.5).max(lo)).clamp(0.0, 1.0);
    let img = GrayImage::from_fn(w, h, |x, y| {
        let dark: f64 = corners
            .iter()
            .map(|c| cover(c[0], c[0] + 12.0, x as f64) * cover(c[1], c[1] + 12.0, y as f64))
            .sum();
        image::Luma([(220.0 - 180.0 * dark).round() as u8])
    });
    (img, corners)
}

/// For each true corner, the detection nearest it (within 3 px: a Harris maximum lies about a pixel
/// inside an ideal corner), as `(refined error, pixel error)`.
fn errors(points: &[[f32; 2]], integer: &[[f32; 2]], corners: &[[f64; 2]]) -> Vec<(f64, f64)> {
    let dist = |p: [f32; 2], c: [f64; 2]| (p[0] as f64 - c[0]).hypot(p[1] as f64 - c[1]);
    corners
        .iter()
        .filter_map(|&c| {
            let i =
                (0..integer.len()).min_by(|&a, &b| dist(integer[a], c).total_cmp(&dist(integer[b], c)))?;
            (dist(integer[i], c) < 3.0).then(|| (dist(points[i], c), dist(integer[i], c)))
        })
        .collect()
}

#[test]
fn harris_and_shi_tomasi_corners_are_refined_towards_the_true_corner_within_their_pixel() {
    let (img, corners) = squares();
    for name in ["harris", "shi"] {
        let off = baseline(name).unwrap().detect_inside(&img, 4, 200, 4).unwrap();
        let on = baseline_with(name, true).unwrap().detect_inside(&img, 4, 200, 4).unwrap();
        assert!(baseline_with(name, true).unwrap().subpixel().contains("cornerSubPix"));
        // the same points, scores and order; each moved at most half a pixel per axis
        assert_eq!((on.len(), &on.scores), (off.len(), &off.scores), "{name}");
        for (a, b) in on.points.iter().zip(&off.points) {
            assert!((a[0] - b[0]).abs() <= 0.5 && (a[1] - b[1]).abs() <= 0.5, "{name}: {a:?} from {b:?}");
        }
        // every corner's point moves towards it (cornerSubPix converges to the corner; the clamp
        // stops it at the pixel's edge), and on average by a good part of the way
        let e = errors(&on.points, &off.points, &corners);
        assert_eq!(e.len(), corners.len(), "{name}: every corner has a point near it");
        for (refined, pixel) in &e {
            assert!(refined < pixel, "{name}: refined {refined:.3} px, pixel {pixel:.3} px");
        }
        let mean = |f: fn(&(f64, f64)) -> f64| e.iter().map(f).sum::<f64>() / e.len() as f64;
        let (refined, pixel) = (mean(|v| v.0), mean(|v| v.1));
        assert!(refined < 0.7 * pixel, "{name}: refined {refined:.3} px, pixel {pixel:.3} px");
    }
}

#[test]
fn sift_keeps_its_own_positions_and_fast_and_orb_have_no_refinement() {
    let (img, _) = squares();
    for name in BASELINE_NAMES {
        let off = baseline(name).unwrap().detect(&img, 4, 300).unwrap();
        let on = baseline_with(name, true).unwrap().detect(&img, 4, 300).unwrap();
        assert_eq!(baseline(name).unwrap().subpixel(), "none", "{name} off");
        assert_eq!(on.scores, off.scores, "{name}");
        assert_eq!(on.descriptors, off.descriptors, "{name}: descriptors are the detector's own");
        let moved = on.points.iter().zip(&off.points).filter(|(a, b)| a != b).count();
        match name {
            "fast" | "orb" => {
                assert_eq!(on.points, off.points, "{name} has no refinement");
                assert_eq!(baseline_with(name, true).unwrap().subpixel(), "none");
            }
            "sift" => {
                assert!(moved * 2 > on.len(), "SIFT: only {moved} of {} moved", on.len());
                for (a, b) in on.points.iter().zip(&off.points) {
                    assert!((a[0] - b[0]).abs() <= 0.5 && (a[1] - b[1]).abs() <= 0.5, "{a:?} from {b:?}");
                }
            }
            _ => assert!(moved > 0, "{name}"),
        }
    }
}
