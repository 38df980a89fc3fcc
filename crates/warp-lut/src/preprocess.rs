//! Test-image preprocessing (`docs/conventions.md` §8), general enough for every dataset:
//! grey `0.299 R + 0.587 G + 0.114 B` in float (0..255 scale), centre-crop to a square with offset
//! `floor((W − H)/2)` along the longer side, area-averaging downscale with OpenCV `INTER_AREA`
//! semantics (non-integer factors included), rounding to 8 bits with `floor(v + 0.5)`.
//!
//! The camera follows the image with `FisheyeCamera::square_resized(side)` (same crop offset).
//! [`square_frame`] also pads a frame to a square instead (`SquareFraming::Pad`), with
//! `FisheyeCamera::square_framed` for its camera.

use crate::GrayF32;
use anyhow::{ensure, Result};
use fisheye_camera::SquareFraming;
use image::{DynamicImage, GrayImage, ImageBuffer, Luma, Pixel};

/// Grey levels in `0..=255` as `f32`: 8-bit grey is taken as is, colour is
/// `0.299 R + 0.587 G + 0.114 B` (alpha ignored), other depths are scaled to the 8-bit range first.
pub fn grey_f32(img: &DynamicImage) -> GrayF32 {
    let (w, h) = (img.width(), img.height());
    let weigh = |r: f32, g: f32, b: f32| 0.299 * r + 0.587 * g + 0.114 * b;
    match img {
        DynamicImage::ImageLuma8(g) => GrayF32::from_fn(w, h, |x, y| Luma([g.get_pixel(x, y)[0] as f32])),
        DynamicImage::ImageRgb8(c) => GrayF32::from_fn(w, h, |x, y| {
            let [r, g, b] = c.get_pixel(x, y).0;
            Luma([weigh(r as f32, g as f32, b as f32)])
        }),
        DynamicImage::ImageRgba8(c) => GrayF32::from_fn(w, h, |x, y| {
            let [r, g, b, _] = c.get_pixel(x, y).0;
            Luma([weigh(r as f32, g as f32, b as f32)])
        }),
        other => {
            let c = other.to_rgb32f();
            GrayF32::from_fn(w, h, |x, y| {
                let [r, g, b] = c.get_pixel(x, y).0;
                Luma([255.0 * weigh(r, g, b)])
            })
        }
    }
}

/// Offset `[x0, y0]` and side of the centred square crop of a `[W, H]` image:
/// `floor((W − H)/2)` along the longer side, 0 along the shorter.
pub fn centre_crop_square_offset(size: [u32; 2]) -> ([u32; 2], u32) {
    let ([x0, y0], side) = SquareFraming::Crop.square(size);
    ([x0 as u32, y0 as u32], side)
}

/// The centred square crop of any image ([`centre_crop_square_offset`]).
pub fn centre_crop_square<P: Pixel + 'static>(
    img: &ImageBuffer<P, Vec<P::Subpixel>>,
) -> ImageBuffer<P, Vec<P::Subpixel>> {
    square_frame(img, SquareFraming::Crop)
}

/// The square `framing` makes of `img` ([`SquareFraming::square`]): its centred crop, or the whole
/// image centred on a square of zero (black) padding.
pub fn square_frame<P: Pixel + 'static>(
    img: &ImageBuffer<P, Vec<P::Subpixel>>,
    framing: SquareFraming,
) -> ImageBuffer<P, Vec<P::Subpixel>> {
    let ([x0, y0], side) = framing.square([img.width(), img.height()]);
    match framing {
        SquareFraming::Crop => image::imageops::crop_imm(img, x0 as u32, y0 as u32, side, side).to_image(),
        SquareFraming::Pad => {
            let mut out = ImageBuffer::new(side, side);
            image::imageops::replace(&mut out, img, -x0, -y0);
            out
        }
    }
}

/// One axis of OpenCV's `INTER_AREA` decimation table: for each destination index, the source
/// indices and weights (`overlap of [d·s, (d+1)·s) with [i, i+1)` / cell width, slivers ≤ 1e-3 px
/// dropped as OpenCV does), `s = src/dst ≥ 1`.
fn area_weights(src: usize, dst: usize) -> Vec<Vec<(usize, f64)>> {
    let scale = 1.0 / (dst as f64 / src as f64);
    (0..dst)
        .map(|d| {
            let f1 = d as f64 * scale;
            let f2 = f1 + scale;
            let cell = scale.min(src as f64 - f1);
            let s2 = (f2.floor() as usize).min(src - 1);
            let s1 = (f1.ceil() as usize).min(s2);
            let mut taps = Vec::with_capacity(scale.ceil() as usize + 2);
            if s1 as f64 - f1 > 1e-3 {
                taps.push((s1 - 1, (s1 as f64 - f1) / cell));
            }
            taps.extend((s1..s2).map(|s| (s, 1.0 / cell)));
            if f2 - s2 as f64 > 1e-3 {
                taps.push((s2, (f2 - s2 as f64).min(1.0).min(cell) / cell));
            }
            taps
        })
        .collect()
}

