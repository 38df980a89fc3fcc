//! make-mask: the keypoint mask of a fisheye frame's image circle, written as the 0 / 255 grey PNG
//! that every `--mask` reads — flags → `pipeline::mask::MaskJob`.

use crate::stdout::outln;
use anyhow::Result;
use clap::Args;
use pipeline::mask::{MaskJob, DEFAULT_EROSION_PX};
use std::path::PathBuf;

#[derive(Args)]
pub struct MakeMaskArgs {
    /// Camera file of the frame (our JSON or WoodScape's): only the pixels its model can unproject
    /// stay in the mask. Without it, the lit area alone.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// The frame: an image of the camera's full size (png or jpg, read as grey).
    #[arg(long)]
    image: PathBuf,
    /// Output PNG of the frame's size: 0 = no keypoints, 255 = allowed (what --mask reads).
    #[arg(long)]
    out: PathBuf,
    /// Erode the lit area by a disc of this radius in px (the protocols' 4 px border by default).
    #[arg(long, default_value_t = DEFAULT_EROSION_PX, value_parser = clap::value_parser!(u32).range(0..=512))]
    erode: u32,
    /// No summary line; errors still go to standard error.
    #[arg(long)]
    quiet: bool,
}

/// Find the image circle of `--image` (within `--camera`'s valid pixels), erode it, write the mask
/// atomically and print one line: lit fraction, circle, erosion.
pub fn make_mask(args: MakeMaskArgs) -> Result<()> {
    let job = MaskJob { camera: args.camera, image: args.image, out: args.out, erode: args.erode };
    let found = pipeline::mask::make_mask(&job)?;
    if !args.quiet {
        outln!("{} → {}", found.summary(), job.out.display())?;
    }
    Ok(())
}
