//! Photometric augmentation: brightness, contrast, additive Gaussian noise, speckle (salt and
//! pepper), shading by blurred ellipses, motion blur — applied in random order. Defaults are the
//! reference's MagicPoint-on-shapes parameters, converted from 8-bit levels to `[0, 1]` grey levels.
//! Pixel positions do not move, so interest points are unchanged.

use crate::canvas::{opencv_sigma_for_kernel, Canvas};
use crate::raster::fill_ellipse;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Which photometric operations run, and their parameter ranges. Grey levels are in `[0, 1]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhotometricConfig {
    pub enable: bool,
    /// Apply the operations in a random order (otherwise in the order listed here).
    pub random_order: bool,
    /// Additive brightness change, uniform in `[−max, max]` (reference: 75/255).
    pub brightness_max_abs_change: Option<f32>,
    /// Contrast factor about the mean, uniform in this range (reference: [0.3, 1.8]).
    pub contrast_range: Option<[f32; 2]>,
    /// Standard deviation of additive Gaussian noise, uniform in this range (reference: [0, 15/255]).
    pub gaussian_noise_stddev: Option<[f32; 2]>,
    /// Probability of a pixel turning black (and, separately, white), uniform in this range
    /// (reference: [0, 0.0035]).
    pub speckle_prob: Option<[f32; 2]>,
    /// Shading by 20 blurred ellipses: `v ← v·(1 − t·mask)` with transparency `t` uniform in this
    /// range (reference: [−0.5, 0.8]) …
    pub shade_transparency: Option<[f32; 2]>,
    /// … and a Gaussian blur of the mask whose odd kernel size (px) is uniform in this range
    /// (reference: [50, 100]; sigma as OpenCV derives it from the size; computed as three box blurs).
    pub shade_kernel_size: [usize; 2],
    /// Motion blur along a random horizontal, vertical or diagonal line, odd kernel size up to this
    /// (px; reference: 7).
    pub motion_blur_max_kernel: Option<usize>,
}

impl Default for PhotometricConfig {
    fn default() -> Self {
        PhotometricConfig {
            enable: true,
            random_order: true,
            brightness_max_abs_change: Some(75.0 / 255.0),
            contrast_range: Some([0.3, 1.8]),
            gaussian_noise_stddev: Some([0.0, 15.0 / 255.0]),
            speckle_prob: Some([0.0, 0.0035]),
            shade_transparency: Some([-0.5, 0.8]),
            shade_kernel_size: [50, 100],
            motion_blur_max_kernel: Some(7),
        }
    }
}

impl PhotometricConfig {
    /// A configuration that does nothing.
    pub fn disabled() -> Self {
        PhotometricConfig { enable: false, ..Default::default() }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    Brightness,
    Contrast,
    Speckle,
    Noise,
    Shade,
    MotionBlur,
}

fn range<R: Rng + ?Sized>(rng: &mut R, r: [f32; 2]) -> f32 {
    if r[1] > r[0] {
        rng.random_range(r[0]..r[1])
    } else {
        r[0]
    }
}

/// Apply the enabled operations to `c` (values end clamped to `[0, 1]`).
pub fn apply<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, cfg: &PhotometricConfig) {
    if !cfg.enable {
        return;
    }
    let mut ops = Vec::new();
    if cfg.brightness_max_abs_change.is_some() {
        ops.push(Op::Brightness);
    }
    if cfg.contrast_range.is_some() {
        ops.push(Op::Contrast);
    }
    if cfg.speckle_prob.is_some() {
        ops.push(Op::Speckle);
    }
    if cfg.gaussian_noise_stddev.is_some() {
        ops.push(Op::Noise);
    }
    if cfg.shade_transparency.is_some() {
        ops.push(Op::Shade);
    }
    if cfg.motion_blur_max_kernel.is_some() {
        ops.push(Op::MotionBlur);
    }
    if cfg.random_order {
        ops.shuffle(rng);
    }
    for op in ops {
        match op {
            Op::Brightness => {
                let m = cfg.brightness_max_abs_change.unwrap_or(0.0);
                let d = range(rng, [-m, m]);
                c.data.iter_mut().for_each(|v| *v += d);
            }
            Op::Contrast => {
                let f = range(rng, cfg.contrast_range.unwrap_or([1.0, 1.0]));
                let mean = c.mean();
                c.data.iter_mut().for_each(|v| *v = (*v - mean) * f + mean);
            }
            Op::Speckle => {
                let p = range(rng, cfg.speckle_prob.unwrap_or([0.0, 0.0]));
                for v in &mut c.data {
                    let u: f32 = rng.random();
                    if u <= p {
                        *v = 0.0;
                    } else if u >= 1.0 - p {
                        *v = 1.0;
                    }
                }
            }
            Op::Noise => {
                let s = range(rng, cfg.gaussian_noise_stddev.unwrap_or([0.0, 0.0]));
                if let Ok(n) = Normal::new(0.0f32, s) {
                    c.data.iter_mut().for_each(|v| *v += n.sample(rng));
                }
            }
            Op::Shade => shade(rng, c, cfg.shade_transparency.unwrap_or([0.0, 0.0]), cfg.shade_kernel_size),
            Op::MotionBlur => motion_blur(rng, c, cfg.motion_blur_max_kernel.unwrap_or(1)),
        }
        c.clamp01();
    }
}

fn shade<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, transparency: [f32; 2], kernel: [usize; 2]) {
    let d = c.width.min(c.height) as f64 / 4.0;
    let mut mask = Canvas::filled(c.width, c.height, 0.0);
    for _ in 0..20 {
        let ax = (rng.random::<f64>() * d).max(d / 5.0);
        let ay = (rng.random::<f64>() * d).max(d / 5.0);
        let r = ax.max(ay);
        let (w, h) = (c.width as f64, c.height as f64);
        let center = [rng.random_range(r..w - r), rng.random_range(r..h - r)];
        let angle = rng.random::<f64>() * std::f64::consts::FRAC_PI_2;
        fill_ellipse(&mut mask, center, [ax, ay], angle, 1.0);
    }
    let t = range(rng, transparency);
    let mut k = if kernel[1] > kernel[0] { rng.random_range(kernel[0]..kernel[1]) } else { kernel[0] };
    if k % 2 == 0 {
        k += 1;
    }
    mask.gaussian_blur_fast(opencv_sigma_for_kernel(k));
    for (v, m) in c.data.iter_mut().zip(&mask.data) {
        *v *= 1.0 - t * m;
    }
}

/// The reference's motion-blur kernel: a line of odd length `k` (horizontal, vertical or one of
/// the diagonals) weighted by a Gaussian of variance `k²/16` around its centre, normalised.
pub fn motion_kernel(k: usize, mode: usize) -> Vec<f32> {
    let center = (k / 2) as f64;
    let var = (k * k) as f64 / 16.0;
    let mut kern = vec![0.0f32; k * k];
    for r in 0..k {
        for col in 0..k {
            let on = match mode {
                0 => r == k / 2,
                1 => col == k / 2,
                2 => r == col,
                _ => r + col == k - 1,
            };
            if on {
                let g = (-((r as f64 - center).powi(2) + (col as f64 - center).powi(2)) / (2.0 * var)).exp();
                kern[r * k + col] = g as f32;
            }
        }
    }
    let s: f32 = kern.iter().sum();
    kern.iter_mut().for_each(|v| *v /= s);
    kern
}

fn motion_blur<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, max_kernel: usize) {
    let mode = rng.random_range(0..4);
    let k = rng.random_range(0..(max_kernel + 1).div_ceil(2).max(1)) * 2 + 1;
    if k > 1 {
        c.convolve2d(&motion_kernel(k, mode), k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn motion_kernels_are_normalised_lines() {
        for mode in 0..4 {
            let k = motion_kernel(5, mode);
            assert!((k.iter().sum::<f32>() - 1.0).abs() < 1e-6);
            assert_eq!(k.iter().filter(|&&v| v > 0.0).count(), 5);
            assert!(k[12] > k[0].max(k[4]).max(k[20]).max(k[24]), "centre weight is the largest");
        }
    }

    #[test]
    fn brightness_only_shifts_by_a_bounded_amount() {
        let cfg = PhotometricConfig {
            contrast_range: None,
            gaussian_noise_stddev: None,
            speckle_prob: None,
            shade_transparency: None,
            motion_blur_max_kernel: None,
            ..Default::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..20 {
            let mut c = Canvas::filled(8, 8, 0.5);
            apply(&mut rng, &mut c, &cfg);
            let d = c.data[0] - 0.5;
            assert!(d.abs() <= 75.0 / 255.0 + 1e-6);
            assert!(c.data.iter().all(|&v| (v - 0.5 - d).abs() < 1e-6), "uniform shift");
        }
    }

    #[test]
    fn full_augmentation_stays_in_range_and_changes_the_image() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut c = Canvas::filled(40, 30, 0.0);
        for (i, v) in c.data.iter_mut().enumerate() {
            *v = (i % 40) as f32 / 39.0;
        }
        let orig = c.clone();
        apply(&mut rng, &mut c, &PhotometricConfig::default());
        assert!(c.data.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_ne!(c, orig);
        let mut d = orig.clone();
        apply(&mut rng, &mut d, &PhotometricConfig::disabled());
        assert_eq!(d, orig);
    }
}
