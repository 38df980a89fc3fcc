//! Where a keypoint mask comes from — `--mask FILE` or `--mask auto` on every command that takes one
//! (`docs/formats.md`, "Keypoint masks") — and [`MaskSource::load`], the one function that reads it.
//!
//! A file is read as grey, as it always was ([`crate::image_file::open_mask`]). `auto` computes the
//! mask from the first image of the input (and the camera, where the command has one) with
//! [`warp_lut::image_circle`]: the lit image circle, within the camera's valid pixels, eroded by
//! the protocols' 4 px.

use crate::robotcar::{read_grey, ImageKind};
use anyhow::{bail, Context, Result};
use fisheye_camera::Camera;
use image::GrayImage;
use std::path::{Path, PathBuf};
use warp_lut::image_circle::{image_circle, ImageCircle, DEFAULT_EROSION_PX};

/// The value of `--mask`: an image file, or `auto` (the image circle of the input's first image).
/// A file named `auto` is given as `./auto`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MaskSource {
    File(PathBuf),
    Auto,
}

impl std::str::FromStr for MaskSource {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "" => Err("expected a mask image file or `auto`".to_string()),
            "auto" => Ok(MaskSource::Auto),
            path => Ok(MaskSource::File(PathBuf::from(path))),
        }
    }
}

impl std::fmt::Display for MaskSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaskSource::File(path) => write!(f, "{}", path.display()),
            MaskSource::Auto => f.write_str("auto"),
        }
    }
}

/// Recorded as the file's path (as before there was `auto`) or `"auto"`.
impl serde::Serialize for MaskSource {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            MaskSource::File(path) => path.serialize(s),
            MaskSource::Auto => s.serialize_str("auto"),
        }
    }
}

/// A mask read for a run: 0 = no keypoints there.
#[derive(Clone, Debug)]
pub struct LoadedMask {
    pub image: GrayImage,
    /// What error messages call it: the file's path, or `auto (FIRST_IMAGE)`.
    pub name: String,
    /// For `auto`: the image it was computed from and what was found there.
    pub auto: Option<(PathBuf, ImageCircle)>,
}

impl LoadedMask {
    /// The line a command prints about an automatic mask (`None` for a file: nothing new to say).
    pub fn note(&self) -> Option<String> {
        self.auto
            .as_ref()
            .map(|(path, found)| format!("keypoint mask: auto, from {}: {}", path.display(), found.summary()))
    }
}

impl MaskSource {
    /// Read the mask. A file is checked against the frame size `frame` when one is given (otherwise
    /// the caller checks it). `auto` is computed from `first` (the input's first image, read as
    /// `kind`), which must have the frame's size, and from `camera` when given (it must have the
    /// image's size).
    pub fn load(
        &self,
        frame: Option<[u32; 2]>,
        first: Option<&Path>,
        kind: ImageKind,
        camera: Option<&dyn Camera>,
    ) -> Result<LoadedMask> {
        match self {
            MaskSource::File(path) => {
                let image = match frame {
                    Some(size) => crate::image_file::open_mask(path, size)?,
                    None => crate::image_file::read_mask(path)?,
                };
                ensure_allows_a_pixel(&image, &path.display().to_string())?;
                Ok(LoadedMask { image, name: path.display().to_string(), auto: None })
            }
            MaskSource::Auto => {
                let Some(first) = first else {
                    bail!("--mask auto: there is no input image to compute the mask from")
                };
                let grey = warp_lut::preprocess::round_to_u8(&read_grey(first, kind)?);
                let size = [grey.width(), grey.height()];
                if let Some(frame) = frame.filter(|&f| f != size) {
                    bail!(
                        "--mask auto: the first image {} is {}×{}, the frames are {}×{}",
                        first.display(),
                        size[0],
                        size[1],
                        frame[0],
                        frame[1]
                    );
                }
                let (image, name, found) = auto_mask(&grey, &first.display(), camera)?;
                Ok(LoadedMask { image, name, auto: Some((first.to_path_buf(), found)) })
            }
        }
    }
}

