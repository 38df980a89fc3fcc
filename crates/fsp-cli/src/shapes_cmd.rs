//! shapes.

use anyhow::{bail, Result};
use clap::Args;

#[derive(Args)]
pub struct ShapesArgs {}

pub fn shapes(_args: ShapesArgs) -> Result<()> {
    bail!("not implemented yet")
}
