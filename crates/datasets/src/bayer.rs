//! Bayer colour-filter mosaics, pattern `RGGB` (the RobotCar mono cameras, `docs/conventions.md` §3): R at (even row,
//! even column), G at (even, odd) and (odd, even), B at (odd, odd).
//!
//! Demosaicing is the bilinear method the RobotCar SDK uses (`image.py` → `colour_demosaicing`'s
//! bilinear: the masked mosaic convolved with `[[0,1,0],[1,4,1],[0,1,0]]/4` for G and
//! `[[1,2,1],[2,4,2],[1,2,1]]/4` for R and B, then truncated to 8 bits), with one difference at the
//! image border: there the SDK's mirrored convolution counts some neighbours twice (up to 1.5× too
//! bright, and wrapping past 255), whereas this implementation divides by the kernel weight of the
//! samples actually present. In the interior both give identical bytes.

use image::{GrayImage, RgbImage};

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

/// One output pixel by the general rule: the kernels over the mirrored neighbourhood, divided by the
/// kernel weight of the samples of each colour present (4 in the interior, as in the SDK).
fn demosaic_pixel(raw: &GrayImage, x: i64, y: i64) -> [u8; 3] {
    const K_G: [[u32; 3]; 3] = [[0, 1, 0], [1, 4, 1], [0, 1, 0]];
    const K_RB: [[u32; 3]; 3] = [[1, 2, 1], [2, 4, 2], [1, 2, 1]];
    let (w, h) = (raw.width() as i64, raw.height() as i64);
    let mut sum = [0u32; 3];
    let mut weight = [0u32; 3];
    for dy in -1..=1i64 {
        for dx in -1..=1i64 {
            let (sx, sy) = (mirror(x + dx, w), mirror(y + dy, h));
            let c = rggb_channel(sx as u32, sy as u32);
            let k = if c == 1 { K_G } else { K_RB }[(dy + 1) as usize][(dx + 1) as usize];
            sum[c] += k * raw.as_raw()[sy * w as usize + sx] as u32;
            weight[c] += k;
        }
    }
    [0, 1, 2].map(|c| (sum[c] / weight[c].max(1)).min(255) as u8)
}

/// Bilinear demosaic of an RGGB mosaic (see the module documentation for the exact method).
/// Interior pixels take a fast path equal to the general rule; rows run in parallel.
pub fn demosaic_rggb(raw: &GrayImage) -> RgbImage {
    use rayon::prelude::*;
    let (w, h) = (raw.width() as usize, raw.height() as usize);
    let data = raw.as_raw();
    let mut out = vec![0u8; 3 * w * h];
    out.par_chunks_mut(3 * w.max(1)).enumerate().for_each(|(y, row)| {
        let general = |x: usize| demosaic_pixel(raw, x as i64, y as i64);
        if y == 0 || y + 1 >= h || w < 3 {
            for x in 0..w {
                row[3 * x..3 * x + 3].copy_from_slice(&general(x));
            }
            return;
        }
        let (up, mid, dn) =
            (&data[(y - 1) * w..y * w], &data[y * w..(y + 1) * w], &data[(y + 1) * w..(y + 2) * w]);
        row[..3].copy_from_slice(&general(0));
        row[3 * (w - 1)..].copy_from_slice(&general(w - 1));
        for x in 1..w - 1 {
            let c = mid[x] as u32;
            let horiz = mid[x - 1] as u32 + mid[x + 1] as u32;
            let vert = up[x] as u32 + dn[x] as u32;
            let diag = up[x - 1] as u32 + up[x + 1] as u32 + dn[x - 1] as u32 + dn[x + 1] as u32;
            let px = match (y % 2, x % 2) {
                (0, 0) => [c, (horiz + vert) / 4, diag / 4],
                (0, 1) => [horiz / 2, c, vert / 2],
                (1, 0) => [vert / 2, c, horiz / 2],
                _ => [diag / 4, (horiz + vert) / 4, c],
            };
            row[3 * x..3 * x + 3].copy_from_slice(&px.map(|v| v as u8));
        }
    });
    RgbImage::from_raw(w as u32, h as u32, out).expect("3·w·h bytes")
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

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
    fn fast_path_equals_the_general_rule() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for (w, h) in [(17, 12), (2, 5), (3, 3), (8, 1)] {
            let raw = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.random::<u8>()]));
            let out = demosaic_rggb(&raw);
            for (x, y, p) in out.enumerate_pixels() {
                assert_eq!(p.0, demosaic_pixel(&raw, x as i64, y as i64), "({x}, {y}) of {w}×{h}");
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
