//! The SuperPoint synthetic-shapes dataset (rpautrat/SuperPoint `synthetic_dataset.py` recipes),
//! rasterised here with anti-aliasing on `f32` canvases: lines, polygons, multiple polygons,
//! ellipses, stars, checkerboards, stripes, cubes and noise images on blurred random backgrounds,
//! each with its ground-truth interest points (junctions and corners only).
//!
//! - Images are grey `f32` in `[0, 1]`, `width × height` (the command line writes sizes as `H×W`, as
//!   the SuperPoint paper does). Points are `[x, y]` pixels, pixel centres at integers (`docs/conventions.md` §1),
//!   always inside the image.
//! - Deterministic: image `index` of seed `seed` depends on nothing else (its random streams are
//!   derived from `(seed, index)`), so parallel generation equals sequential generation.
//! - Optional photometric and homographic augmentation ([`photometric`], [`homographic`]), both
//!   serde-configurable; they draw from their own streams, so enabling them does not change the
//!   underlying shape.
//!
//! ```
//! use synthetic_shapes::{generate, GeneratorConfig};
//! # fn main() -> anyhow::Result<()> {
//! let cfg = GeneratorConfig::default();
//! let sample = generate(&cfg, 0, 7)?;
//! assert_eq!(sample, generate(&cfg, 0, 7)?, "image 7 of seed 0 is always the same");
//! assert!(sample.keypoints.iter().all(|p| p[0] >= -0.5 && p[0] < sample.image.width() as f32 - 0.5));
//! # Ok(()) }
//! ```

pub mod background;
pub mod canvas;
pub mod color;
pub mod export;
pub mod geometry;
pub mod homographic;
pub mod photometric;
pub mod preview;
pub mod raster;
pub mod shapes;

pub use background::BackgroundConfig;
pub use canvas::Canvas;
pub use homographic::HomographicConfig;
pub use photometric::PhotometricConfig;
pub use shapes::{ShapeConfig, ShapeKind};

use anyhow::{ensure, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use warp_lut::{GrayF32, Homography};

/// Everything that defines the dataset (besides the seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeneratorConfig {
    /// Image height in pixels.
    pub height: usize,
    /// Image width in pixels.
    pub width: usize,
    /// The shape types drawn; each image picks one at random with the [`GeneratorConfig::weights`].
    pub types: Vec<ShapeKind>,
    /// Relative frequency of a type (1 when absent). The default is the reference's mix for
    /// MagicPoint training (ellipses 0.3, stripes 0.2, noise 0.1, the others 1).
    pub weights: BTreeMap<ShapeKind, f64>,
    pub background: BackgroundConfig,
    pub shapes: ShapeConfig,
    /// Standard deviation (px) of the Gaussian blur applied to every finished image, before
    /// augmentation (the reference blurs at 8× the size and downsamples: about 0.45 px here).
    pub final_blur_sigma: f64,
    /// Off by default.
    pub photometric: PhotometricConfig,
    /// Off by default.
    pub homographic: HomographicConfig,
}

impl Default for GeneratorConfig {
    fn default() -> Self {
        GeneratorConfig {
            height: 120,
            width: 160,
            types: ShapeKind::ALL.to_vec(),
            weights: BTreeMap::from([
                (ShapeKind::Ellipses, 0.3),
                (ShapeKind::Stripes, 0.2),
                (ShapeKind::GaussianNoise, 0.1),
            ]),
            background: BackgroundConfig::default(),
            shapes: ShapeConfig::default(),
            final_blur_sigma: 0.5,
            photometric: PhotometricConfig::disabled(),
            homographic: HomographicConfig::disabled(),
        }
    }
}

impl GeneratorConfig {
    /// Check sizes, types and weights; one error naming the bad field.
    pub fn validate(&self) -> Result<()> {
        ensure!(
            self.width >= 16 && self.height >= 16,
            "image size {}x{} (HxW) is too small: both sides must be at least 16 px",
            self.height,
            self.width
        );
        ensure!(!self.types.is_empty(), "types: at least one shape type is needed");
        for (k, w) in &self.weights {
            ensure!(w.is_finite() && *w >= 0.0, "weights.{k} = {w} must be finite and non-negative");
        }
        ensure!(
            self.types.iter().map(|k| self.weight(*k)).sum::<f64>() > 0.0,
            "weights: all selected types have weight 0"
        );
        ensure!(
            self.final_blur_sigma.is_finite() && self.final_blur_sigma >= 0.0,
            "final_blur_sigma = {} must be finite and non-negative",
            self.final_blur_sigma
        );
        ensure!(
            (0.0..=0.5).contains(&self.shapes.min_contrast),
            "shapes.min_contrast = {} must be in [0, 0.5]",
            self.shapes.min_contrast
        );
        self.homographic.params.validate()?;
        Ok(())
    }

