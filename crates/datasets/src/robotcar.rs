//! Fisheye image folders: Oxford RobotCar (raw Bayer `RGGB` PNGs named `<timestamp>.png`, `docs/conventions.md` §3)
//! and any folder of ordinary fisheye images (jpg/png).
//!
//! Every image goes through the `docs/conventions.md` §8 test-image pipeline: (demosaic,) grey
//! `0.299R + 0.587G + 0.114B` in float, centre crop to a square with offset `floor((W − H)/2)`,
//! area-averaging resize to `side × side`, rounding with `floor(v + 0.5)`. The camera model follows
//! with `FisheyeCamera::square_resized(side)`. A folder may instead pad its frames to a square
//! (`SquareFraming::Pad`: nothing cropped away), the camera following with
//! `FisheyeCamera::square_framed`; keypoints are then never kept on the padding ([`square_mask`]).

use crate::bayer;
use anyhow::{bail, Context, Result};
use fisheye_camera::fit::FitReport;
use fisheye_camera::{FisheyeCamera, SquareFraming};
use image::{DynamicImage, GrayImage};
use std::path::{Path, PathBuf};
use warp_lut::preprocess::{grey_f32, resize_area, round_to_u8, square_frame};
use warp_lut::GrayF32;

/// How the files of a folder store their pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// 8-bit single-channel PNG holding an `RGGB` Bayer mosaic (RobotCar mono cameras).
    BayerRggb,
    /// An ordinary grey or colour image.
    Plain,
}

/// Image files (`png`, `jpg`, `jpeg`, any case) directly in `dir`, sorted by timestamp: names whose
/// stem is an integer sort numerically, before any other names, which sort lexicographically.
/// A name with an image extension that cannot be read as a file — a symbolic link to nothing or a
/// loop of links, or anything the system refuses to describe — is an error naming it, as an
/// undecodable image is (never skipped in silence); a folder so named is not an image and is left out.
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("reading image folder {}", dir.display()))?;
    let mut files = Vec::new();
    for e in entries {
        let p = e.with_context(|| format!("reading image folder {}", dir.display()))?.path();
        let ext = p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        if !matches!(ext.as_deref(), Some("png" | "jpg" | "jpeg")) {
            continue;
        }
        match std::fs::metadata(&p) {
            Ok(meta) if meta.is_dir() => {}
            Ok(_) => files.push(p),
            Err(err) => {
                let link = std::fs::read_link(&p).ok();
                match link {
                    Some(target) => bail!(
                        "image {} is a symbolic link that leads to no file ({} → {}: {err})",
                        p.display(),
                        p.display(),
                        target.display()
                    ),
                    None => bail!("image {}: {err}", p.display()),
                }
            }
        }
    }
    if files.is_empty() {
        bail!("{}: no images (png, jpg) found", dir.display());
    }
    files.sort_by_cached_key(|p| {
        let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let n = stem.parse::<u64>().ok();
        (n.is_none(), n, stem, p.clone())
    });
    Ok(files)
}

/// [`list_images`] for folders whose files are keyed by their stem (labels `<stem>.npz`, feature
/// files, pair names): two images with one stem (`x.jpg` and `x.png`) would share every output, so
/// such a folder is refused with both files named.
pub fn list_keyed_images(dir: &Path) -> Result<Vec<PathBuf>> {
    let files = list_images(dir)?;
    ensure_distinct_stems(&files)?;
    Ok(files)
}

/// The one check that outputs named by file stem cannot collide: the first two of `paths` that
/// share a stem (`a/x.jpg`, `b/x.png`) are refused, both named.
pub fn ensure_distinct_stems(paths: &[PathBuf]) -> Result<()> {
    let mut seen: std::collections::HashMap<String, &PathBuf> = std::collections::HashMap::new();
    for f in paths {
        let stem = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        if let Some(other) = seen.insert(stem.clone(), f) {
            bail!(
                "{} and {} share the name {stem:?}: their outputs ({stem}.*) would overwrite each other; rename one",
                other.display(),
                f.display()
            );
        }
    }
    Ok(())
}