/// The `auto` mask of a decoded frame `grey` (named `image` in messages): its image circle within
/// `camera`'s valid pixels (when given; of the frame's size), eroded by the protocols' 4 px, as a
/// 0 / 255 mask; with its name for messages (`auto (IMAGE)`) and what was found. A mask that allows
/// no pixel is refused.
pub fn auto_mask(
    grey: &GrayImage,
    image: &dyn std::fmt::Display,
    camera: Option<&dyn Camera>,
) -> Result<(GrayImage, String, ImageCircle)> {
    let found = image_circle(grey, camera, DEFAULT_EROSION_PX)
        .with_context(|| format!("--mask auto from {image}"))?;
    let name = format!("auto ({image})");
    let mask = found.mask.to_image();
    ensure_allows_a_pixel(&mask, &name)?;
    Ok((mask, name, found))
}

/// A mask that allows no pixel would make every command that uses it measure or write nothing:
/// refused, naming it.
pub fn ensure_allows_a_pixel(mask: &GrayImage, name: &str) -> Result<()> {
    if mask.pixels().all(|p| p[0] == 0) {
        bail!(
            "keypoint mask {name} allows no pixel: all its {}×{} pixels are 0 (0 = no keypoint there), \
             so no keypoint could be kept; a mask allows keypoints where it is nonzero",
            mask.width(),
            mask.height()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_and_paths_parse_print_and_serialise() {
        assert_eq!("auto".parse::<MaskSource>().unwrap(), MaskSource::Auto);
        assert_eq!("./auto".parse::<MaskSource>().unwrap(), MaskSource::File("./auto".into()));
        assert_eq!("m.png".parse::<MaskSource>().unwrap(), MaskSource::File("m.png".into()));
        assert!("".parse::<MaskSource>().is_err());
        assert_eq!(MaskSource::Auto.to_string(), "auto");
        // a file is recorded exactly as its path was
        let p = PathBuf::from("dir/mask.png");
        assert_eq!(
            serde_json::to_string(&MaskSource::File(p.clone())).unwrap(),
            serde_json::to_string(&p).unwrap()
        );
        assert_eq!(serde_json::to_string(&Some(MaskSource::Auto)).unwrap(), "\"auto\"");
    }

    #[test]
    fn auto_reads_the_first_image_and_a_file_is_read_as_before() {
        let dir = tempfile::tempdir().unwrap();
        // a lit disc of radius 40 on black
        let img = GrayImage::from_fn(120, 100, |x, y| {
            let d = (x as f64 - 60.0).hypot(y as f64 - 50.0);
            image::Luma([if d < 40.0 { 100 + ((x * 7 + y * 3) % 50) as u8 } else { 2 }])
        });
        let first = dir.path().join("frame.png");
        img.save(&first).unwrap();
        let m = MaskSource::Auto.load(Some([120, 100]), Some(&first), ImageKind::Plain, None).unwrap();
        assert_eq!(m.image.dimensions(), (120, 100));
        assert_eq!(m.image.get_pixel(0, 0)[0], 0);
        assert_eq!(m.image.get_pixel(60, 50)[0], 255);
        assert_eq!(m.image.get_pixel(60 + 37, 50)[0], 0, "eroded by 4 px");
        assert_eq!(m.image.get_pixel(60 + 34, 50)[0], 255);
        let note = m.note().unwrap();
        assert!(note.starts_with("keypoint mask: auto, from ") && note.contains("eroded 4 px"), "{note}");
        let e = MaskSource::Auto.load(Some([64, 64]), Some(&first), ImageKind::Plain, None).unwrap_err();
        assert!(e.to_string().contains("120×100"), "{e}");
        let e = MaskSource::Auto.load(None, None, ImageKind::Plain, None).unwrap_err();
        assert!(e.to_string().contains("no input image"), "{e}");
        // a file: its grey pixels as they are, its path as its name, nothing to say
        let file =
            MaskSource::File(first.clone()).load(Some([120, 100]), None, ImageKind::Plain, None).unwrap();
        assert_eq!(file.image, img);
        assert_eq!((file.note(), file.name), (None, first.display().to_string()));
        let e = MaskSource::File(first).load(Some([12, 10]), None, ImageKind::Plain, None).unwrap_err();
        assert!(e.to_string().contains("a mask is drawn on the camera's full frame"), "{e}");
        // a mask of zeros only is refused, with or without the frame size
        let zeros = dir.path().join("zeros.png");
        GrayImage::new(120, 100).save(&zeros).unwrap();
        for frame in [Some([120, 100]), None] {
            let e = MaskSource::File(zeros.clone()).load(frame, None, ImageKind::Plain, None).unwrap_err();
            assert!(e.to_string().contains("zeros.png allows no pixel"), "{e}");
        }
    }
}
