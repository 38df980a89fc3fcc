//! make-mask: the keypoint mask of a fisheye frame's image circle (`warp_lut::image_circle`), written
//! as the 0 / 255 grey PNG that every `--mask` reads.

use crate::stdout::outln;
use anyhow::{Context, Result};
use clap::Args;
use fisheye_camera::Camera;
use std::path::PathBuf;
use warp_lut::image_circle::{image_circle, DEFAULT_EROSION_PX};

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
    let camera = match &args.camera {
        Some(path) => Some(fisheye_camera::io::load_camera(path)?),
        None => None,
    };
    let grey = warp_lut::preprocess::round_to_u8(&datasets::robotcar::read_grey(
        &args.image,
        datasets::robotcar::ImageKind::Plain,
    )?);
    let found = image_circle(&grey, camera.as_ref().map(|c| c as &dyn Camera), args.erode)
        .with_context(|| format!("finding the image circle of {}", args.image.display()))?;
    atomic_file::write_png(&args.out, &found.mask.to_image())?;
    if !args.quiet {
        outln!("{} → {}", found.summary(), args.out.display())?;
    }
    Ok(())
}
