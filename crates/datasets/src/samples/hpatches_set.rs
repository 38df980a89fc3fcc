//! The HPatches-layout sample set: folders `i_sample_<k>` (photometric changes of one picture,
//! identity homographies) and `v_sample_<k>` (views of one picture through random homographies),
//! each with `1.ppm … 6.ppm` and `H_1_2 … H_1_6`, exactly as [`crate::hpatches`] reads them.
//!
//! Viewpoint sequences: every image `n` is the picture seen through its own homography `A_n` (image
//! pixels → picture pixels) whose image corners land on a randomly perturbed rectangle inside the
//! picture, so every image is filled; the ground truth is `H_1_n = A_n⁻¹ · A_1`. Later images get larger
//! perturbations and slightly smaller sizes (as in HPatches, the two images of a pair differ in size).

use super::sources::{sample_rgb, Pictures};
use crate::hpatches;
use anyhow::{bail, Context, Result};
use image::{Rgb, RgbImage};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// What to build.
#[derive(Clone, Debug)]
pub struct HPatchesSampleConfig {
    /// Number of `i_*` sequences.
    pub illumination: usize,
    /// Number of `v_*` sequences.
    pub viewpoint: usize,
    /// `[width, height]` of image 1 of every sequence (≤ 640 px keeps it small).
    pub size: [u32; 2],
}

impl Default for HPatchesSampleConfig {
    fn default() -> Self {
        HPatchesSampleConfig { illumination: 4, viewpoint: 4, size: [640, 480] }
    }
}

/// Fraction of the picture kept as margin around the central rectangle that image 1 shows.
const MARGIN: f64 = 0.15;

/// Build the sequences into `dir` (which must exist). Deterministic in `seed` and the pictures.
pub fn build(dir: &Path, cfg: &HPatchesSampleConfig, pictures: &Pictures, seed: u64) -> Result<()> {
    if cfg.size[0] < 16 || cfg.size[1] < 16 {
        bail!("HPatches sample size {:?} is too small (at least 16×16)", cfg.size);
    }
    for k in 0..cfg.illumination {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x1000 + k as u64));
        let photo = fit_photo(pictures.get(k, cfg.size[0] * 3 / 2, cfg.size[1] * 3 / 2), cfg.size);
        let a1 = central_affine(&photo, cfg.size);
        let base = render_view(&photo, &a1, cfg.size);
        let seq = dir.join(format!("i_sample_{k}"));
        write_ppm(&seq.join("1.ppm"), &base)?;
        for n in 2..=6 {
            write_ppm(&seq.join(format!("{n}.ppm")), &photometric_change(&base, &mut rng))?;
            hpatches::write_homography(&seq.join(format!("H_1_{n}")), &Matrix3::identity())?;
        }
    }
    for k in 0..cfg.viewpoint {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x2000 + k as u64));
        let idx = cfg.illumination + k;
        let photo = fit_photo(pictures.get(idx, cfg.size[0] * 3 / 2, cfg.size[1] * 3 / 2), cfg.size);
        let a1 = central_affine(&photo, cfg.size);
        let seq = dir.join(format!("v_sample_{k}"));
        write_ppm(&seq.join("1.ppm"), &render_view(&photo, &a1, cfg.size))?;
        for n in 2..=6 {
            let shrink = 1.0 - 0.04 * (n - 1) as f64;
            let size_n = cfg.size.map(|s| ((s as f64 * shrink).round() as u32).max(8));
            let a_n = perturbed_view(&photo, size_n, 0.025 * (n - 1) as f64, &mut rng)?;
            write_ppm(&seq.join(format!("{n}.ppm")), &render_view(&photo, &a_n, size_n))?;
            let an_inv = a_n.try_inverse().context("sample homography is singular")?;
            let h = an_inv * a1;
            hpatches::write_homography(&seq.join(format!("H_1_{n}")), &(h / h[(2, 2)]))?;
        }
    }
    Ok(())
}

/// Rescale a picture (triangle filter) so that its central rectangle matches `size` at about 1:1.
fn fit_photo(photo: RgbImage, size: [u32; 2]) -> RgbImage {
    let keep = 1.0 - 2.0 * MARGIN;
    let s =
        (size[0] as f64 / (photo.width() as f64 * keep)).max(size[1] as f64 / (photo.height() as f64 * keep));
    let (w, h) = ((photo.width() as f64 * s).ceil() as u32, (photo.height() as f64 * s).ceil() as u32);
    image::imageops::resize(&photo, w.max(2), h.max(2), image::imageops::FilterType::Triangle)
}

