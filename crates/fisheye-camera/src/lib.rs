//! Camera models for fisheye images (`docs/conventions.md` §1–§3).
//!
//! Conventions used everywhere in this crate:
//! - Pixel coordinates are `[x, y]` = (column, row) in pixels; pixel centres sit at integer coordinates,
//!   so a `W×H` image covers `[-0.5, W-0.5) × [-0.5, H-0.5)` (OpenCV's convention).
//! - Camera frame: x right, y down, z forward. Rays returned by `unproject` are unit vectors.
//! - Angles are radians unless a name says `_deg`.
//! - Invalid results (a point beyond the model's invertible range, a pixel outside `p(θ_max)`) are `None`
//!   (or NaN in bulk grids), never a guess.
//!
//! Modules: the [`Camera`] trait with parallel bulk operations (`project_points`, `unproject_points`,
//! `unproject_grid`) and the image's [`FieldOfView`] (`Camera::field_of_view`), [`RadialPoly`] with its exact fast inverse, [`FisheyeCamera`] and [`PinholeCamera`],
//! [`io`] (our camera JSON, WoodScape calibrations, RobotCar models folders — readers and writers) and
//! [`fit`] (the radial polynomial fitted to a RobotCar distortion LUT).
//!
//! ```
//! use fisheye_camera::{Camera, FisheyeCamera};
//! # fn main() -> anyhow::Result<()> {
//! let cam = FisheyeCamera::new(&[330.0, -25.0, 40.0, -6.5], [640.3, 482.7], 1.0, [1280, 966])?;
//! let ray = cam.unproject([900.0, 300.0]).expect("a pixel inside the model's range");
//! let back = cam.project(ray).expect("the ray projects");
//! assert!((back[0] - 900.0).abs() < 1e-6 && (back[1] - 300.0).abs() < 1e-6);
//! # Ok(()) }
//! ```

mod angle;
mod camera;
mod fisheye;
pub mod fit;
mod fov;
pub mod io;
mod model;
mod pinhole;
mod poly;

pub use angle::incidence_angle;
pub use camera::{inside_image, Camera};
pub use fisheye::{CameraPart, FisheyeCamera, InvalidCamera, SquareFraming, MAX_IMAGE_SIDE, PROJECT_BLOCK};
pub use fit::{fit_lut, FitReport};
pub use fov::FieldOfView;
pub use io::load_camera;
pub use model::{CameraModel, MAX_PARAM, MODEL_NAMES};
pub use pinhole::PinholeCamera;
pub use poly::{RadialPoly, INVERSE_REL_TOL, MAX_COEFFS};