/// Every `n`-th item starting with the first (training subsampling). `n = 0` is treated as 1.
pub fn every_nth<T: Clone>(items: &[T], n: usize) -> Vec<T> {
    items.iter().step_by(n.max(1)).cloned().collect()
}

/// `count` items spread evenly over the list (item `⌊i·len/count⌋` for `i < count`), in order; with
/// `count ≥ len` every item is used once.
pub fn even_sample<T: Clone>(items: &[T], count: usize) -> Vec<T> {
    if count >= items.len() {
        return items.to_vec();
    }
    (0..count).map(|i| items[i * items.len() / count].clone()).collect()
}

/// Read one image file as the grey float image of `docs/conventions.md` §8 (demosaicing Bayer mosaics first).
pub fn read_grey(path: &Path, kind: ImageKind) -> Result<GrayF32> {
    let img = crate::image_file::open(path)?;
    match kind {
        ImageKind::Plain => Ok(grey_f32(&img)),
        ImageKind::BayerRggb => match img {
            DynamicImage::ImageLuma8(raw) => {
                Ok(grey_f32(&DynamicImage::ImageRgb8(bayer::demosaic_rggb(&raw))))
            }
            other => bail!(
                "{}: not a raw Bayer image (expected an 8-bit single-channel PNG, found {:?})",
                path.display(),
                other.color()
            ),
        },
    }
}

/// Frame as a square (`framing`: centre crop or padding), resize to each of `sides` and round to 8
/// bits (`docs/conventions.md` §8). Errors when a side is larger than the square (test images are
/// only ever shrunk).
pub fn square_images(grey: &GrayF32, sides: &[u32], framing: SquareFraming) -> Result<Vec<GrayImage>> {
    let sq = square_frame(grey, framing);
    sides.iter().map(|&s| Ok(round_to_u8(&resize_area(&sq, [s, s])?))).collect()
}

/// Check, before any work, that every image of `paths` framed by `framing` gives a square of at
/// least `side` px: images are only ever shrunk ([`square_images`]). Sizes come from the file
/// headers; errors name the first image too small, its size, the square the framing makes of it
/// and `what` asked for `side` (e.g. "the labels' size (--size)").
pub fn check_square_sizes(paths: &[PathBuf], framing: SquareFraming, side: u32, what: &str) -> Result<()> {
    for p in paths {
        let (w, h) = image::image_dimensions(p)
            .or_else(|_| crate::image_file::open(p).map(|i| (i.width(), i.height())))
            .with_context(|| format!("reading the size of image {}", p.display()))?;
        let square = framing.square([w, h]).1;
        if square < side {
            let how = match framing {
                SquareFraming::Crop => "centre-cropped (--crop square) to",
                SquareFraming::Pad => "padded (--crop none) to",
            };
            bail!(
                "image {} is {w}×{h}, {how} a {square}×{square} square: smaller than {what}, \
                 {side}×{side} (images are only ever shrunk, never enlarged)",
                p.display()
            );
        }
    }
    Ok(())
}

/// Pixels next to the padding of a padded frame where keypoints are not kept either: the frame's
/// edge is an image edge, and the protocols drop points within 4 px of one (`remove_borders`).
pub const PADDING_BORDER: f64 = 4.0;

