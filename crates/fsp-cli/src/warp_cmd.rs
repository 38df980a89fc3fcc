//! make-luts, warp-image, warp-figure.

use anyhow::{bail, Result};
use clap::Args;

#[derive(Args)]
pub struct MakeLutsArgs {}

pub fn make_luts(_args: MakeLutsArgs) -> Result<()> {
    bail!("not implemented yet")
}

#[derive(Args)]
pub struct WarpImageArgs {}

pub fn warp_image(_args: WarpImageArgs) -> Result<()> {
    bail!("not implemented yet")
}

#[derive(Args)]
pub struct WarpFigureArgs {}

pub fn warp_figure(_args: WarpFigureArgs) -> Result<()> {
    bail!("not implemented yet")
}
