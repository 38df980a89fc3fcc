//! The methods a benchmark compares: classical baselines, SuperPoint/MagicPoint weights and imported
//! features, all reduced to one interface so that every method goes through the same NMS, top-k and
//! metrics code.

use crate::shipped::ShippedModel;
use anyhow::{bail, Context, Result};
use image::GrayImage;
use keypoints::{feature_file, select_points, Detections, Detector};
use std::path::{Path, PathBuf};
use superpoint_net::{Compute, ComputeChoice, InferenceNet, LayoutChoice, SuperPointDetector};

/// The syntax of one method entry, for help texts.
pub const METHODS_HELP: &str =
    "Comma-separated methods: fast, harris, shi, sift, orb (classical); fisheye-superpoint, superpoint, \
magicpoint (the shipped networks: data/fisheye-superpoint/, data/superpoint-homographic/, data/magicpoint/); \
NAME=WEIGHTS.safetensors (any SuperPoint/MagicPoint weights, reported as NAME); features=DIR (imported \
features: DIR/<image key>.npz with keypoints N×2 (x,y), scores N, optional descriptors N×D float32 or uint8 \
bits; reported as the folder's name)";

/// The methods both benchmarks run when none are given: the classical baselines and the shipped
/// FisheyeSuperPoint.
pub const DEFAULT_METHODS: &str = "fast,harris,shi,sift,orb,fisheye-superpoint";

/// The weights of a network method, where and how it runs, and which shipped network it is.
#[derive(Clone, Debug)]
pub struct Network {
    pub weights: PathBuf,
    pub compute: Compute,
    /// For the names of the shipped networks (`fisheye-superpoint`, …): which one.
    pub shipped: Option<ShippedModel>,
}

/// One evaluated method.
pub enum Method {
    /// Computes detections itself; `network` = the weights file and where and in which precision
    /// the network runs (`None` for classical methods).
    Detector { name: String, detector: Box<dyn Detector>, network: Option<Network> },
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
        Self::load_network(name, Network { weights: weights.to_path_buf(), compute, shipped: None })
    }

    /// A network the project ships (`data/`), under its method name, run on `compute`; the weights
    /// are found by [`ShippedModel::require`], as `detect` finds its default.
    pub fn shipped(model: ShippedModel, compute: Compute) -> Result<Method> {
        let weights = model.require()?;
        Self::load_network(model.method_name(), Network { weights, compute, shipped: Some(model) })
    }

    fn load_network(name: &str, network: Network) -> Result<Method> {
        let net = InferenceNet::load_for(&network.weights, LayoutChoice::Auto, network.compute)
            .with_context(|| format!("loading weights of method {name}"))?;
        Ok(Method::Detector {
            name: name.to_string(),
            detector: Box::new(SuperPointDetector::new(name, net)),
            network: Some(network),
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
    /// Parse method entries: a classical name, the name of a shipped network
    /// (`fisheye-superpoint`, `superpoint`, `magicpoint`), `NAME=WEIGHTS.safetensors` or
    /// `features=DIR` ([`METHODS_HELP`]). Names must be unique.
    pub fn parse(specs: &[String], compute: ComputeChoice) -> Result<Methods> {
        let mut list: Vec<Method> = Vec::new();
        // resolved once, and only when a network is listed (classical runs need no libtorch device)
        let mut resolved = None;
        let mut device = || -> Result<Compute> {
            Ok(match resolved {
                Some(c) => c,
                None => *resolved.insert(compute.resolve()?),
            })
        };
        for spec in specs.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
            let method = match spec.split_once('=') {
                None => match ShippedModel::from_method_name(spec) {
                    Some(model) => Method::shipped(model, device()?)?,
                    None => Method::classical(spec).map_err(|_| {
                        anyhow::anyhow!(
                            "unknown method {spec:?} in --methods: expected a classical method (fast, \
                             harris, shi, sift, orb), a shipped network ({}), NAME=WEIGHTS.safetensors \
                             or features=DIR",
                            ShippedModel::ALL.map(ShippedModel::method_name).join(", ")
                        )
                    })?,
                },
                Some(("features", dir)) => Method::features(Path::new(dir))?,
                Some((name, weights)) => Method::network(name, Path::new(weights), device()?)?,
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

    /// The network methods: name → weights, device and precision, and for a shipped network
    /// which one it is (recorded in every report).
    pub fn networks(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for method in &self.list {
            if let Method::Detector { name, network: Some(n), .. } = method {
                let mut entry = serde_json::json!({
                    "weights": n.weights,
                    "device": format!("{:?}", n.compute.device).to_lowercase(),
                    "precision": n.compute.precision,
                });
                if let Some(model) = n.shipped {
                    entry["shipped"] = model.title().into();
                }
                m.insert(name.clone(), entry);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn cpu() -> ComputeChoice {
        ComputeChoice {
            device: superpoint_net::DeviceChoice::Cpu,
            precision: superpoint_net::PrecisionChoice::Fp32,
        }
    }

    #[test]
    fn the_shipped_networks_are_methods_by_name() {
        let specs: Vec<String> =
            ["fisheye-superpoint", "superpoint", "magicpoint", "fast"].map(String::from).into();
        let methods = Methods::parse(&specs, cpu()).unwrap();
        let names: Vec<&str> = methods.iter().map(Method::name).collect();
        assert_eq!(names, ["fisheye-superpoint", "superpoint", "magicpoint", "fast"]);
        let nets = methods.networks();
        for (name, file) in [
            ("fisheye-superpoint", "data/fisheye-superpoint/fisheye-superpoint.safetensors"),
            ("superpoint", "data/superpoint-homographic/superpoint-homographic.safetensors"),
            ("magicpoint", "data/magicpoint/magicpoint.safetensors"),
        ] {
            let w = nets[name]["weights"].as_str().unwrap();
            assert!(w.ends_with(file) && !w.contains(".."), "{name}: {w}");
            assert!(nets[name]["shipped"].as_str().unwrap().starts_with("the shipped"), "{nets}");
        }
        assert!(nets.get("fast").is_none());
        let descriptors: Vec<bool> = methods.iter().map(Method::has_descriptors).collect();
        assert_eq!(descriptors, [true, true, false, false], "MagicPoint is a detector only");
    }

    #[test]
    fn unknown_names_list_what_is_known_and_defaults_include_fisheye_superpoint() {
        let e = Methods::parse(&["fisheye-superpiont".into()], cpu()).err().unwrap().to_string();
        for known in ["fast", "orb", "fisheye-superpoint", "superpoint", "magicpoint", "NAME=WEIGHTS"] {
            assert!(e.contains(known), "{e}");
        }
        assert!(DEFAULT_METHODS.split(',').any(|m| m == "fisheye-superpoint"));
        assert!(DEFAULT_METHODS.split(',').all(|m| m.trim() == m && !m.is_empty()));
    }
}
