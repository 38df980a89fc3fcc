//! Detection and matching on images held in memory (what the Python package calls): the network,
//! decoding, keypoint mask, contrast rule, descriptor matching and verification of `detect` and
//! `match` ([`crate::detect`], [`crate::matching`]), with a decoded `image::DynamicImage` in place
//! of a file and the results returned instead of written.
//!
//! An image goes the way a file's pixels go in `detect`: grey by `warp_lut::preprocess::grey_f32`
//! (8-bit grey as it is; RGB weighted 0.299, 0.587, 0.114; floating-point images are in [0, 1]),
//! rounded to 8 bits, resized to [`DetectorOptions::size`] when one is given. Keypoints are in
//! the pixels of the input image (`docs/conventions.md` §1), as in `detect`'s JSON.
//!
//! ```no_run
//! use pipeline::detect::DetectorOptions;
//! use pipeline::in_memory::ImageDetector;
//! # fn main() -> anyhow::Result<()> {
//! let detector = ImageDetector::new(DetectorOptions::default())?; // the shipped FisheyeSuperPoint
//! let image = image::DynamicImage::ImageLuma8(image::GrayImage::new(640, 480));
//! let found = detector.detect(&image, "a black frame")?;
//! assert!(found.detections.is_empty(), "a flat image has no keypoint");
//! # Ok(()) }
//! ```

use crate::detect::{check_size, decode_one, input_of, load_mask, DetectorOptions, ImageTime};
use crate::matching::{match_pair_of, PairImage, PairMatches, PairRule};
use anyhow::{ensure, Context, Result};
use datasets::mask_source::MaskSource;
use fisheye_camera::FisheyeCamera;
use image::{DynamicImage, GrayImage};
use keypoints::{Detections, KeypointMask};
use std::path::{Path, PathBuf};
use superpoint_net::{Precision, SuperPointDetector};

/// What the results hold, re-exported for callers of this module: the descriptors of
/// [`ImageDetections`], and a verification's model (`rows`: a rotation as row-major rows).
pub use keypoints::Descriptors;
pub use metrics::verify::{rows, FittedModel, Verification};

/// A network loaded once with its decoding options, for images in memory.
pub struct ImageDetector {
    detector: SuperPointDetector,
    options: DetectorOptions,
    weights: PathBuf,
    /// A mask file, read once (`MaskSource::Auto` is found on each image instead).
    mask: Option<(String, KeypointMask)>,
}

/// One image's detections, with the 8-bit grey image they were found on.
#[derive(Clone, Debug)]
pub struct ImageDetections {
    /// Keypoints in input-image pixels, best first; scores; 256-d descriptors (unit length; none
    /// for MagicPoint).
    pub detections: Detections,
    /// The input image in 8-bit grey, at its own size (what matching's texture rule reads).
    pub grey: GrayImage,
    /// `[width, height]` the network saw ([`DetectorOptions::size`], else the input's size).
    pub net_size: [u32; 2],
    /// Where the time went (network, decoding; `read_s` is 0 for an image given in memory).
    pub time: ImageTime,
}

impl ImageDetector {
    /// Load the network of `options` ([`DetectorOptions::build_detector`]: validated, on its
    /// device, in its precision) and read its mask file, if any. `options.batch` is not used.
    pub fn new(options: DetectorOptions) -> Result<Self> {
        let detector = options.build_detector()?;
        let weights = options.weights()?;
        let mask = match options.mask {
            Some(MaskSource::File(_)) => load_mask(&options, None, &progress::Hidden)?,
            _ => None,
        };
        Ok(ImageDetector { detector, options, weights, mask })
    }

    /// The options the detector was made with.
    pub fn options(&self) -> &DetectorOptions {
        &self.options
    }

    /// The weights file the network was loaded from.
    pub fn weights(&self) -> &Path {
        &self.weights
    }

    /// The precision the network computes in (`docs/precision.md`).
    pub fn precision(&self) -> Precision {
        self.detector.precision()
    }

    /// Whether the network has a descriptor head (SuperPoint; not MagicPoint).
    pub fn has_descriptors(&self) -> bool {
        keypoints::Detector::has_descriptors(&self.detector)
    }

    /// Detect on `image` (named `name` in errors) exactly as `detect` does on a file holding these
    /// pixels: the mask (a file's must have the image's size; `auto` is this image's circle) and
    /// the border are checked first.
    pub fn detect(&self, image: &DynamicImage, name: &str) -> Result<ImageDetections> {
        let input = input_of(image, self.options.size, &name)?;
        let auto = match self.options.mask {
            Some(MaskSource::Auto) => {
                let (mask, mask_name, _) = datasets::mask_source::auto_mask(&input.grey, &name, None)?;
                Some((mask_name, KeypointMask::new(mask)))
            }
            _ => None,
        };
        let mask = auto.as_ref().or(self.mask.as_ref());
        check_size(&name, input.grey.dimensions().into(), &self.options, mask)?;
        let dense = self.detector.dense(&input.net_input).with_context(|| format!("detecting on {name}"))?;
        let (detections, _, time) = decode_one(&self.detector, &input, dense, &self.options, mask)?;
        let net_size = input.net_input.dimensions().into();
        Ok(ImageDetections { detections, grey: input.grey, net_size, time })
    }

    /// [`Self::detect`] on an image file, read as `detect` reads it (`datasets::image_file::open`).
    pub fn detect_file(&self, path: &Path) -> Result<ImageDetections> {
        let image = datasets::image_file::open(path)?;
        self.detect(&image, &path.display().to_string())
    }

