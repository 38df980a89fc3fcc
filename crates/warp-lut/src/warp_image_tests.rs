//! End-to-end checks of warping images through fisheye warps: masks against point validity, the
//! unwarp∘warp round trip of a smooth image, identity warps.

use crate::test_support::{smooth_image, test_camera};
use crate::{
    remap_f32, remap_u8, FisheyeWarp, GrayF32, Identity, ImageMapping, Mask, PixelMapBuf, WarpBank,
    WarpParams, WarpSampling,
};
use fisheye_camera::inside_image;
use image::Luma;

fn bank(n: usize) -> WarpBank {
    WarpBank::sample(21, n, &WarpSampling::default()).unwrap()
}

/// Distance of `v` to the nearest edge of the image area `[−0.5, W − 0.5)` on either axis.
fn edge_distance(v: [f64; 2], size: [u32; 2]) -> f64 {
    let d = |x: f64, n: u32| (x + 0.5).abs().min((x - (n as f64 - 0.5)).abs());
    d(v[0], size[0]).min(d(v[1], size[1]))
}

#[test]
fn masks_agree_with_point_validity() {
    let cam = test_camera(96);
    let size = [96, 96];
    for &params in &bank(10).warps {
        let w = FisheyeWarp::new(cam.clone(), params).unwrap();
        let (mw, mu) = (Mask::warped(&w), Mask::unwarped(&w));
        assert!(
            mw.count() > 96 * 96 / 4 && mw.count() < 96 * 96,
            "a ±30°/±0.3 warp loses some but not most pixels"
        );
        for row in 0..96 {
            for col in 0..96 {
                let p = [col as f64, row as f64];
                for (mask, target) in [(&mw, w.inverse(p)), (&mu, w.forward(p))] {
                    let expected = target.is_some_and(|q| inside_image(q, size));
                    // f32 storage may flip a point lying within 1e-4 px of the image edge.
                    if mask.get(col, row) != expected {
                        assert!(
                            edge_distance(target.unwrap(), size) < 1e-4,
                            "pixel {p:?} of warp {params:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn unwarp_of_warp_restores_a_smooth_image_inside_the_mask() {
    let (side, margin) = (256u32, 3u32);
    let cam = test_camera(side);
    let img = smooth_image(side, side);
    for &params in &bank(4).warps {
        let w = FisheyeWarp::new(cam.clone(), params).unwrap();
        let warped = remap_u8(&img, PixelMapBuf::warp_map(&w).view());
        let warped_f = GrayF32::from_fn(side, side, |x, y| Luma([warped.get_pixel(x, y)[0] as f32]));
        let back = remap_f32(&warped_f, PixelMapBuf::unwarp_map(&w).view());
        let keep = Mask::unwarped(&w).eroded(margin);
        let (mut sum, mut n) = (0.0f64, 0usize);
        for y in margin..side - margin {
            for x in margin..side - margin {
                if keep.get(x, y) {
                    sum += (back.get_pixel(x, y)[0] as f64 - img.get_pixel(x, y)[0] as f64).abs();
                    n += 1;
                }
            }
        }
        let mean = sum / n as f64;
        assert!(n > (side * side / 4) as usize, "mask too small: {n}");
        assert!(mean <= 1.0, "mean |Δ| = {mean} grey levels for {params:?}");
        assert!(mean > 0.0, "two resamplings of a non-constant image cannot be lossless");
    }
}

#[test]
fn identity_warps_leave_images_unchanged() {
    let img = smooth_image(64, 48);
    let id = Identity { size: [64, 48] };
    assert_eq!(remap_u8(&img, PixelMapBuf::warp_map(&id).view()), img);
    // The identity Euclidean warp through the fisheye model (a full unproject/project round trip).
    let cam = test_camera(64);
    let square = smooth_image(64, 64);
    let w = FisheyeWarp::new(cam, WarpParams::IDENTITY).unwrap();
    assert_eq!(remap_u8(&square, PixelMapBuf::warp_map(&w).view()), square);
    assert_eq!(remap_u8(&square, PixelMapBuf::unwarp_map(&w).view()), square);
    assert_eq!(Mask::warped(&w).count(), 64 * 64);
    assert_eq!(w.size_a(), [64, 64]);
}
