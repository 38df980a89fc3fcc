//! The image circle of real fisheye frames (fixtures kept out of the repository, in the sibling
//! `shared/fixtures` folder of the checkout).

// A fixture under `shared/fixtures`, or `None` after a visible skip (a failure under `CI=true`).
use test_support::require_fixture as fixture;
use warp_lut::image_circle::{image_circle, DEFAULT_EROSION_PX};

/// The frame at `rel` has a black border around its image circle: a part of the frame is lit, not
/// all of it, and the corners are masked.
fn check_real_frame(rel: &str, size: [u32; 2]) {
    let Some(path) = fixture(rel) else { return };
    let img = image::open(&path).unwrap();
    let grey = warp_lut::preprocess::round_to_u8(&warp_lut::preprocess::grey_f32(&img));
    assert_eq!([grey.width(), grey.height()], size);
    let found = image_circle(&grey, None, DEFAULT_EROSION_PX).unwrap();
    eprintln!("{rel}: {}", found.summary());
    assert!(found.border.dark, "{rel}: {:?}", found.border);
    assert!(found.lit_fraction > 0.3 && found.lit_fraction < 0.97, "{rel}: {}", found.summary());
    let [w, h] = size;
    for (x, y) in [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)] {
        assert!(!found.mask.get(x, y), "{rel}: corner ({x}, {y}) is not masked");
    }
}

#[test]
fn the_ocamcalib_frame_has_a_black_border_around_its_circle() {
    check_real_frame("realfisheye/ocamcalib/img0.jpg", [1600, 1600]);
}

#[test]
fn the_double_sphere_frame_has_black_corners() {
    check_real_frame("realfisheye/double-sphere/sample.jpg", [640, 480]);
}
