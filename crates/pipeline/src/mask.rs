//! The job of `make-mask`: the keypoint mask of a fisheye frame's image circle
//! (`warp_lut::image_circle`), written as the 0 / 255 grey PNG that every `--mask` reads.

use anyhow::{Context, Result};
use datasets::robotcar::{read_grey, ImageKind};
use fisheye_camera::Camera;
use std::path::PathBuf;
use warp_lut::image_circle::image_circle;
pub use warp_lut::image_circle::{ImageCircle, DEFAULT_EROSION_PX};

/// One mask to write.
#[derive(Clone, Debug)]
pub struct MaskJob {
    /// Camera file of the frame: only the pixels its model can unproject stay in the mask.
    /// `None`: the lit area alone.
    pub camera: Option<PathBuf>,
    /// The frame: an image of the camera's full size, read as grey.
    pub image: PathBuf,
    /// Output PNG of the frame's size: 0 = no keypoints, 255 = allowed.
    pub out: PathBuf,
    /// Radius in pixels of the disc the lit area is eroded by ([`DEFAULT_EROSION_PX`]: the
    /// protocols' 4 px border).
    pub erode: u32,
}

/// Find the image circle of `job.image` (within the camera's valid pixels), erode it and write the
/// mask atomically. Returns what was found (`ImageCircle::summary`: lit fraction, circle, erosion).
pub fn make_mask(job: &MaskJob) -> Result<ImageCircle> {
    let camera = match &job.camera {
        Some(path) => Some(fisheye_camera::io::load_camera(path)?),
        None => None,
    };
    let grey = warp_lut::preprocess::round_to_u8(&read_grey(&job.image, ImageKind::Plain)?);
    let found = image_circle(&grey, camera.as_ref().map(|c| c as &dyn Camera), job.erode)
        .with_context(|| format!("finding the image circle of {}", job.image.display()))?;
    atomic_file::write_png(&job.out, &found.mask.to_image())?;
    Ok(found)
}
