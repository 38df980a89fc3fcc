//! Augmentation keeps the ground truth consistent: photometric changes leave the points alone,
//! homographic ones move them exactly as the homography moves the image.

use synthetic_shapes::{generate, GeneratorConfig, HomographicConfig, PhotometricConfig, ShapeKind};
use warp_lut::ImageMapping;

fn base() -> GeneratorConfig {
    GeneratorConfig {
        types: vec![ShapeKind::Checkerboard, ShapeKind::Cube, ShapeKind::Star],
        ..Default::default()
    }
}

#[test]
fn photometric_changes_pixels_not_points() {
    let plain = base();
    let aug = GeneratorConfig { photometric: PhotometricConfig::default(), ..base() };
    for i in 0..10 {
        let (a, b) = (generate(&plain, 1, i).unwrap(), generate(&aug, 1, i).unwrap());
        assert_eq!(a.keypoints, b.keypoints);
        assert_eq!(a.kind, b.kind);
        assert_ne!(a.image, b.image);
        assert!(b.valid_mask.is_none());
    }
}

#[test]
fn homographic_points_and_pixels_follow_the_homography() {
    let plain = base();
    let aug = GeneratorConfig { homographic: HomographicConfig::default(), ..base() };
    let mut compared = 0;
    for i in 0..12 {
        let (a, b) = (generate(&plain, 2, i).unwrap(), generate(&aug, 2, i).unwrap());
        let h = b.homography.as_ref().expect("homography recorded");
        // Points: exactly the mapped original points that land inside the warped image, in order.
        let want: Vec<[f32; 2]> = a
            .keypoints
            .iter()
            .filter_map(|p| h.forward([p[0] as f64, p[1] as f64]))
            .filter(|q| q[0] >= -0.5 && q[1] >= -0.5 && q[0] < 159.5 && q[1] < 119.5)
            .map(|q| [q[0] as f32, q[1] as f32])
            .collect();
        assert_eq!(b.keypoints.len(), want.len(), "image {i}");
        for (p, q) in b.keypoints.iter().zip(&want) {
            assert!((p[0] - q[0]).abs() < 1e-3 && (p[1] - q[1]).abs() < 1e-3, "{p:?} vs {q:?}");
        }
        // Pixels: the warped image at x' is the original at H⁻¹·x' (bilinear), where that is well inside.
        let mask = b.valid_mask.as_ref().unwrap();
        for (y, x) in [(10u32, 10u32), (60, 80), (100, 150), (30, 120), (90, 40)] {
            let src = h.inverse([x as f64, y as f64]).unwrap();
            let (sx, sy) = (src[0], src[1]);
            if sx < 1.0 || sy < 1.0 || sx > 158.0 || sy > 118.0 {
                assert!(!mask[(y * 160 + x) as usize] || sx >= -0.5, "pixel from outside is marked valid");
                continue;
            }
            let (x0, y0) = (sx.floor() as u32, sy.floor() as u32);
            let (fx, fy) = ((sx - x0 as f64) as f32, (sy - y0 as f64) as f32);
            let g = |x: u32, y: u32| a.image.get_pixel(x, y)[0];
            let want = (g(x0, y0) * (1.0 - fx) + g(x0 + 1, y0) * fx) * (1.0 - fy)
                + (g(x0, y0 + 1) * (1.0 - fx) + g(x0 + 1, y0 + 1) * fx) * fy;
            assert!((b.image.get_pixel(x, y)[0] - want).abs() < 1e-4, "image {i} pixel ({x}, {y})");
            assert!(mask[(y * 160 + x) as usize]);
            compared += 1;
        }
    }
    assert!(compared > 20);
}

#[test]
fn augmented_generation_is_deterministic() {
    let aug = GeneratorConfig {
        photometric: PhotometricConfig::default(),
        homographic: HomographicConfig::default(),
        ..GeneratorConfig::default()
    };
    let a = synthetic_shapes::generate_range(&aug, 9, 0..16).unwrap();
    let b: Vec<_> = (0..16).map(|i| generate(&aug, 9, i).unwrap()).collect();
    assert_eq!(a, b);
}