/// Area-averaging downscale to `new_size` (OpenCV `INTER_AREA` semantics; each output pixel is the
/// mean of the source over its footprint). Errors when asked to enlarge either axis.
pub fn resize_area(img: &GrayF32, new_size: [u32; 2]) -> Result<GrayF32> {
    let (sw, sh) = (img.width() as usize, img.height() as usize);
    let [dw, dh] = new_size.map(|v| v as usize);
    ensure!(dw > 0 && dh > 0, "area resize to {dw}×{dh}: size must be positive");
    ensure!(dw <= sw && dh <= sh, "area resize only shrinks: {sw}×{sh} → {dw}×{dh} would enlarge the image");
    if (dw, dh) == (sw, sh) {
        return Ok(img.clone());
    }
    let (wx, wy) = (area_weights(sw, dw), area_weights(sh, dh));
    let src = img.as_raw();
    // Horizontal pass (f64), then vertical.
    let mut tmp = vec![0f64; sh * dw];
    for y in 0..sh {
        let row = &src[y * sw..(y + 1) * sw];
        for (dx, taps) in wx.iter().enumerate() {
            tmp[y * dw + dx] = taps.iter().map(|&(s, w)| row[s] as f64 * w).sum();
        }
    }
    let mut out = vec![0f32; dw * dh];
    for (dy, taps) in wy.iter().enumerate() {
        for dx in 0..dw {
            out[dy * dw + dx] = taps.iter().map(|&(s, w)| tmp[s * dw + dx] * w).sum::<f64>() as f32;
        }
    }
    Ok(GrayF32::from_raw(dw as u32, dh as u32, out).expect("length is dw·dh"))
}

/// `floor(v + 0.5)`, clamped to `0..=255`.
pub fn round_to_u8(img: &GrayF32) -> GrayImage {
    GrayImage::from_fn(img.width(), img.height(), |x, y| {
        Luma([(img.get_pixel(x, y)[0] + 0.5).floor().clamp(0.0, 255.0) as u8])
    })
}

