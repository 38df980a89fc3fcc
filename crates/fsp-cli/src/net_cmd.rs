//! detect, match.

use anyhow::{bail, Result};
use clap::Args;

#[derive(Args)]
pub struct DetectArgs {}

pub fn detect(_args: DetectArgs) -> Result<()> {
    bail!("not implemented yet")
}

#[derive(Args)]
pub struct MatchArgs {}

pub fn match_images(_args: MatchArgs) -> Result<()> {
    bail!("not implemented yet")
}
