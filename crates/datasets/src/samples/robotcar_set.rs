//! The RobotCar-layout sample set: a short drive through a textured box seen by a fisheye camera,
//! stored like the real dataset.
//!
//! ```text
//! <dir>/mono_left/<timestamp µs>.png        8-bit raw Bayer RGGB mosaics, side × side
//! <dir>/models/mono_left.txt                 fx fy cx cy of the undistorted pinhole image + a 4×4
//! <dir>/models/mono_left_distortion_lut.bin  SDK binary LUT (undistorted → distorted pixels)
//! <dir>/camera.json                          the rendering camera, our camera file (`docs/conventions.md` §2)
//! ```
//!
//! The rendering camera is WoodScape-like (a 4-term radial polynomial with this project's own
//! numbers, 1024×1024, about 196° of usable field) and is what a fit of the LUT must recover.

use super::render::{BoxScene, Pose};
use super::sources::Pictures;
use anyhow::{bail, Context, Result};
use fisheye_camera::{FisheyeCamera, PinholeCamera};
use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// Camera name used for the files.
pub const CAMERA_NAME: &str = "mono_left";
/// Side of the real RobotCar mono images, at which the sample camera is defined.
pub const FULL_SIDE: u32 = 1024;
/// Radial polynomial `k1..k4` of the sample camera at 1024×1024 (pixels per radian^i).
pub const COEFFICIENTS: [f64; 4] = [264.0, -20.0, 32.0, -5.2];
/// Principal point of the sample camera at 1024×1024 (pixels, `docs/conventions.md` §1).
pub const PRINCIPAL_POINT: [f64; 2] = [515.2, 507.6];
/// Focal length of the undistorted pinhole image the LUT refers to, at 1024×1024 (pixels).
pub const PINHOLE_FOCAL: f64 = 400.0;
/// Rays further than this from the optical axis are outside the lens: black pixels (degrees).
pub const LENS_THETA_DEG: f64 = 98.0;
/// First timestamp (µs) and frame interval (µs, 16 Hz) of the sample images.
const T0_US: u64 = 1_418_381_798_000_000;
const DT_US: u64 = 62_500;

/// What to build.
#[derive(Clone, Debug)]
pub struct RobotCarSampleConfig {
    /// Number of images.
    pub frames: usize,
    /// Image side in pixels (1024 as RobotCar; tests use less).
    pub side: u32,
}

impl Default for RobotCarSampleConfig {
    fn default() -> Self {
        RobotCarSampleConfig { frames: 16, side: FULL_SIDE }
    }
}

/// The rendering camera at `side × side` (defined at 1024, scaled with `docs/conventions.md` §1).
pub fn sample_camera(side: u32) -> Result<FisheyeCamera> {
    FisheyeCamera::new(&COEFFICIENTS, PRINCIPAL_POINT, 1.0, [FULL_SIDE, FULL_SIDE])?.resized([side, side])
}

/// The undistorted pinhole camera of the models folder at `side × side` (same principal point).
pub fn sample_pinhole(side: u32) -> Result<PinholeCamera> {
    let s = side as f64 / FULL_SIDE as f64;
    let pp = PRINCIPAL_POINT.map(|c| (c + 0.5) * s - 0.5);
    PinholeCamera::new([PINHOLE_FOCAL * s; 2], pp, [side, side])
}

/// Build the set into `dir` (which must exist). Deterministic in `seed` and the pictures.
pub fn build(dir: &Path, cfg: &RobotCarSampleConfig, pictures: &Pictures, seed: u64) -> Result<()> {
    if cfg.side < 32 || cfg.frames == 0 {
        bail!(
            "RobotCar sample: need at least one frame of at least 32×32 (got {} of {})",
            cfg.frames,
            cfg.side
        );
    }
    let camera = sample_camera(cfg.side)?;
    let pinhole = sample_pinhole(cfg.side)?;
    let models = dir.join("models");
    fisheye_camera::io::robotcar::write_models(&models, CAMERA_NAME, &camera, &pinhole)?;
    let mut extra = serde_json::Map::new();
    extra.insert("source".into(), "rendering camera of the RobotCar-layout sample set".into());
    fisheye_camera::io::write_camera_json(&dir.join("camera.json"), &camera, &extra)?;

    let face_side = (cfg.side / 2).max(16);
    let faces: [image::RgbImage; 6] = std::array::from_fn(|i| pictures.cover(i + 2, face_side, face_side));
    let scene = BoxScene { half: [1.6, 1.0, 2.0], faces };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x3000);
    let images = dir.join(CAMERA_NAME);
    for i in 0..cfg.frames {
        let t = if cfg.frames > 1 { i as f64 / (cfg.frames - 1) as f64 } else { 0.5 };
        let jitter = |rng: &mut ChaCha8Rng, deg: f64| rng.random_range(-deg..=deg).to_radians();
        let (pitch, roll) = (jitter(&mut rng, 3.0), jitter(&mut rng, 2.0));
        let yaw = (-15.0 + 30.0 * t).to_radians() + jitter(&mut rng, 2.0);
        let pose = Pose {
            rotation: Rotation3::from_euler_angles(pitch, yaw, roll).into_inner(),
            centre: Vector3::new(-0.4 + 0.8 * t, 0.1 * (std::f64::consts::TAU * t).sin(), -0.3 + 0.6 * t),
        };
        let gain: f32 = rng.random_range(0.85..1.15);
        let rgb = scene.render(&camera, &pose, LENS_THETA_DEG.to_radians(), gain);
        let raw = crate::bayer::mosaic_rggb(&rgb);
        let path = images.join(format!("{}.png", T0_US + i as u64 * DT_US));
        atomic_file::write_png(&path, &raw).with_context(|| format!("writing sample frame {i}"))?;
    }
    Ok(())
}
