//! The `--methods` list of the benchmarks: classical baselines, SuperPoint weights and imported
//! features, all reduced to one interface so every method goes through the same NMS, top-k and
//! metrics code.

use anyhow::{bail, Context, Result};
use image::GrayImage;
use keypoints::{select_points, Detections, Detector};
use std::path::{Path, PathBuf};
use superpoint_net::{DeviceChoice, InferenceNet, LayoutChoice, SuperPointDetector};

/// Help text for `--methods`.
pub const METHODS_HELP: &str =
    "Comma-separated methods: fast, harris, shi, sift, orb; NAME=WEIGHTS.safetensors \
(SuperPoint/MagicPoint weights, reported as NAME, e.g. fisheye-superpoint=fsp.safetensors); features=DIR \
(imported features: DIR/<image key>.npz with keypoints N×2 (x,y), scores N, optional descriptors N×D float32 \
or uint8 bits; reported as the folder's name)";

/// One evaluated method.
pub enum Method {
    /// Computes detections itself.
    Detector { name: String, detector: Box<dyn Detector> },
    /// Reads detections computed elsewhere, one npz file per image key.
    Features { name: String, dir: PathBuf },
}

impl Method {
    pub fn name(&self) -> &str {
        match self {
            Method::Detector { name, .. } | Method::Features { name, .. } => name,
        }
    }

    /// Whether the method yields descriptors (imported features: whether the first file read has them,
    /// unknown until then, so `true`).
    pub fn has_descriptors(&self) -> bool {
        match self {
            Method::Detector { detector, .. } => detector.has_descriptors(),
            Method::Features { .. } => true,
        }
    }

    /// Detections on `image` (whose imported-features file is `<key>.npz`), box NMS of side `nms`,
    /// top `k`.
    pub fn detect(&self, image: &GrayImage, key: &str, nms: u32, k: usize) -> Result<Detections> {
        match self {
            Method::Detector { detector, name } => {
                detector.detect(image, nms, k).with_context(|| format!("method {name} on image {key}"))
            }
            Method::Features { dir, .. } => {
                let path = dir.join(format!("{key}.npz"));
                let det = Detections::read_npz(&path)?;
                if let Some(p) = det.points.iter().find(|p| {
                    !(p[0] >= -0.5
                        && p[1] >= -0.5
                        && p[0] < image.width() as f32 - 0.5
                        && p[1] < image.height() as f32 - 0.5)
                }) {
                    bail!(
                        "{}: keypoint {p:?} lies outside the {}×{} image it belongs to",
                        path.display(),
                        image.width(),
                        image.height()
                    );
                }
                Ok(select_points(det, nms, k))
            }
        }
    }
}

/// Parse `--methods` entries.
pub fn parse_methods(specs: &[String], device: DeviceChoice) -> Result<Vec<Method>> {
    let mut out: Vec<Method> = Vec::new();
    for spec in specs.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        let method = match spec.split_once('=') {
            None => Method::Detector { name: spec.to_string(), detector: cv_baselines::baseline(spec)? },
            Some(("features", dir)) => {
                let dir = PathBuf::from(dir);
                if !dir.is_dir() {
                    bail!("features folder {} does not exist", dir.display());
                }
                Method::Features { name: folder_name(&dir), dir }
            }
            Some((name, weights)) => {
                let path = Path::new(weights);
                let dev = device.resolve()?;
                let net = InferenceNet::load(path, LayoutChoice::Auto, dev)
                    .with_context(|| format!("loading weights of method {name}"))?;
                Method::Detector {
                    name: name.to_string(),
                    detector: Box::new(SuperPointDetector::new(name, net)),
                }
            }
        };
        if out.iter().any(|m| m.name() == method.name()) {
            bail!("method name {:?} is given twice in --methods", method.name());
        }
        out.push(method);
    }
    if out.is_empty() {
        bail!("--methods is empty");
    }
    Ok(out)
}

fn folder_name(dir: &Path) -> String {
    dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "features".into())
}
