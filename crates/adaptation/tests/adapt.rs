//! Adaptation against cases whose answer is known exactly.

use adaptation::{adapt, AdaptationConfig, MapSource, OwnedMapSource, ViewWeight};
use anyhow::Result;
use warp_lut::{GrayF32, Homography};

const W: u32 = 32;
const H: u32 = 24;

fn translation(dx: f64, dy: f64) -> Homography {
    Homography::new([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]], [W, H], [W, H]).unwrap()
}

/// A smooth test image with values in (0, 1].
fn image() -> GrayF32 {
    GrayF32::from_fn(W, H, |x, y| {
        image::Luma([0.2 + 0.5 * ((x as f32 * 0.3).sin() * (y as f32 * 0.2).cos()).abs()])
    })
}

/// An equivariant "detector": the probability map is the image itself.
fn echo(batch: &[GrayF32]) -> Result<Vec<GrayF32>> {
    Ok(batch.to_vec())
}

fn config(num: usize, erosion: u32) -> AdaptationConfig {
    AdaptationConfig { num, erosion_radius: erosion, threshold: 0.0, ..Default::default() }
}

#[test]
fn identity_only_returns_the_detector_output() {
    let src = OwnedMapSource::from_mappings(&[translation(3.0, 0.0)]).unwrap();
    let img = image();
    let r = adapt(&img, &src, &mut echo, &config(1, 3), 0).unwrap();
    assert_eq!(r.prob.as_raw(), img.as_raw());
    assert!(r.counts.as_raw().iter().all(|&c| c == 1.0));
    assert!(r.mapping_indices.is_empty());
}

#[test]
fn integer_shifts_of_an_equivariant_detector_reproduce_it_with_known_counts() {
    // Shifts by whole pixels: bilinear sampling is exact, so wherever a pixel was seen the average of
    // an equivariant detector equals the image.
    let maps = [translation(4.0, 0.0), translation(0.0, -3.0)];
    let src = OwnedMapSource::from_mappings(&maps).unwrap();
    let img = image();
    let r = adapt(&img, &src, &mut echo, &config(3, 0), 0).unwrap();
    for (i, (&p, &v)) in r.prob.as_raw().iter().zip(img.as_raw()).enumerate() {
        assert!((p - v).abs() < 1e-6, "pixel {i}: {p} vs {v}");
    }
    // Pixel x lands inside B under +4 iff x < W − 4; row y under −3 iff y ≥ 3.
    for y in 0..H {
        for x in 0..W {
            let expect = 1.0 + f32::from(x < W - 4) + f32::from(y >= 3);
            assert_eq!(r.counts.get_pixel(x, y)[0], expect, "count at ({x}, {y})");
        }
    }
}

#[test]
fn erosion_removes_the_warped_border_from_counts() {
    let src = OwnedMapSource::from_mappings(&[translation(4.0, 0.0)]).unwrap();
    let r = adapt(&image(), &src, &mut echo, &config(2, 2), 0).unwrap();
    // M on A is x < W − 4, eroded by 2 → x < W − 6 (the frame itself does not erode).
    for x in 0..W {
        let expect = 1.0 + f32::from(x < W - 6);
        assert_eq!(r.counts.get_pixel(x, 10)[0], expect, "x = {x}");
    }
}

#[test]
fn a_detector_fixed_in_warped_coordinates_is_averaged_back() {
    // The detector fires at B-pixel (10, 10) whatever it sees: after unwarping, mapping F_i puts the
    // response at F_i⁻¹(10, 10). Identity + shift (+5, 0): responses at (10, 10) and (5, 10), each
    // averaged with its count (2 at both pixels).
    let src = OwnedMapSource::from_mappings(&[translation(5.0, 0.0)]).unwrap();
    let mut fixed = |batch: &[GrayF32]| -> Result<Vec<GrayF32>> {
        Ok(batch
            .iter()
            .map(|b| {
                GrayF32::from_fn(b.width(), b.height(), |x, y| image::Luma([f32::from(x == 10 && y == 10)]))
            })
            .collect())
    };
    let cfg = AdaptationConfig { num: 2, erosion_radius: 0, threshold: 0.1, nms: 4, ..Default::default() };
    let r = adapt(&image(), &src, &mut fixed, &cfg, 0).unwrap();
    assert_eq!(r.prob.get_pixel(10, 10)[0], 0.5);
    assert_eq!(r.prob.get_pixel(5, 10)[0], 0.5);
    let mut pts = r.keypoints.points.clone();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
    assert_eq!(pts, vec![[5.0, 10.0], [10.0, 10.0]]);
}

