//! Camera files: the project's own JSON (`docs/conventions.md` §2), WoodScape calibrations (`docs/conventions.md` §2) and the RobotCar
//! SDK `models/` folder (`docs/conventions.md` §3). Every error names the file and the field or problem.

mod camera_json;
mod json_fields;
pub mod robotcar;
mod woodscape;

pub use camera_json::{camera_from_json, camera_to_json, read_camera_json, write_camera_json, MODEL_NAME};
pub use woodscape::{camera_from_woodscape_json, read_woodscape_json};

use crate::FisheyeCamera;
use anyhow::{bail, Context, Result};
use std::path::Path;

/// The format of a camera JSON file, told apart by its top-level keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraFormat {
    /// The project's own file (has `model`).
    Project,
    /// A WoodScape calibration (has `intrinsic`).
    WoodScape,
}

/// Read a camera from either our JSON or a WoodScape calibration, auto-detected.
pub fn load_camera(path: &Path) -> Result<FisheyeCamera> {
    Ok(load_camera_with_format(path)?.0)
}

/// [`load_camera`], also saying which format the file was in.
pub fn load_camera_with_format(path: &Path) -> Result<(FisheyeCamera, CameraFormat)> {
    let doc = json_fields::read_json(path)?;
    let has = |k: &str| doc.as_object().is_some_and(|o| o.contains_key(k));
    if has("model") {
        let cam = camera_from_json(&doc).with_context(|| format!("camera file {}", path.display()))?;
        Ok((cam, CameraFormat::Project))
    } else if has("intrinsic") {
        let cam = camera_from_woodscape_json(&doc)
            .with_context(|| format!("WoodScape calibration {}", path.display()))?;
        Ok((cam, CameraFormat::WoodScape))
    } else {
        bail!(
            "{}: neither a camera file (no field `model`) nor a WoodScape calibration (no field `intrinsic`)",
            path.display()
        )
    }
}