/// The keypoint mask (0 = no keypoints, 255 = allowed) of a `frame`-sized image brought to
/// `side × side` exactly as [`square_images`] brings it: a pixel is allowed when more than half of
/// its area was allowed by `mask` (all of the frame when `None`), and never on the padding of
/// [`SquareFraming::Pad`] nor within [`PADDING_BORDER`] px of it. `None` when nothing is masked
/// (no `mask`, cropped frames).
pub fn square_mask(
    mask: Option<&GrayImage>,
    frame: [u32; 2],
    framing: SquareFraming,
    side: u32,
) -> Result<Option<GrayImage>> {
    if mask.is_none() && framing == SquareFraming::Crop {
        return Ok(None);
    }
    if let Some(m) = mask {
        anyhow::ensure!(
            m.dimensions() == (frame[0], frame[1]),
            "the mask is {}×{}, the frames {}×{}",
            m.width(),
            m.height(),
            frame[0],
            frame[1]
        );
    }
    let allowed = GrayF32::from_fn(frame[0], frame[1], |x, y| {
        image::Luma([if mask.is_none_or(|m| m.get_pixel(x, y)[0] != 0) { 1.0 } else { 0.0 }])
    });
    let small = square_fraction(&allowed, framing, side)?;
    // the frame's rectangle in output pixels (pixel u covers [u, u + 1)), shrunk where it meets padding
    let ([x0, y0], sq) = framing.square(frame);
    let s = side as f64 / sq as f64;
    let span = |o: i64, len: u32| {
        let (lo, hi) = (-o as f64 * s, (-o + len as i64) as f64 * s);
        if o < 0 {
            (lo + PADDING_BORDER, hi - PADDING_BORDER)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        }
    };
    let ((xl, xh), (yl, yh)) = (span(x0, frame[0]), span(y0, frame[1]));
    let inside = |u: u32, (lo, hi): (f64, f64)| u as f64 >= lo && u as f64 + 1.0 <= hi;
    let out = GrayImage::from_fn(side, side, |x, y| {
        let ok = small.get_pixel(x, y)[0] > 0.5 && inside(x, (xl, xh)) && inside(y, (yl, yh));
        image::Luma([if ok { 255 } else { 0 }])
    });
    if out.pixels().all(|p| p[0] == 0) {
        let how = match framing {
            SquareFraming::Crop => format!("centre-cropped to {sq}×{sq}"),
            SquareFraming::Pad => format!("padded to {sq}×{sq} (--crop none)"),
        };
        let why = if mask.is_some() {
            "the keypoint mask allows nothing there"
        } else {
            "the frame covers less than half of every pixel, or lies within the 4 px kept off the padding"
        };
        bail!(
            "the {}×{} frames, {how} and resized to {side}×{side}, leave no pixel where a keypoint may \
             be kept ({why}): nothing could be measured or learnt",
            frame[0],
            frame[1]
        );
    }
    Ok(Some(out))
}

/// The fraction of each `side × side` output pixel's area that `allowed` (0 / 1 per frame pixel)
/// covers once framed and resized like the images.
fn square_fraction(allowed: &GrayF32, framing: SquareFraming, side: u32) -> Result<GrayF32> {
    resize_area(&square_frame(allowed, framing), [side, side])
}

/// Where the camera frame lies in a `side × side` image padded by [`SquareFraming::Pad`]: 255 on the
/// pixels more than half of whose area is frame, 0 on the padding (no border kept off it, unlike
/// [`square_mask`]: this is where the image is, not where keypoints may be). `None` for cropped frames,
/// which are frame everywhere.
pub fn frame_region(frame: [u32; 2], framing: SquareFraming, side: u32) -> Result<Option<GrayImage>> {
    if framing == SquareFraming::Crop {
        return Ok(None);
    }
    let small = square_fraction(&GrayF32::from_pixel(frame[0], frame[1], image::Luma([1.0])), framing, side)?;
    Ok(Some(GrayImage::from_fn(side, side, |x, y| {
        image::Luma([if small.get_pixel(x, y)[0] > 0.5 { 255 } else { 0 }])
    })))
}

/// A base image of a fisheye test set at one or more square sizes.
#[derive(Clone, Debug)]
pub struct BaseImage {
    /// File stem (RobotCar: the timestamp).
    pub name: String,
    /// Original `[width, height]` before cropping.
    pub original_size: [u32; 2],
    /// One image per requested side, in the order requested.
    pub images: Vec<GrayImage>,
}

