//! Image preprocessing of SPEC §9 used by the loaders: grey conversion, centre crop, area resize,
//! 8-bit rounding. Grey images here are `f32` in `[0, 255]` (not yet divided by 255).

use image::{DynamicImage, GrayImage, ImageBuffer, Luma};

/// A grey image of `f32` values in `[0, 255]`.
pub type GreyF32 = ImageBuffer<Luma<f32>, Vec<f32>>;

/// `0.299 R + 0.587 G + 0.114 B` in float (grey inputs pass through).
pub fn grey(img: &DynamicImage) -> GreyF32 {
    match img {
        DynamicImage::ImageLuma8(g) => {
            GreyF32::from_fn(g.width(), g.height(), |x, y| Luma([g[(x, y)][0] as f32]))
        }
        _ => {
            let rgb = img.to_rgb8();
            GreyF32::from_fn(rgb.width(), rgb.height(), |x, y| {
                let p = rgb[(x, y)].0;
                Luma([0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32])
            })
        }
    }
}

/// Offset `[x0, y0]` and side of the centre square crop: `floor((W − H)/2)` along the longer side.
pub fn centre_square(size: [u32; 2]) -> ([u32; 2], u32) {
    let s = size[0].min(size[1]);
    ([(size[0] - s) / 2, (size[1] - s) / 2], s)
}

/// Centre-crop to a square (see [`centre_square`]).
pub fn centre_crop(img: &GreyF32) -> GreyF32 {
    let (off, s) = centre_square([img.width(), img.height()]);
    image::imageops::crop_imm(img, off[0], off[1], s, s).to_image()
}

/// Per-axis resampling weights: output index → list of (input index, weight).
/// Downscaling averages the input area each output pixel covers (OpenCV `INTER_AREA`); upscaling
/// interpolates linearly at `x = (x' + 0.5)/s − 0.5` (clamped), as `INTER_AREA` does for enlargement.
fn axis_weights(n_in: u32, n_out: u32) -> Vec<Vec<(usize, f32)>> {
    let scale = n_in as f64 / n_out as f64; // input pixels per output pixel
    (0..n_out)
        .map(|o| {
            if scale >= 1.0 {
                let (lo, hi) = (o as f64 * scale, (o as f64 + 1.0) * scale);
                let mut w = Vec::new();
                let mut i = lo.floor() as usize;
                while (i as f64) < hi && i < n_in as usize {
                    let a = (i as f64).max(lo);
                    let b = ((i + 1) as f64).min(hi);
                    if b > a {
                        w.push((i, ((b - a) / scale) as f32));
                    }
                    i += 1;
                }
                w
            } else {
                let x = ((o as f64 + 0.5) * scale - 0.5).clamp(0.0, (n_in - 1) as f64);
                let i0 = x.floor() as usize;
                let i1 = (i0 + 1).min(n_in as usize - 1);
                let f = (x - i0 as f64) as f32;
                vec![(i0, 1.0 - f), (i1, f)]
            }
        })
        .collect()
}

/// Resize to `target` (`[w, h]`) with area averaging (separable).
pub fn resize_area(img: &GreyF32, target: [u32; 2]) -> GreyF32 {
    let (w, h) = (img.width(), img.height());
    if [w, h] == target {
        return img.clone();
    }
    let wx = axis_weights(w, target[0]);
    let wy = axis_weights(h, target[1]);
    let src = img.as_raw();
    // Rows first: h × target_w.
    let mut tmp = vec![0f32; h as usize * target[0] as usize];
    for y in 0..h as usize {
        let row = &src[y * w as usize..(y + 1) * w as usize];
        for (xo, ws) in wx.iter().enumerate() {
            tmp[y * target[0] as usize + xo] = ws.iter().map(|&(i, a)| a * row[i]).sum();
        }
    }
    GreyF32::from_fn(target[0], target[1], |x, y| {
        Luma([wy[y as usize].iter().map(|&(i, a)| a * tmp[i * target[0] as usize + x as usize]).sum()])
    })
}

/// Round to 8 bits with `floor(v + 0.5)`, clamped to `[0, 255]`.
pub fn to_u8(img: &GreyF32) -> GrayImage {
    GrayImage::from_fn(img.width(), img.height(), |x, y| {
        Luma([(img[(x, y)][0] + 0.5).floor().clamp(0.0, 255.0) as u8])
    })
}
