//! Cameras and paths shared by the integration tests.
#![allow(dead_code)]

use fisheye_camera::FisheyeCamera;
use std::path::PathBuf;

/// Made-up WoodScape-like calibration (our own numbers): 1280×966, θ_max = π, all pixels valid.
/// `(k1..k4, cx_offset, cy_offset)`.
pub const WOODSCAPE_LIKE: ([f64; 4], f64, f64) = ([331.5, -24.0, 41.0, -6.5], 2.75, -4.125);

pub fn woodscape_like() -> FisheyeCamera {
    let (k, ox, oy) = WOODSCAPE_LIKE;
    FisheyeCamera::new(&k, [640.0 + ox - 0.5, 483.0 + oy - 0.5], 1.0, [1280, 966]).unwrap()
}

/// A camera whose derivative vanishes inside the image (θ_max ≈ 2.56 rad, ρ_max ≈ 676 px), so its
/// corners are invalid; aspect ratio ≠ 1.
pub fn flat_end() -> FisheyeCamera {
    FisheyeCamera::new(&[320.0, -20.0, 30.0, -12.0], [639.3, 482.6], 1.02, [1280, 966]).unwrap()
}

/// The sibling `shared` folder of the checkout (`<workspace>/../shared`), when present.
pub fn shared_dir() -> Option<PathBuf> {
    test_support::shared_dir()
}

/// A fixture file under `shared/fixtures` (real calibrations and images, kept out of the repository),
/// or `None` after printing `skipped: <test>: <why>` to stderr (`test_support::require_fixture`).
/// Under `CI=true` a missing fixture is a failure instead: CI always has the folder, so a skip there
/// would hide a broken path.
pub fn fixture(rel: &str) -> Option<PathBuf> {
    test_support::require_fixture(rel)
}