/// Load `paths` as base images at the given square sides (in parallel). All unreadable images are
/// reported together, by name; a size different from `expected_size` (when given) is an error too.
pub fn load_base_images(
    paths: &[PathBuf],
    kind: ImageKind,
    sides: &[u32],
    expected_size: Option<[u32; 2]>,
    framing: SquareFraming,
) -> Result<Vec<BaseImage>> {
    use rayon::prelude::*;
    let results: Vec<Result<BaseImage>> = paths
        .par_iter()
        .map(|p| {
            let grey = read_grey(p, kind)?;
            let size = [grey.width(), grey.height()];
            if let Some(want) = expected_size.filter(|&w| w != size) {
                bail!(
                    "{}: image is {}×{}, the camera is {}×{}",
                    p.display(),
                    size[0],
                    size[1],
                    want[0],
                    want[1]
                );
            }
            let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let images = square_images(&grey, sides, framing).with_context(|| format!("{}", p.display()))?;
            Ok(BaseImage { name, original_size: size, images })
        })
        .collect();
    let mut ok = Vec::with_capacity(results.len());
    let mut bad = Vec::new();
    for r in results {
        match r {
            Ok(b) => ok.push(b),
            Err(e) => bad.push(format!("{e:#}")),
        }
    }
    if !bad.is_empty() {
        bail!("{} of {} images could not be used:\n  {}", bad.len(), paths.len(), bad.join("\n  "));
    }
    Ok(ok)
}

/// A folder of fisheye images with the camera that took them.
#[derive(Clone, Debug)]
pub struct FisheyeFolder {
    /// Image files, sorted by timestamp ([`list_images`]).
    pub images: Vec<PathBuf>,
    pub kind: ImageKind,
    /// The camera at the images' full size.
    pub camera: FisheyeCamera,
    /// For RobotCar: the fit of the camera to the SDK LUT.
    pub fit: Option<FitReport>,
    /// How the frames become squares (default: the paper's centre crop).
    pub framing: SquareFraming,
}

impl FisheyeFolder {
    /// RobotCar: raw Bayer PNGs in `images_dir`; the camera fitted to `models_dir/<camera>.txt` and
    /// `<camera>_distortion_lut.bin` (the LUT's size is taken from the first image).
    pub fn robotcar(images_dir: &Path, models_dir: &Path, camera: &str) -> Result<Self> {
        let images = list_keyed_images(images_dir)?;
        let (w, h) = image::image_dimensions(&images[0])
            .with_context(|| format!("reading image {}", images[0].display()))?;
        let model = fisheye_camera::io::robotcar::read_models(models_dir, camera, Some([w, h]))?;
        let (cam, fit) = fisheye_camera::fit::fit_lut(&model)
            .with_context(|| format!("fitting camera `{camera}` of {}", models_dir.display()))?;
        Ok(FisheyeFolder {
            images,
            kind: ImageKind::BayerRggb,
            camera: cam,
            fit: Some(fit),
            framing: SquareFraming::Crop,
        })
    }

    /// Any folder of fisheye images (jpg/png) with a camera file (any supported calibration format).
    pub fn plain(images_dir: &Path, camera_file: &Path) -> Result<Self> {
        let images = list_keyed_images(images_dir)?;
        let camera = fisheye_camera::io::load_camera(camera_file)?;
        Ok(FisheyeFolder { images, kind: ImageKind::Plain, camera, fit: None, framing: SquareFraming::Crop })
    }

    /// Load `paths` (a selection of [`Self::images`]) at the given square sides; every image must
    /// have the camera's size.
    pub fn load(&self, paths: &[PathBuf], sides: &[u32]) -> Result<Vec<BaseImage>> {
        load_base_images(
            paths,
            self.kind,
            sides,
            Some(fisheye_camera::Camera::size(&self.camera)),
            self.framing,
        )
    }