    fn weight(&self, k: ShapeKind) -> f64 {
        self.weights.get(&k).copied().unwrap_or(1.0)
    }

    fn pick_kind<R: Rng + ?Sized>(&self, rng: &mut R) -> ShapeKind {
        let total: f64 = self.types.iter().map(|k| self.weight(*k)).sum();
        let mut u = rng.random::<f64>() * total;
        for &k in &self.types {
            u -= self.weight(k);
            if u < 0.0 {
                return k;
            }
        }
        *self.types.iter().rev().find(|k| self.weight(**k) > 0.0).unwrap_or(&self.types[0])
    }
}

/// One generated image.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Grey levels in `[0, 1]`.
    pub image: GrayF32,
    /// Ground-truth interest points `[x, y]` (pixels, `docs/conventions.md` §1), inside the image.
    pub keypoints: Vec<[f32; 2]>,
    pub kind: ShapeKind,
    /// With homographic augmentation: `true` where the pixel comes from inside the original image
    /// (eroded by the configured margin), row-major. `None`: every pixel is valid.
    pub valid_mask: Option<Vec<bool>>,
    /// With homographic augmentation: the homography from the unwarped image to this one.
    pub homography: Option<Homography>,
}

impl Sample {
    /// The image as 8 bits, `floor(255·v + 0.5)`.
    pub fn to_gray8(&self) -> image::GrayImage {
        let (w, h) = self.image.dimensions();
        image::GrayImage::from_fn(w, h, |x, y| {
            image::Luma([(self.image.get_pixel(x, y)[0].clamp(0.0, 1.0) * 255.0 + 0.5) as u8])
        })
    }
}

/// The random streams of one image. Each purpose has its own key; the image index selects the
/// ChaCha stream, so image `i` never depends on images `0..i`.
#[derive(Clone, Copy)]
#[repr(u64)]
enum Purpose {
    Shape = 0x5348_4150_4553_0001,
    Photometric = 0x5048_4f54_4f00_0002,
    Homographic = 0x484f_4d4f_4700_0003,
}

fn stream(seed: u64, index: u64, purpose: Purpose) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ purpose as u64);
    rng.set_stream(index);
    rng
}

/// Image `index` of the dataset of `seed`.
pub fn generate(cfg: &GeneratorConfig, seed: u64, index: u64) -> Result<Sample> {
    let mut rng = stream(seed, index, Purpose::Shape);
    let kind = cfg.pick_kind(&mut rng);
    let mut canvas = background::random_background(&mut rng, cfg.width, cfg.height, &cfg.background);
    let points = shapes::draw(kind, &mut rng, &mut canvas, &cfg.shapes);
    let mut points: Vec<geometry::Pt> =
        points.into_iter().filter(|&p| shapes::inside(p, cfg.width, cfg.height)).collect();
    canvas.gaussian_blur(cfg.final_blur_sigma);
    canvas.clamp01();

    photometric::apply(&mut stream(seed, index, Purpose::Photometric), &mut canvas, &cfg.photometric);

    let (mut valid_mask, mut homography) = (None, None);
    if cfg.homographic.enable {
        let w = homographic::warp(
            &mut stream(seed, index, Purpose::Homographic),
            &canvas,
            &points,
            &cfg.homographic,
        )?;
        canvas = w.canvas;
        points = w.points;
        valid_mask = Some(w.valid);
        homography = Some(w.homography);
    }
    let image =
        GrayF32::from_raw(cfg.width as u32, cfg.height as u32, canvas.data).expect("canvas has W·H values");
    let keypoints = points.iter().map(|p| [p[0] as f32, p[1] as f32]).collect();
    Ok(Sample { image, keypoints, kind, valid_mask, homography })
}

/// Images `range` of the dataset of `seed`, generated in parallel (identical to generating them one
/// by one).
pub fn generate_range(cfg: &GeneratorConfig, seed: u64, range: std::ops::Range<u64>) -> Result<Vec<Sample>> {
    range.into_par_iter().map(|i| generate(cfg, seed, i)).collect()
}
