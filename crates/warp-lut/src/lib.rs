//! Known mappings between two images — the fisheye Euclidean warp `F(x) = π(R·π⁻¹(x) + t)` and the
//! homography — behind one trait, [`ImageMapping`]; warp sampling and banks; LUT files; remapping;
//! validity masks and the image circle of a frame; test-image preprocessing.
//!
//! Pixel convention: `docs/conventions.md` §1 (`[x, y]`, pixel centres at integers). Image A is the original, image B
//! the warped one: `forward` maps A → B, `inverse` maps B → A. Angles are degrees where a name says
//! `_deg`, radians otherwise.
//!
//! ```
//! use fisheye_camera::FisheyeCamera;
//! use warp_lut::{FisheyeWarp, ImageMapping, WarpParams};
//! # fn main() -> anyhow::Result<()> {
//! let camera = FisheyeCamera::new(&[20.0], [15.5, 15.5], 1.0, [32, 32])?;
//! let warp = FisheyeWarp::new(camera, WarpParams::IDENTITY)?;
//! let b = warp.forward([10.0, 12.0]).expect("inside the warped image");
//! assert!((b[0] - 10.0).abs() < 1e-9 && (b[1] - 12.0).abs() < 1e-9);
//! # Ok(()) }
//! ```

mod bank;
pub mod figure;
mod fingerprint;
mod fisheye_warp;
mod homography;
pub mod image_circle;
pub mod lut;
pub mod lut_set;
mod mapping;
mod mask;
mod par_blocks;
mod pixel_map;
mod points;
pub mod preprocess;
mod remap;
#[cfg(target_arch = "x86_64")]
mod remap_simd;

#[cfg(test)]
pub(crate) mod test_support;
#[cfg(test)]
mod warp_image_tests;

pub use bank::{derive_seed, WarpBank, WarpSampling};
pub use fingerprint::{camera_fingerprint, warps_fingerprint, Fnv64};
pub use fisheye_warp::{FisheyeWarp, WarpParams};
pub use homography::{
    homography_dlt, homography_dlt_rays, homography_from_points, sample_homography, Homography,
    HomographyConfig,
};
pub use image_circle::{image_circle, ImageCircle};
pub use lut::{LutFile, LutHeader};
pub use mapping::{Composed, Identity, ImageMapping};
pub use mask::Mask;
pub use pixel_map::{to_f32, PixelMap, PixelMapBuf, INVALID};
pub use points::{unwarp_points, unwarp_points_inside, warp_points, warp_points_inside};
pub use remap::{remap_f32, remap_into, remap_u8, GrayF32, Sample};
