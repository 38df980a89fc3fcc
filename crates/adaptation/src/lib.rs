//! Fisheye and homographic adaptation (SuperPoint's self-supervision, `docs/conventions.md` §7).
//!
//! For one image `I` (A) and `N` known mappings `F_i` (the identity first): warp `I` to `I_i = I∘F_i⁻¹`
//! (B_i), run the detector on every `I_i` (in batches), multiply each probability map by its eroded
//! validity mask `M'_i`, bring it back to A through `F_i`, and average with per-pixel counts:
//!
//! `P(x) = Σ_i M_i(x)·p_i(F_i(x)) / Σ_i M_i(x)`
//!
//! where `M_i` (A's grid) is 1 where `F_i(x)` lands inside B_i and `M'_i` (B's grid) is 1 where `F_i⁻¹(x')`
//! lands inside A, both eroded by `erosion_radius` px so the warped border does not create detections.
//! Box NMS with threshold and top-k on `P` gives the pseudo ground-truth keypoints.
//!
//! Mappings come as [`warp_lut::PixelMap`] pairs — precomputed LUTs of a fisheye warp bank or maps
//! computed from any [`warp_lut::ImageMapping`] (homographies) — so this code never branches on the
//! kind of mapping. The detector is any batch function image → probability map (same size), so this
//! crate does not depend on libtorch.

mod aggregate;
mod sources;

pub use aggregate::{adapt, AdaptationConfig, AdaptationResult};
pub use sources::{LutMapSource, MapPair, MapSource, OwnedMapSource};
