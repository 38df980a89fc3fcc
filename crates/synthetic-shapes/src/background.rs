//! Blurred random backgrounds (the canvas every shape is drawn on) and the smooth textures that fill
//! the polygons of the "multiple polygons" type. Sizes are given as fractions of the image's larger
//! side, so the recipes of the reference generator (which draws at 960×1280) carry over to any size.

use crate::canvas::Canvas;
use crate::color::contrasting;
use crate::raster::fill_disc;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Parameters of [`random_background`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BackgroundConfig {
    /// Number of discs drawn on the binary noise.
    pub blobs: usize,
    /// Disc radius range, as a fraction of the larger image side.
    pub blob_radius: [f64; 2],
    /// Box-blur kernel size range, as a fraction of the larger image side.
    pub blur_kernel: [f64; 2],
    /// Minimum grey-level difference between a disc and the mean background (grey levels in `[0, 1]`).
    pub min_contrast: f32,
}

impl Default for BackgroundConfig {
    /// The reference generator's parameters (radius 0.02–0.031, kernel 150–500 px at 1280 px).
    fn default() -> Self {
        BackgroundConfig {
            blobs: 100,
            blob_radius: [0.02, 0.031],
            blur_kernel: [150.0 / 1280.0, 500.0 / 1280.0],
            min_contrast: 30.0 / 255.0,
        }
    }
}

fn uniform<R: Rng + ?Sized>(rng: &mut R, r: [f64; 2]) -> f64 {
    if r[1] > r[0] {
        rng.random_range(r[0]..r[1])
    } else {
        r[0]
    }
}

/// A `width × height` background: binary noise at a random threshold, random discs that contrast
/// with its mean, then a box blur of random size.
pub fn random_background<R: Rng + ?Sized>(
    rng: &mut R,
    width: usize,
    height: usize,
    cfg: &BackgroundConfig,
) -> Canvas {
    let dim = width.max(height) as f64;
    let threshold: f32 = rng.random();
    let mut c = Canvas::filled(width, height, 0.0);
    for v in &mut c.data {
        *v = if rng.random::<f32>() > threshold { 1.0 } else { 0.0 };
    }
    let mean = c.mean();
    for _ in 0..cfg.blobs {
        let center = [rng.random_range(0.0..width as f64), rng.random_range(0.0..height as f64)];
        let r = uniform(rng, cfg.blob_radius) * dim;
        let col = contrasting(rng, &[mean], cfg.min_contrast);
        fill_disc(&mut c, center, r, col);
    }
    let k = (uniform(rng, cfg.blur_kernel) * dim).round().max(1.0) as usize;
    c.box_blur(k);
    c
}

/// A smooth texture `base + amplitude·n(x, y)` with `n` a blurred field of random discs scaled to
/// `[−1, 1]` — the fill of one polygon of the "multiple polygons" type. Values are clamped to `[0, 1]`.
pub fn texture<R: Rng + ?Sized>(
    rng: &mut R,
    width: usize,
    height: usize,
    base: f32,
    amplitude: f32,
) -> Canvas {
    let dim = width.max(height) as f64;
    let mut field = Canvas::filled(width, height, 0.0);
    // The reference's 3000 discs of radius < 20 px on 960×1280, at the same density.
    let n = ((3000.0 * (width * height) as f64 / (960.0 * 1280.0)).round() as usize).max(12);
    for _ in 0..n {
        let center = [rng.random_range(0.0..width as f64), rng.random_range(0.0..height as f64)];
        let r = 0.5 + rng.random::<f64>() * (20.0 / 1280.0) * dim * 2.0;
        let v = rng.random_range(-1.0f32..1.0);
        fill_disc(&mut field, center, r, v);
    }
    let k = (rng.random_range(50.0..100.0) / 1280.0 * dim).round().max(1.0) as usize;
    field.box_blur(k);
    let peak = field.data.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-6);
    for v in &mut field.data {
        *v = (base + amplitude * *v / peak).clamp(0.0, 1.0);
    }
    field
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn background_is_smooth_and_in_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let bg = random_background(&mut rng, 160, 120, &BackgroundConfig::default());
        assert!(bg.data.iter().all(|v| (0.0..=1.0).contains(v)));
        // Heavily blurred: neighbouring pixels differ by far less than the binary noise did.
        let mut worst = 0.0f32;
        for y in 0..120 {
            for x in 1..160 {
                worst = worst.max((bg.get(x, y) - bg.get(x - 1, y)).abs());
            }
        }
        assert!(worst < 0.1, "max step {worst}");
    }

    #[test]
    fn texture_stays_within_amplitude_of_base() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let t = texture(&mut rng, 80, 60, 0.5, 0.1);
        assert!(t.data.iter().all(|v| (v - 0.5).abs() <= 0.1 + 1e-6));
        assert!(t.data.iter().any(|v| (v - 0.5).abs() > 0.05), "texture is not flat");
    }
}
