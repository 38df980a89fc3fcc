//! The methods a benchmark compares: classical baselines, SuperPoint/MagicPoint weights and imported
//! features, all reduced to one interface so that every method goes through the same NMS, top-k and
//! metrics code.

use anyhow::{bail, Context, Result};
use image::GrayImage;
use keypoints::{feature_file, select_points, Detections, Detector};
use std::path::{Path, PathBuf};
use superpoint_net::{Compute, ComputeChoice, InferenceNet, LayoutChoice, SuperPointDetector};

/// The syntax of one method entry, for help texts.
pub const METHODS_HELP: &str =
    "Comma-separated methods: fast, harris, shi, sift, orb; NAME=WEIGHTS.safetensors \
(SuperPoint/MagicPoint weights, reported as NAME, e.g. fisheye-superpoint=fsp.safetensors); features=DIR \
(imported features: DIR/<image key>.npz with keypoints N×2 (x,y), scores N, optional descriptors N×D float32 \
or uint8 bits; reported as the folder's name)";

/// One evaluated method.
pub enum Method {
    /// Computes detections itself; `network` = the weights file and where and in which precision
    /// the network runs (`None` for classical methods).
    Detector { name: String, detector: Box<dyn Detector>, network: Option<(PathBuf, Compute)> },
    /// Reads detections computed elsewhere, one feature file per image key
    /// (`docs/formats.md` §2).
    Features { name: String, dir: PathBuf },
}

impl Method {
    /// A classical baseline by name (`fast`, `harris`, `shi`, `sift`, `orb`).
    pub fn classical(name: &str) -> Result<Method> {
        Ok(Method::Detector {
            name: name.to_string(),
            detector: cv_baselines::baseline(name)?,
            network: None,
        })
    }

    /// A network from safetensors weights (either layout), reported as `name`, run on `compute`.
    pub fn network(name: &str, weights: &Path, compute: Compute) -> Result<Method> {
        let net = InferenceNet::load_for(weights, LayoutChoice::Auto, compute)
            .with_context(|| format!("loading weights of method {name}"))?;
        Ok(Method::Detector {
            name: name.to_string(),
            detector: Box::new(SuperPointDetector::new(name, net)),
            network: Some((weights.to_path_buf(), compute)),
        })
    }

    /// Imported features in `dir`, reported as the folder's name.
    pub fn features(dir: &Path) -> Result<Method> {
        if !dir.is_dir() {
            bail!("features folder {} does not exist", dir.display());
        }
        Ok(Method::Features { name: folder_name(dir), dir: dir.to_path_buf() })
    }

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
    /// top `k` of the points at least `border` px inside the image (the protocol's one border rule,
    /// [`keypoints::Detector::detect_inside`]).
    pub fn detect(
        &self,
        image: &GrayImage,
        key: &str,
        nms: u32,
        k: usize,
        border: u32,
    ) -> Result<Detections> {
        match self {
            Method::Detector { detector, name, .. } => detector
                .detect_inside(image, nms, k, border)
                .with_context(|| format!("method {name} on image {key}")),
            Method::Features { dir, .. } => {
                let det =
                    feature_file::read_for_image(&feature_file::key_path(dir, key), image.dimensions())?;
                let all = select_points(det, nms, usize::MAX);
                Ok(keypoints::keep_inside_border(&all, [image.width(), image.height()], border, k))
            }
        }
    }
}

/// The methods of one benchmark run, with the entries they were parsed from (recorded in the report).
pub struct Methods {
    specs: Vec<String>,
    list: Vec<Method>,
}

impl Methods {
    /// Parse method entries: a classical name, `NAME=WEIGHTS.safetensors` or `features=DIR`
    /// ([`METHODS_HELP`]). Names must be unique.
    pub fn parse(specs: &[String], compute: ComputeChoice) -> Result<Methods> {
        let mut list: Vec<Method> = Vec::new();
        // resolved once, and only when a network is listed (classical runs need no libtorch device)
        let mut resolved = None;
        for spec in specs.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
            let method = match spec.split_once('=') {
                None => Method::classical(spec)?,
                Some(("features", dir)) => Method::features(Path::new(dir))?,
                Some((name, weights)) => {
                    let c = match resolved {
                        Some(c) => c,
                        None => *resolved.insert(compute.resolve()?),
                    };
                    Method::network(name, Path::new(weights), c)?
                }
            };
            if list.iter().any(|m| m.name() == method.name()) {
                bail!("method name {:?} is given twice in --methods", method.name());
            }
            list.push(method);
        }
        if list.is_empty() {
            bail!("--methods is empty");
        }
        Ok(Methods { specs: specs.to_vec(), list })
    }

    /// The entries as given.
    pub fn specs(&self) -> &[String] {
        &self.specs
    }

    /// The network methods: name → weights, device and precision (recorded in every report).
    pub fn networks(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for method in &self.list {
            if let Method::Detector { name, network: Some((weights, c)), .. } = method {
                m.insert(
                    name.clone(),
                    serde_json::json!({
                        "weights": weights,
                        "device": format!("{:?}", c.device).to_lowercase(),
                        "precision": c.precision,
                    }),
                );
            }
        }
        serde_json::Value::Object(m)
    }

    pub fn iter(&self) -> std::slice::Iter<'_, Method> {
        self.list.iter()
    }
}

fn folder_name(dir: &Path) -> String {
    dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "features".into())
}
