//! Bayer colour-filter mosaics, pattern `RGGB` (the RobotCar mono cameras, SPEC §3): R at (even row,
//! even column), G at (even, odd) and (odd, even), B at (odd, odd).
//!
//! Demosaicing is the bilinear method the RobotCar SDK uses (`image.py` → `colour_demosaicing`'s
//! bilinear: the masked mosaic convolved with `[[0,1,0],[1,4,1],[0,1,0]]/4` for G and
//! `[[1,2,1],[2,4,2],[1,2,1]]/4` for R and B, then truncated to 8 bits), with one difference at the
//! image border: there the SDK's mirrored convolution counts some neighbours twice (up to 1.5× too
//! bright, and wrapping past 255), whereas this implementation divides by the kernel weight of the
//! samples actually present. In the interior both give identical bytes.

use image::{GrayImage, Rgb, RgbImage};

/// Colour of the filter at pixel `(x, y)`: 0 = R, 1 = G, 2 = B.
#[inline]
pub fn rggb_channel(x: u32, y: u32) -> usize {
    match (y % 2, x % 2) {
        (0, 0) => 0,
        (1, 1) => 2,
        _ => 1,
    }
}

/// Sample an RGB image through an RGGB filter: one 8-bit value per pixel.
pub fn mosaic_rggb(rgb: &RgbImage) -> GrayImage {
    GrayImage::from_fn(rgb.width(), rgb.height(), |x, y| image::Luma([rgb[(x, y)][rggb_channel(x, y)]]))
}

/// Half-sample mirror of an index into `[0, n)` (`-1 → 0`, `n → n − 1`), scipy's `reflect` mode.
#[inline]
fn mirror(i: i64, n: i64) -> usize {
    let j = if i < 0 {
        -i - 1
    } else if i >= n {
        2 * n - i - 1
    } else {
        i
    };
    j.clamp(0, n - 1) as usize
}

/// Bilinear demosaic of an RGGB mosaic (see the module documentation for the exact method).
pub fn demosaic_rggb(raw: &GrayImage) -> RgbImage {
    const K_G: [[u32; 3]; 3] = [[0, 1, 0], [1, 4, 1], [0, 1, 0]];
    const K_RB: [[u32; 3]; 3] = [[1, 2, 1], [2, 4, 2], [1, 2, 1]];
    let (w, h) = (raw.width() as i64, raw.height() as i64);
    let interior = |x: i64, y: i64| x >= 1 && y >= 1 && x + 1 < w && y + 1 < h;
    let data = raw.as_raw();
    RgbImage::from_fn(raw.width(), raw.height(), |x, y| {
        let (x, y) = (x as i64, y as i64);
        let mut sum = [0u32; 3];
        let mut weight = [0u32; 3];
        let inside = interior(x, y);
        for dy in -1..=1i64 {
            for dx in -1..=1i64 {
                let (sx, sy) = if inside {
                    ((x + dx) as usize, (y + dy) as usize)
                } else {
                    (mirror(x + dx, w), mirror(y + dy, h))
                };
                let c = rggb_channel(sx as u32, sy as u32);
                let k = if c == 1 { K_G } else { K_RB }[(dy + 1) as usize][(dx + 1) as usize];
                sum[c] += k * data[sy * w as usize + sx] as u32;
                weight[c] += k;
            }
        }
        // In the interior every channel's weight is exactly 4 (the SDK's divisor).
        Rgb([0, 1, 2].map(|c| (sum[c] / weight[c].max(1)).min(255) as u8))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth colour image: each channel a different affine ramp (exactly reproducible by
    /// bilinear interpolation), in even steps so the truncation is exact.
    fn ramps(w: u32, h: u32) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            Rgb([(4 * x + 8) as u8, (2 * y + 4 * x + 2) as u8, (200 - 4 * y) as u8])
        })
    }

    #[test]
    fn mosaic_layout_is_rggb() {
        let rgb = RgbImage::from_fn(4, 4, |_, _| Rgb([10, 20, 30]));
        let m = mosaic_rggb(&rgb);
        assert_eq!(m[(0, 0)][0], 10);
        assert_eq!(m[(1, 0)][0], 20);
        assert_eq!(m[(0, 1)][0], 20);
        assert_eq!(m[(1, 1)][0], 30);
        assert_eq!(m[(2, 2)][0], 10);
    }

    #[test]
    fn demosaic_reproduces_smooth_colour_image() {
        let rgb = ramps(24, 20);
        let back = demosaic_rggb(&mosaic_rggb(&rgb));
        for (x, y, p) in back.enumerate_pixels() {
            let want = rgb[(x, y)];
            for c in 0..3 {
                let d = (p[c] as i32 - want[c] as i32).abs();
                // Interior: affine ramps are interpolated exactly. Border: mirrored samples make
                // the interpolation one-sided, off by at most one ramp step.
                let tol = if x > 0 && y > 0 && x + 1 < 24 && y + 1 < 20 { 0 } else { 4 };
                assert!(d <= tol, "pixel ({x}, {y}) channel {c}: got {}, want {}", p[c], want[c]);
            }
        }
    }

    #[test]
    fn demosaic_hand_computed_interior_pixel() {
        // At a blue site (1, 1): R = mean of the 4 diagonal R, G = mean of the 4 edge G, B itself.
        let raw = GrayImage::from_raw(3, 3, vec![10, 1, 20, 3, 99, 5, 30, 7, 41]).unwrap();
        let out = demosaic_rggb(&raw);
        assert_eq!(out[(1, 1)].0, [(10 + 20 + 30 + 41) / 4, (1 + 3 + 5 + 7) / 4, 99]);
    }
}