    /// Match two images this detector found keypoints on, as `match` matches a pair: `rule`
    /// ([`PairRule::check`]ed here), and for bearings and the essential matrix the camera of A
    /// and of B with their files' names (each of its image's size).
    pub fn match_pair(
        &self,
        rule: &PairRule,
        a: &ImageDetections,
        b: &ImageDetections,
        cameras: Option<[(&FisheyeCamera, &str); 2]>,
    ) -> Result<PairMatches> {
        rule.check(cameras.is_some())?;
        ensure!(
            self.has_descriptors(),
            "{} has no descriptor head (MagicPoint): cannot match",
            self.weights.display()
        );
        let [ca, cb] = cameras.map_or([None, None], |[a, b]| [Some(a), Some(b)]);
        let (na, nb) = ("image A", "image B");
        match_pair_of(
            rule,
            PairImage { name: &na, grey: &a.grey, detections: &a.detections, camera: ca },
            PairImage { name: &nb, grey: &b.grey, detections: &b.detections, camera: cb },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::{detect_images, DetectJob};
    use crate::matching::Verify;
    use superpoint_net::{ComputeChoice, DeviceChoice};

    fn options(weights: PathBuf) -> DetectorOptions {
        DetectorOptions {
            weights: Some(weights),
            k: 50,
            compute: ComputeChoice { device: DeviceChoice::Cpu, precision: Default::default() },
            ..Default::default()
        }
    }

    fn random_net(dir: &Path) -> PathBuf {
        let weights = dir.join("w.safetensors");
        superpoint_net::tch::manual_seed(3);
        let net = superpoint_net::SuperPointNet::new(
            superpoint_net::Arch::superpoint(superpoint_net::Layout::Rpautrat),
            superpoint_net::tch::Device::Cpu,
        );
        net.save(&weights).unwrap();
        weights
    }

    /// The same pixels in memory and in a file give `detect`'s keypoints, scores and descriptors
    /// exactly, grey or RGB; a mask file of another size and an oversized border are refused
    /// naming the image.
    #[test]
    fn in_memory_detection_is_detect_on_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let weights = random_net(dir.path());
        let rgb = image::RgbImage::from_fn(67, 45, |x, y| {
            image::Rgb([((x * 7 + y * 13 + x * y) % 256) as u8, (x * 3 % 256) as u8, (y * 11 % 256) as u8])
        });
        let path = dir.path().join("a.png");
        rgb.save(&path).unwrap();
        let job = DetectJob {
            images: vec![path.clone()],
            detector: options(weights.clone()),
            out: dir.path().join("a"),
            dense: false,
            viz: None,
        };
        detect_images(&job, &progress::Hidden).unwrap();
        let arrays = keypoints::npz::read_npz(&dir.path().join("a.npz")).unwrap();
        let get = |n: &str| arrays.iter().find(|(k, _)| k == n).unwrap().1.data.clone();
        let detector = ImageDetector::new(options(weights.clone())).unwrap();
        for found in [
            detector.detect(&DynamicImage::ImageRgb8(rgb.clone()), "memory").unwrap(),
            detector.detect_file(&path).unwrap(),
        ] {
            let d = &found.detections;
            assert!(!d.is_empty());
            assert_eq!(
                keypoints::npz::NpyData::F32(d.points.iter().flatten().copied().collect()),
                get("keypoints")
            );
            assert_eq!(keypoints::npz::NpyData::F32(d.scores.clone()), get("scores"));
            let Some(keypoints::Descriptors::Float { data, .. }) = &d.descriptors else { panic!() };
            assert_eq!(keypoints::npz::NpyData::F32(data.clone()), get("descriptors"));
            assert_eq!(found.net_size, [67, 45]);
        }
        let mask = dir.path().join("mask.png");
        GrayImage::from_pixel(10, 10, image::Luma([255])).save(&mask).unwrap();
        let masked = ImageDetector::new(DetectorOptions {
            mask: Some(MaskSource::File(mask)),
            ..options(weights.clone())
        })
        .unwrap();
        let e = format!("{:#}", masked.detect(&DynamicImage::ImageRgb8(rgb.clone()), "frame 7").unwrap_err());
        assert!(e.contains("frame 7") && e.contains("10×10") && e.contains("67×45"), "{e}");
        let bordered = ImageDetector::new(DetectorOptions { border: 30, ..options(weights) }).unwrap();
        let e = format!("{:#}", bordered.detect(&DynamicImage::ImageRgb8(rgb), "frame 8").unwrap_err());
        assert!(e.contains("frame 8") && e.contains("border of 30 px"), "{e}");
    }

    /// An image matched with itself: every keypoint with itself, all inliers of the identity
    /// homography; the essential matrix without a camera is refused with `match`'s message.
    #[test]
    fn an_image_matches_itself() {
        let dir = tempfile::tempdir().unwrap();
        let detector = ImageDetector::new(options(random_net(dir.path()))).unwrap();
        let grey = GrayImage::from_fn(64, 48, |x, y| image::Luma([((x * 7 + y * 13 + x * y) % 256) as u8]));
        let found = detector.detect(&DynamicImage::ImageLuma8(grey), "g").unwrap();
        let rule = PairRule { verify: Verify::Homography, ..Default::default() };
        let pair = detector.match_pair(&rule, &found, &found, None).unwrap();
        assert!(!pair.matches.is_empty());
        assert!(pair.matches.iter().all(|m| m.a == m.b));
        assert!(pair.verification.inliers.iter().all(|&i| i));
        let rule = PairRule { verify: Verify::Essential, ..Default::default() };
        let e = detector.match_pair(&rule, &found, &found, None).unwrap_err().to_string();
        assert!(e.contains("--verify essential works on bearings"), "{e}");
    }
}
