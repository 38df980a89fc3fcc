//! The training images of the SuperPoint stage with their pseudo ground truth: every image is read,
//! demosaiced when raw Bayer, made square (centre-cropped, or padded) and resized to the training side
//! exactly as `adapt` labelled it (`docs/conventions.md` §8 preprocessing), and paired with its label file `<stem>.npz` (keypoints in
//! pixels of that square image). Every image is checked before any training starts.

use anyhow::{bail, Context, Result};
use datasets::robotcar::{read_grey, square_images, ImageKind};
use fisheye_camera::SquareFraming;
use image::GrayImage;
use keypoints::feature_file::feature_path;
use std::path::{Path, PathBuf};

/// One training image and its label keypoints.
#[derive(Clone, Debug)]
pub struct TrainImage {
    /// File stem.
    pub name: String,
    /// `side × side` grey image.
    pub image: GrayImage,
    /// Label keypoints `[x, y]`, pixels of `image`.
    pub keypoints: Vec<[f32; 2]>,
}

/// An image that could not be used, with the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct BadImage {
    pub path: PathBuf,
    pub reason: String,
}

/// Read and preprocess one image to `side × side` 8-bit grey (the label files' pixel grid).
pub fn load_square(path: &Path, kind: ImageKind, framing: SquareFraming, side: u32) -> Result<GrayImage> {
    let grey = read_grey(path, kind)?;
    let img =
        square_images(&grey, &[side], framing).with_context(|| format!("resizing {}", path.display()))?;
    Ok(img.into_iter().next().expect("one side requested"))
}

/// Check every image (readable, decodable, large enough for `side`). Returns the bad ones.
pub fn check_images(paths: &[PathBuf], kind: ImageKind, framing: SquareFraming, side: u32) -> Vec<BadImage> {
    use rayon::prelude::*;
    paths
        .par_iter()
        .filter_map(|p| {
            load_square(p, kind, framing, side)
                .err()
                .map(|e| BadImage { path: p.clone(), reason: format!("{e:#}") })
        })
        .collect()
}

/// Drop the bad images when `skip_bad`, else fail with one error naming every bad image.
pub fn screen_images(
    paths: &[PathBuf],
    kind: ImageKind,
    framing: SquareFraming,
    side: u32,
    skip_bad: bool,
) -> Result<Vec<PathBuf>> {
    let bad = check_images(paths, kind, framing, side);
    if bad.is_empty() {
        return Ok(paths.to_vec());
    }
    let list: Vec<String> = bad.iter().map(|b| format!("  {}: {}", b.path.display(), b.reason)).collect();
    if !skip_bad {
        bail!(
            "{} of {} training images are unusable (pass --skip-bad to leave them out):\n{}",
            bad.len(),
            paths.len(),
            list.join("\n")
        );
    }
    eprintln!("skipping {} unusable training images:\n{}", bad.len(), list.join("\n"));
    let good: Vec<PathBuf> = paths.iter().filter(|p| !bad.iter().any(|b| &b.path == *p)).cloned().collect();
    if good.is_empty() {
        bail!("no usable training images left");
    }
    Ok(good)
}

/// Load the images with their labels from `labels` (`<stem>.npz`, as adaptation writes them,
/// `docs/formats.md` §2).
pub fn load_training_set(
    paths: &[PathBuf],
    kind: ImageKind,
    framing: SquareFraming,
    side: u32,
    labels: &Path,
) -> Result<Vec<TrainImage>> {
    use rayon::prelude::*;
    paths
        .par_iter()
        .map(|p| {
            let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let image = load_square(p, kind, framing, side)?;
            let label = feature_path(labels, p)?;
            // reading refuses non-finite keypoints, keypoints outside the image and labels of another size
            let det = keypoints::feature_file::read_labels(&label, [side, side])
                .with_context(|| format!("label file {} of image {}", label.display(), p.display()))?;
            Ok(TrainImage { name, image, keypoints: det.points })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_images_are_named_or_skipped() {
        let d = tempfile::tempdir().unwrap();
        let good = d.path().join("1.png");
        GrayImage::from_pixel(64, 48, image::Luma([90])).save(&good).unwrap();
        let truncated = d.path().join("2.png");
        let bytes = std::fs::read(&good).unwrap();
        std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
        let tiny = d.path().join("3.png");
        GrayImage::new(8, 8).save(&tiny).unwrap();
        let all = vec![good.clone(), truncated.clone(), tiny.clone()];
        let err = format!(
            "{:#}",
            screen_images(&all, ImageKind::Plain, SquareFraming::Crop, 32, false).unwrap_err()
        );
        assert!(err.contains("2.png") && err.contains("3.png") && !err.contains("1.png:"), "{err}");
        assert_eq!(
            screen_images(&all, ImageKind::Plain, SquareFraming::Crop, 32, true).unwrap(),
            vec![good.clone()]
        );
        // labels: missing label file is an error naming it
        let err = format!(
            "{:#}",
            load_training_set(&[good], ImageKind::Plain, SquareFraming::Crop, 32, d.path()).unwrap_err()
        );
        assert!(err.contains("1.npz"), "{err}");
    }
}