    /// The same folder, its frames made square by `framing`.
    pub fn with_framing(self, framing: SquareFraming) -> Self {
        FisheyeFolder { framing, ..self }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_broken_or_looping_link_is_an_error_naming_it_and_a_folder_named_png_is_left_out() {
        let d = tempfile::tempdir().unwrap();
        GrayImage::new(4, 4).save(d.path().join("a.png")).unwrap();
        std::fs::create_dir(d.path().join("dir.png")).unwrap();
        assert_eq!(list_images(d.path()).unwrap(), [d.path().join("a.png")]);
        std::os::unix::fs::symlink(d.path().join("a.png"), d.path().join("b.png")).unwrap();
        assert_eq!(list_images(d.path()).unwrap().len(), 2, "a link to an image is an image");
        std::os::unix::fs::symlink(d.path().join("gone.png"), d.path().join("dangling.png")).unwrap();
        let e = format!("{:#}", list_images(d.path()).unwrap_err());
        assert!(e.contains("dangling.png") && e.contains("gone.png") && e.contains("symbolic link"), "{e}");
        std::fs::remove_file(d.path().join("dangling.png")).unwrap();
        std::os::unix::fs::symlink("loop.png", d.path().join("loop.png")).unwrap();
        let e = format!("{:#}", list_images(d.path()).unwrap_err());
        assert!(e.contains("loop.png") && e.contains("symbolic link"), "{e}");
    }

    #[test]
    fn a_mask_follows_the_crop_and_resize_of_its_frames() {
        // a 12×8 frame: the crop keeps columns 2..10; the bottom two rows (an ego-vehicle) and the
        // last four columns are masked out
        let mask = GrayImage::from_fn(12, 8, |x, y| image::Luma([if y >= 6 || x >= 8 { 0 } else { 200 }]));
        let sq = square_mask(Some(&mask), [12, 8], SquareFraming::Crop, 4).unwrap().unwrap();
        assert_eq!(sq.dimensions(), (4, 4));
        // output pixel (i, j) covers columns 2+2i..4+2i and rows 2j..2j+2 of the frame
        for j in 0..4 {
            for i in 0..4 {
                let allowed = j < 3 && i < 3;
                assert_eq!(sq.get_pixel(i, j)[0] == 255, allowed, "pixel ({i}, {j})");
            }
        }
        assert!(square_mask(None, [12, 8], SquareFraming::Crop, 4).unwrap().is_none(), "nothing masked");
        let err = square_mask(Some(&mask), [12, 9], SquareFraming::Crop, 4).unwrap_err().to_string();
        assert!(err.contains("12×8") && err.contains("12×9"), "{err}");
        // a mask allowing only what the crop cuts away leaves nothing: refused
        let edge = GrayImage::from_fn(12, 8, |x, _| image::Luma([if x < 2 { 255 } else { 0 }]));
        let err = square_mask(Some(&edge), [12, 8], SquareFraming::Crop, 4).unwrap_err().to_string();
        assert!(err.contains("12×8 frames, centre-cropped to 8×8") && err.contains("no pixel"), "{err}");
    }

    #[test]
    fn images_whose_square_is_smaller_than_the_side_are_named() {
        let d = tempfile::tempdir().unwrap();
        let (thin, wide) = (d.path().join("thin.png"), d.path().join("wide.png"));
        GrayImage::new(1, 2000).save(&thin).unwrap();
        GrayImage::new(300, 200).save(&wide).unwrap();
        check_square_sizes(std::slice::from_ref(&wide), SquareFraming::Crop, 200, "the size").unwrap();
        let e =
            check_square_sizes(&[wide.clone(), thin.clone()], SquareFraming::Crop, 64, "the labels' size")
                .unwrap_err()
                .to_string();
        assert!(e.contains("thin.png is 1×2000") && e.contains("a 1×1 square") && e.contains("64×64"), "{e}");
        check_square_sizes(&[thin], SquareFraming::Pad, 64, "the size").unwrap();
    }

    #[test]
    fn a_frame_too_thin_for_its_padded_square_is_refused() {
        // 1×2000 padded to 2000²: at 256² the frame is 0.13 px wide
        let err = square_mask(None, [1, 2000], SquareFraming::Pad, 256).unwrap_err().to_string();
        assert!(err.contains("1×2000 frames, padded to 2000×2000") && err.contains("256×256"), "{err}");
    }

    #[test]
    fn a_padded_frame_allows_keypoints_only_inside_the_frame_away_from_the_padding() {
        // a 128×96 frame padded to 128² (16 rows above and below), at 64²: rows 8..56 are the frame,
        // keypoints allowed in rows 12..52 (4 px from the padding), every column (no padding there)
        let sq = square_mask(None, [128, 96], SquareFraming::Pad, 64).unwrap().unwrap();
        for y in 0..64 {
            for x in [0, 31, 63] {
                assert_eq!(sq.get_pixel(x, y)[0] == 255, (12..52).contains(&y), "pixel ({x}, {y})");
            }
        }
        // the user's mask follows the same padding: its masked left half stays masked
        let left = GrayImage::from_fn(128, 96, |x, _| image::Luma([if x < 64 { 0 } else { 1 }]));
        let both = square_mask(Some(&left), [128, 96], SquareFraming::Pad, 64).unwrap().unwrap();
        assert!((0..64).all(|y| (0..32).all(|x| both.get_pixel(x, y)[0] == 0)));
        assert!(both.get_pixel(40, 30)[0] == 255 && both.get_pixel(40, 10)[0] == 0);
        // the frame region: rows 8..56, no border off the padding
        let region = frame_region([128, 96], SquareFraming::Pad, 64).unwrap().unwrap();
        assert!((0..64).all(|y| (region.get_pixel(20, y)[0] == 255) == (8..56).contains(&y)));
        assert!(frame_region([128, 96], SquareFraming::Crop, 64).unwrap().is_none());
        // the padded image itself: black padding, the frame in the middle
        let grey = GrayF32::from_pixel(128, 96, image::Luma([200.0]));
        let img = &square_images(&grey, &[64], SquareFraming::Pad).unwrap()[0];
        assert_eq!((img.get_pixel(5, 7)[0], img.get_pixel(5, 8)[0], img.get_pixel(5, 56)[0]), (0, 200, 0));
    }

    #[test]
    fn even_sample_spreads_and_keeps_all_when_short() {
        let v: Vec<u32> = (0..10).collect();
        assert_eq!(even_sample(&v, 4), vec![0, 2, 5, 7]);
        assert_eq!(even_sample(&v, 10), v);
        assert_eq!(even_sample(&v, 300), v);
        assert_eq!(every_nth(&v, 3), vec![0, 3, 6, 9]);
    }

    #[test]
    fn listing_sorts_timestamps_numerically() {
        let d = tempfile::tempdir().unwrap();
        for n in ["1000.png", "999.png", "20000.PNG", "b.jpg", "a.jpeg", "notes.txt"] {
            std::fs::write(d.path().join(n), b"x").unwrap();
        }
        let names: Vec<String> = list_images(d.path())
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["999.png", "1000.png", "20000.PNG", "a.jpeg", "b.jpg"]);
    }

    #[test]
    fn bad_images_are_reported_by_name() {
        let d = tempfile::tempdir().unwrap();
        let good = d.path().join("1.png");
        GrayImage::from_pixel(8, 6, image::Luma([100])).save(&good).unwrap();
        let bad = d.path().join("2.png");
        std::fs::write(&bad, b"not a png").unwrap();
        let colour = d.path().join("3.png");
        image::RgbImage::new(8, 6).save(&colour).unwrap();
        let err = load_base_images(
            &[good.clone(), bad, colour],
            ImageKind::BayerRggb,
            &[4],
            None,
            SquareFraming::Crop,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("2 of 3") && err.contains("2.png") && err.contains("3.png"), "{err}");
        let ok = load_base_images(&[good], ImageKind::BayerRggb, &[4, 2], Some([8, 6]), SquareFraming::Crop)
            .unwrap();
        assert_eq!(ok[0].images[0].dimensions(), (4, 4));
        assert_eq!(ok[0].images[1].dimensions(), (2, 2));
        assert_eq!(ok[0].images[1][(0, 0)][0], 100);
    }
}
