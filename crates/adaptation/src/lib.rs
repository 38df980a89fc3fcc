//! Fisheye and homographic adaptation (SuperPoint's self-supervision, `docs/conventions.md` §7).
//!
//! For one image `I` (A) and `N` known mappings `F_i` (the identity first): warp `I` to `I_i = I∘F_i⁻¹`
//! (B_i), run the detector on every `I_i` (in batches), multiply each probability map by its eroded
//! validity mask `M'_i`, bring it back to A through `F_i`, and average with per-pixel counts:
//!
//! `P(x) = Σ_i M_i(x)·p_i(F_i(x)) / Σ_i M_i(x)`
//!
//! (or, with [`ViewWeight::Resolution`], each term weighted by how much of B_i a pixel of A covers,
//! at most 1: views that shrink A's content count less where they shrink it).
//!
//! where `M_i` (A's grid) is 1 where `F_i(x)` lands inside B_i and `M'_i` (B's grid) is 1 where `F_i⁻¹(x')`
//! lands inside A, both eroded by `erosion_radius` px so the warped border does not create detections.
//! Box NMS with threshold and top-k on `P` gives the pseudo ground-truth keypoints.
//!
//! Mappings come as [`warp_lut::PixelMap`] pairs — precomputed LUTs of a fisheye warp bank or maps
//! computed from any [`warp_lut::ImageMapping`] (homographies) — so this code never branches on the
//! kind of mapping. The detector is any batch function image → probability map (same size), so this
//! crate does not depend on libtorch.
//!
//! ```
//! use adaptation::{adapt, AdaptationConfig, OwnedMapSource};
//! use warp_lut::{GrayF32, Homography};
//! # fn main() -> anyhow::Result<()> {
//! let image = GrayF32::from_fn(32, 24, |x, y| image::Luma([0.2 + 0.01 * (x + y) as f32]));
//! // One mapping besides the identity: a shift by 4 px.
//! let shift = Homography::new([[1.0, 0.0, 4.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [32, 24], [32, 24])?;
//! let source = OwnedMapSource::from_mappings(&[shift])?;
//! // The detector sees each mapped image; this one returns the image itself as its probability map.
//! let mut detector = |batch: &[GrayF32]| -> anyhow::Result<Vec<GrayF32>> { Ok(batch.to_vec()) };
//! let config = AdaptationConfig { num: 2, erosion_radius: 0, ..Default::default() };
//! let result = adapt(&image, &source, &mut detector, &config, 0)?;
//! // Pixels the shift keeps inside the image were seen twice, the others once.
//! assert_eq!(result.counts.get_pixel(0, 0)[0], 2.0);
//! assert_eq!(result.counts.get_pixel(31, 0)[0], 1.0);
//! # Ok(()) }
//! ```

mod aggregate;
mod sources;
mod view_weight;

pub use aggregate::{adapt, rpautrat_export_homographies, AdaptationConfig, AdaptationResult};
pub use sources::{LutMapSource, MapPair, MapSource, OwnedMapSource};
pub use view_weight::ViewWeight;