/// The whole `docs/conventions.md` §8 chain: grey, centre-crop to a square, area-resize to `side × side`, round.
pub fn preprocess_test_image(img: &DynamicImage, side: u32) -> Result<GrayImage> {
    let grey = centre_crop_square(&grey_f32(img));
    Ok(round_to_u8(&resize_area(&grey, [side, side])?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Rgb, RgbImage};

    #[test]
    fn grey_conversion_uses_the_spec_weights() {
        let c = RgbImage::from_fn(2, 1, |x, _| if x == 0 { Rgb([255, 0, 0]) } else { Rgb([10, 200, 30]) });
        let g = grey_f32(&DynamicImage::ImageRgb8(c));
        assert!((g.get_pixel(0, 0)[0] - 76.245).abs() < 1e-4);
        assert!((g.get_pixel(1, 0)[0] - (2.99 + 117.4 + 3.42)).abs() < 1e-4);
        let l = GrayImage::from_raw(1, 1, vec![77]).unwrap();
        assert_eq!(grey_f32(&DynamicImage::ImageLuma8(l)).get_pixel(0, 0)[0], 77.0);
    }

    #[test]
    fn crop_offset_is_floor_of_half_the_difference() {
        assert_eq!(centre_crop_square_offset([1280, 966]), ([157, 0], 966));
        assert_eq!(centre_crop_square_offset([5, 8]), ([0, 1], 5));
        let img = GrayImage::from_fn(5, 2, |x, _| Luma([x as u8]));
        assert_eq!(centre_crop_square(&img).as_raw(), &[1, 2, 1, 2]);
        // padding: the whole image in the middle of a black square, floor((H − W)/2) to its left
        let tall = GrayImage::from_raw(2, 5, (1..=10).collect()).unwrap();
        let sq = square_frame(&tall, SquareFraming::Pad);
        assert_eq!(sq.dimensions(), (5, 5));
        assert_eq!(sq.get_pixel(1, 0)[0], 1);
        assert_eq!(sq.get_pixel(2, 4)[0], 10);
        assert!((0..5)
            .all(|y| sq.get_pixel(0, y)[0] == 0 && sq.get_pixel(3, y)[0] == 0 && sq.get_pixel(4, y)[0] == 0));
    }

    /// 3×3 → 2×2 by hand: per axis, out0 = (2·v0 + v1)/3, out1 = (v1 + 2·v2)/3.
    #[test]
    fn area_resize_hand_computed() {
        let v = [0.0f32, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0, 210.0, 240.0];
        let img = GrayF32::from_raw(3, 3, v.to_vec()).unwrap();
        let out = resize_area(&img, [2, 2]).unwrap();
        // rows: r0' = (2·r0 + r1)/3 = [30, 60, 90], r1' = (r1 + 2·r2)/3 = [150, 180, 210].
        let expected = [40.0, 80.0, 160.0, 200.0];
        for (a, b) in out.as_raw().iter().zip(expected) {
            assert!((a - b).abs() < 1e-4, "{:?}", out.as_raw());
        }
        // Integer factor: plain block mean.
        let img = GrayF32::from_raw(4, 2, vec![1.0, 3.0, 5.0, 7.0, 2.0, 4.0, 6.0, 8.0]).unwrap();
        assert_eq!(resize_area(&img, [2, 1]).unwrap().as_raw(), &[2.5, 6.5]);
        assert!(resize_area(&img, [5, 1]).is_err());
    }

    /// Against an independent formula: the exact mean over each output pixel's footprint from the
    /// summed-area table (bilinear in the fractional corners, exact for a piecewise-constant image).
    #[test]
    fn area_resize_equals_footprint_mean() {
        let (sw, sh, dw, dh) = (37usize, 23usize, 10usize, 7usize);
        let img = GrayF32::from_fn(sw as u32, sh as u32, |x, y| Luma([((x * 37 + y * 101) % 256) as f32]));
        let out = resize_area(&img, [dw as u32, dh as u32]).unwrap();
        let mut sat = vec![0f64; (sw + 1) * (sh + 1)];
        for y in 0..sh {
            for x in 0..sw {
                sat[(y + 1) * (sw + 1) + x + 1] = img.get_pixel(x as u32, y as u32)[0] as f64
                    + sat[y * (sw + 1) + x + 1]
                    + sat[(y + 1) * (sw + 1) + x]
                    - sat[y * (sw + 1) + x];
            }
        }
        let s = |u: f64, v: f64| {
            let (x0, y0) = ((u.floor() as usize).min(sw - 1), (v.floor() as usize).min(sh - 1));
            let (fx, fy) = (u - x0 as f64, v - y0 as f64);
            let g = |x: usize, y: usize| sat[y * (sw + 1) + x];
            let top = g(x0, y0) * (1.0 - fx) + g(x0 + 1, y0) * fx;
            let bot = g(x0, y0 + 1) * (1.0 - fx) + g(x0 + 1, y0 + 1) * fx;
            top * (1.0 - fy) + bot * fy
        };
        let (kx, ky) = (sw as f64 / dw as f64, sh as f64 / dh as f64);
        for dy in 0..dh {
            for dx in 0..dw {
                let (u1, v1, u2, v2) =
                    (dx as f64 * kx, dy as f64 * ky, (dx + 1) as f64 * kx, (dy + 1) as f64 * ky);
                let mean = (s(u2, v2) - s(u1, v2) - s(u2, v1) + s(u1, v1)) / (kx * ky);
                let got = out.get_pixel(dx as u32, dy as u32)[0] as f64;
                assert!((got - mean).abs() < 1e-3, "({dx}, {dy}): {got} vs {mean}");
            }
        }
    }

    #[test]
    fn rounding_is_floor_of_v_plus_half() {
        let img = GrayF32::from_raw(5, 1, vec![0.49, 0.5, 1.5, 254.6, 300.0]).unwrap();
        assert_eq!(round_to_u8(&img).as_raw(), &[0, 1, 2, 255, 255]);
    }

    #[test]
    fn full_chain_on_a_colour_image() {
        let c = RgbImage::from_fn(12, 8, |x, y| Rgb([(x * 20) as u8, (y * 30) as u8, 100]));
        let out = preprocess_test_image(&DynamicImage::ImageRgb8(c.clone()), 4).unwrap();
        assert_eq!(out.dimensions(), (4, 4));
        // Output pixel (0, 0) = mean grey over source block x 2..4, y 0..2.
        let g = |x: u32, y: u32| {
            let [r, gg, b] = c.get_pixel(x, y).0;
            0.299 * r as f64 + 0.587 * gg as f64 + 0.114 * b as f64
        };
        let mean = (g(2, 0) + g(3, 0) + g(2, 1) + g(3, 1)) / 4.0;
        assert_eq!(out.get_pixel(0, 0)[0], (mean + 0.5).floor() as u8);
    }
}
