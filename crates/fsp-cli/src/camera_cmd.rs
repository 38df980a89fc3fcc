//! camera-info, fit-camera.

use anyhow::{bail, Result};
use clap::Args;

#[derive(Args)]
pub struct CameraInfoArgs {}

pub fn camera_info(_args: CameraInfoArgs) -> Result<()> {
    bail!("not implemented yet")
}

#[derive(Args)]
pub struct FitCameraArgs {}

pub fn fit_camera(_args: FitCameraArgs) -> Result<()> {
    bail!("not implemented yet")
}