/// The central rectangle of the picture, corners in pixel-area coordinates (`docs/conventions.md` §1).
fn central_rect(photo: &RgbImage) -> [[f64; 2]; 4] {
    let (w, h) = (photo.width() as f64, photo.height() as f64);
    let (x0, x1) = (MARGIN * w - 0.5, (1.0 - MARGIN) * w - 0.5);
    let (y0, y1) = (MARGIN * h - 0.5, (1.0 - MARGIN) * h - 0.5);
    [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

/// Corners of the area of a `size` image: `(-0.5, -0.5) … (W − 0.5, H − 0.5)`, clockwise from top left.
fn image_corners(size: [u32; 2]) -> [[f64; 2]; 4] {
    let (w, h) = (size[0] as f64 - 0.5, size[1] as f64 - 0.5);
    [[-0.5, -0.5], [w, -0.5], [w, h], [-0.5, h]]
}

/// Image 1's mapping: its area onto the central rectangle (an affine map).
fn central_affine(photo: &RgbImage, size: [u32; 2]) -> Matrix3<f64> {
    homography_from_points(&image_corners(size), &central_rect(photo)).expect("rectangles give a homography")
}

/// A view whose corners are the central rectangle's, each moved by up to `amount` of the rectangle's
/// size (the margin keeps them inside the picture).
fn perturbed_view(
    photo: &RgbImage,
    size: [u32; 2],
    amount: f64,
    rng: &mut ChaCha8Rng,
) -> Result<Matrix3<f64>> {
    let rect = central_rect(photo);
    let (rw, rh) = (rect[1][0] - rect[0][0], rect[2][1] - rect[0][1]);
    let amount = amount.min(MARGIN * 0.9);
    let dst = rect.map(|c| {
        [c[0] + rng.random_range(-amount..=amount) * rw, c[1] + rng.random_range(-amount..=amount) * rh]
    });
    homography_from_points(&image_corners(size), &dst)
}

pub use warp_lut::homography_from_points;

/// Sample the picture through `a` (image pixels → picture pixels), bilinear.
fn render_view(photo: &RgbImage, a: &Matrix3<f64>, size: [u32; 2]) -> RgbImage {
    RgbImage::from_fn(size[0], size[1], |x, y| {
        let p = a * Vector3::new(x as f64, y as f64, 1.0);
        let c = sample_rgb(photo, [p[0] / p[2], p[1] / p[2]]);
        Rgb(c.map(|v| (v + 0.5).floor().clamp(0.0, 255.0) as u8))
    })
}

/// A random photometric change: gamma in `[0.5, 2]`, gain in `[0.6, 1.3]`, and a smooth shading field
/// (a linear ramp and one soft light spot) — what the HPatches illumination sequences vary.
fn photometric_change(img: &RgbImage, rng: &mut ChaCha8Rng) -> RgbImage {
    let gamma: f32 =
        if rng.random::<bool>() { rng.random_range(0.5..1.0) } else { rng.random_range(1.0..2.0) };
    let gain: f32 = rng.random_range(0.6..1.3);
    let (w, h) = (img.width() as f32, img.height() as f32);
    let ramp = [rng.random_range(-0.4..0.4f32), rng.random_range(-0.4..0.4f32)];
    let spot = [rng.random_range(0.0..w), rng.random_range(0.0..h)];
    let spot_gain: f32 = rng.random_range(-0.4..0.6);
    let spot_r2 = (rng.random_range(0.2..0.5f32) * w.max(h)).powi(2);
    RgbImage::from_fn(img.width(), img.height(), |x, y| {
        let (fx, fy) = (x as f32 / w - 0.5, y as f32 / h - 0.5);
        let d2 = (x as f32 - spot[0]).powi(2) + (y as f32 - spot[1]).powi(2);
        let shade = (1.0 + ramp[0] * fx + ramp[1] * fy + spot_gain * (-d2 / spot_r2).exp()).max(0.05);
        Rgb(img.get_pixel(x, y).0.map(|v| {
            let out = 255.0 * gain * shade * (v as f32 / 255.0).powf(gamma);
            (out + 0.5).floor().clamp(0.0, 255.0) as u8
        }))
    })
}

/// Write a binary PPM (P6), atomically.
fn write_ppm(path: &Path, img: &RgbImage) -> Result<()> {
    use image::codecs::pnm::{PnmEncoder, PnmSubtype, SampleEncoding};
    use image::ImageEncoder;
    let mut buf = Vec::new();
    PnmEncoder::new(&mut buf)
        .with_subtype(PnmSubtype::Pixmap(SampleEncoding::Binary))
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .with_context(|| format!("encoding {}", path.display()))?;
    atomic_file::write_bytes(path, &buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_point_homography_maps_the_points() {
        let src = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]];
        let dst = [[1.0, 2.0], [12.0, 1.0], [11.5, 9.0], [0.5, 10.0]];
        let h = homography_from_points(&src, &dst).unwrap();
        for (s, d) in src.iter().zip(&dst) {
            let p = hpatches::apply_homography(&h, *s).unwrap();
            assert!((p[0] - d[0]).abs() < 1e-9 && (p[1] - d[1]).abs() < 1e-9);
        }
        let collinear = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]];
        assert!(homography_from_points(&collinear, &dst).is_err());
    }
}