#[test]
fn batching_does_not_change_the_result() {
    let maps: Vec<Homography> = (0..7).map(|i| translation(0.37 * i as f64, -0.21 * i as f64)).collect();
    let src = OwnedMapSource::from_mappings(&maps).unwrap();
    let img = image();
    let a = adapt(&img, &src, &mut echo, &AdaptationConfig { batch: 1, ..config(8, 3) }, 0).unwrap();
    let b = adapt(&img, &src, &mut echo, &AdaptationConfig { batch: 3, ..config(8, 3) }, 0).unwrap();
    assert_eq!(a.prob.as_raw(), b.prob.as_raw());
    assert_eq!(a.counts.as_raw(), b.counts.as_raw());
}

#[test]
fn a_subset_of_a_larger_source_is_seeded_per_image() {
    let maps: Vec<Homography> = (0..20).map(|i| translation(i as f64 * 0.1, 0.0)).collect();
    let src = OwnedMapSource::from_mappings(&maps).unwrap();
    assert_eq!(src.len(), 20);
    let img = image();
    let cfg = config(6, 0);
    let a = adapt(&img, &src, &mut echo, &cfg, 7).unwrap();
    let b = adapt(&img, &src, &mut echo, &cfg, 7).unwrap();
    let c = adapt(&img, &src, &mut echo, &cfg, 8).unwrap();
    assert_eq!(a.mapping_indices.len(), 5);
    assert_eq!(a.mapping_indices, b.mapping_indices);
    assert_ne!(a.mapping_indices, c.mapping_indices);
    assert!(a.mapping_indices.iter().all(|&i| i < 20));
}

#[test]
fn wrong_sizes_are_errors() {
    let src = OwnedMapSource::from_mappings(&[translation(1.0, 0.0)]).unwrap();
    let small = GrayF32::new(W / 2, H);
    let err = adapt(&small, &src, &mut echo, &config(2, 0), 0).unwrap_err();
    assert!(err.to_string().contains("mappings are for"), "{err}");
    let mut bad =
        |b: &[GrayF32]| -> Result<Vec<GrayF32>> { Ok(b.iter().map(|_| GrayF32::new(3, 3)).collect()) };
    let err = adapt(&image(), &src, &mut bad, &config(2, 0), 0).unwrap_err();
    assert!(err.to_string().contains("map for a"), "{err}");
}

#[test]
fn a_source_smaller_than_num_is_an_error_not_a_silent_cap() {
    let maps = [translation(4.0, 0.0), translation(0.0, -3.0)];
    let src = OwnedMapSource::from_mappings(&maps).unwrap();
    // the identity and two mappings: exactly what the source holds
    assert!(adapt(&image(), &src, &mut echo, &config(3, 0), 0).is_ok());
    let err = adapt(&image(), &src, &mut echo, &config(4, 0), 0).unwrap_err().to_string();
    assert!(err.contains("num = 4") && err.contains("holds only 2"), "{err}");
}

/// A detector that answers view `i` of its batch with the constant `values[i]`.
fn constant_per_view(values: &'static [f32]) -> impl FnMut(&[GrayF32]) -> Result<Vec<GrayF32>> {
    move |batch: &[GrayF32]| {
        Ok(batch
            .iter()
            .zip(values)
            .map(|(img, &v)| GrayF32::from_pixel(img.width(), img.height(), image::Luma([v])))
            .collect())
    }
}

#[test]
fn resolution_weights_count_a_shrinking_view_by_its_area_scale() {
    // view 1 shows A at half its size: F(x) = x/2, |det J| = 1/4
    let half =
        Homography::new([[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 1.0]], [32, 24], [32, 24]).unwrap();
    let twice =
        Homography::new([[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]], [32, 24], [32, 24]).unwrap();
    let img = image();
    for (mapping, scale) in [(half, 0.25f32), (twice, 1.0)] {
        let source = OwnedMapSource::from_mappings(&[mapping]).unwrap();
        // the identity sees 0, the other view 1: the average is the other view's share of the weight
        let run = |view_weight| {
            let cfg = AdaptationConfig { view_weight, ..config(2, 0) };
            adapt(&img, &source, &mut constant_per_view(&[0.0, 1.0]), &cfg, 0).unwrap()
        };
        let (equal, weighted) = (run(ViewWeight::Equal), run(ViewWeight::Resolution));
        // a pixel both views see, away from where the second view's map leaves B
        let (x, y) = (6, 5);
        assert_eq!(equal.counts.get_pixel(x, y)[0], 2.0);
        assert_eq!(weighted.counts.get_pixel(x, y)[0], 2.0, "counts stay the number of views");
        assert!((equal.prob.get_pixel(x, y)[0] - 0.5).abs() < 1e-6);
        let expected = scale / (1.0 + scale);
        let got = weighted.prob.get_pixel(x, y)[0];
        assert!((got - expected).abs() < 1e-5, "scale {scale}: {got} vs {expected}");
    }
}
