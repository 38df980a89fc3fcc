//! Homographic augmentation: warp the image and its interest points by a random homography sampled
//! as in the reference (`warp_lut::sample_homography`), with a validity mask eroded by a margin.
//!
//! The image is A, the warped image B (same size): `B(x') = bilinear(A, H⁻¹·x')` (zero outside A),
//! points map `p' = H·p` and are kept when inside B (`docs/conventions.md` §1).

use crate::canvas::Canvas;
use crate::geometry::Pt;
use anyhow::Result;
use rand::Rng;
use serde::{Deserialize, Serialize};
use warp_lut::{remap_f32, sample_homography, GrayF32, Homography, HomographyConfig, Mask, PixelMapBuf};

/// Homographic augmentation settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HomographicConfig {
    pub enable: bool,
    /// Sampling parameters; the default is the reference's MagicPoint-on-shapes setting.
    pub params: HomographyConfig,
    /// The validity mask is eroded by a disc of this radius (px).
    pub valid_border_margin: u32,
}

impl Default for HomographicConfig {
    fn default() -> Self {
        HomographicConfig {
            enable: true,
            params: HomographyConfig {
                scaling_amplitude: 0.2,
                perspective_amplitude_x: 0.2,
                perspective_amplitude_y: 0.2,
                patch_ratio: 0.8,
                max_angle: 1.57,
                allow_artifacts: true,
                translation_overflow: 0.05,
                ..HomographyConfig::default()
            },
            valid_border_margin: 2,
        }
    }
}

impl HomographicConfig {
    /// A configuration that does nothing.
    pub fn disabled() -> Self {
        HomographicConfig { enable: false, ..Default::default() }
    }
}

/// The result of [`warp`]: the warped image, the points inside it, the validity mask (row-major,
/// `true` where the warped pixel comes from inside the original, eroded) and the homography A → B.
pub struct Warped {
    pub canvas: Canvas,
    pub points: Vec<Pt>,
    pub valid: Vec<bool>,
    pub homography: Homography,
}

/// Sample a homography and warp `canvas` and `points` by it.
pub fn warp<R: Rng>(rng: &mut R, canvas: &Canvas, points: &[Pt], cfg: &HomographicConfig) -> Result<Warped> {
    let size = [canvas.width as u32, canvas.height as u32];
    let h = sample_homography(&cfg.params, size, rng)?;
    let map = PixelMapBuf::warp_map(&h);
    let src = GrayF32::from_raw(size[0], size[1], canvas.data.clone()).expect("canvas size matches its data");
    let out = remap_f32(&src, map.view());
    let valid = Mask::from_map(map.view(), size).eroded(cfg.valid_border_margin).as_slice().to_vec();
    let points = warp_lut::warp_points_inside(&h, points).into_iter().flatten().collect();
    Ok(Warped {
        canvas: Canvas { width: canvas.width, height: canvas.height, data: out.into_raw() },
        points,
        valid,
        homography: h,
    })
}
