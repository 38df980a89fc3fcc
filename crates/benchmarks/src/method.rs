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

/// Whether the commands refine keypoints to sub-pixel positions unless told otherwise
/// (`--subpixel`; `docs/conventions.md` §5): on, chosen on the validation split for the networks'
/// better-localised matches and relative poses (`docs/protocol.md`). `false` is the paper's protocol.
pub const DEFAULT_SUBPIXEL: bool = true;

/// How every method of a run detects, beside its own recipe: where the networks run, and whether
/// points are refined to sub-pixel positions where the method has a refinement (networks: a
/// quadratic fit on the logarithm of the probability map; Harris, Shi–Tomasi: `cornerSubPix`; SIFT:
/// its own; FAST, ORB: none; imported features: as imported), each within ±0.5 px of the pixel it
/// was chosen at. Every benchmark parses its methods with it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MethodOptions {
    pub compute: ComputeChoice,
    pub subpixel: bool,
}

impl Default for MethodOptions {
    fn default() -> Self {
        MethodOptions { compute: ComputeChoice::default(), subpixel: DEFAULT_SUBPIXEL }
    }
}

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
    /// (`docs/formats.md` §2). `descriptors`: whether its files hold descriptors, known once
    /// [`Methods::check_features`] has read them.
    Features { name: String, dir: PathBuf, descriptors: std::sync::OnceLock<bool> },
}

impl Method {
    /// A classical baseline by name (`fast`, `harris`, `shi`, `sift`, `orb`); `subpixel` as
    /// [`MethodOptions::subpixel`].
    pub fn classical(name: &str, subpixel: bool) -> Result<Method> {
        Ok(Method::Detector {
            name: name.to_string(),
            detector: cv_baselines::baseline_with(name, subpixel)?,
            network: None,
        })
    }

    /// A network from safetensors weights (either layout), reported as `name`, run on `compute`;
    /// `subpixel` as [`MethodOptions::subpixel`].
    pub fn network(name: &str, weights: &Path, compute: Compute, subpixel: bool) -> Result<Method> {
        let network = Network { weights: weights.to_path_buf(), compute, shipped: None };
        Self::load_network(name, network, subpixel)
    }

    /// A network the project ships (`data/`), under its method name, run on `compute`; the weights
    /// are found by [`ShippedModel::require`], as `detect` finds its default.
    pub fn shipped(model: ShippedModel, compute: Compute, subpixel: bool) -> Result<Method> {
        let weights = model.require()?;
        let network = Network { weights, compute, shipped: Some(model) };
        Self::load_network(model.method_name(), network, subpixel)
    }

    fn load_network(name: &str, network: Network, subpixel: bool) -> Result<Method> {
        let net = InferenceNet::load_for(&network.weights, LayoutChoice::Auto, network.compute)
            .with_context(|| format!("loading weights of method {name}"))?;
        let mut detector = SuperPointDetector::new(name, net);
        detector.decode.subpixel = subpixel;
        Ok(Method::Detector { name: name.to_string(), detector: Box::new(detector), network: Some(network) })
    }

    /// Imported features in `dir`, reported as the folder's name.
    pub fn features(dir: &Path) -> Result<Method> {
        match std::fs::metadata(dir) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => bail!(
                "features={}: this is a file; expected a folder of feature files (<image key>.npz)",
                dir.display()
            ),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                bail!("features={}: the folder does not exist", dir.display())
            }
            Err(e) => bail!("features={}: {e}", dir.display()),
        }
        let descriptors = std::sync::OnceLock::new();
        Ok(Method::Features { name: folder_name(dir), dir: dir.to_path_buf(), descriptors })
    }

    pub fn name(&self) -> &str {
        match self {
            Method::Detector { name, .. } | Method::Features { name, .. } => name,
        }
    }

    /// The sub-pixel refinement of its points, in words ([`Detector::subpixel`]; imported features:
    /// `"as imported"`).
    pub fn subpixel(&self) -> &str {
        match self {
            Method::Detector { detector, .. } => detector.subpixel(),
            Method::Features { .. } => "as imported",
        }
    }

    /// Whether the method yields descriptors (imported features: whether their files hold them, as
    /// [`Methods::check_features`] found; `true` until they were checked).
    pub fn has_descriptors(&self) -> bool {
        match self {
            Method::Detector { detector, .. } => detector.has_descriptors(),
            Method::Features { descriptors, .. } => descriptors.get().copied().unwrap_or(true),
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

/// The methods of one benchmark run, with the entries they were parsed from and the options they
/// were made with (recorded in the report).
pub struct Methods {
    specs: Vec<String>,
    subpixel: bool,
    list: Vec<Method>,
}

impl Methods {
    /// Parse method entries: a classical name, the name of a shipped network
    /// (`fisheye-superpoint`, `superpoint`, `magicpoint`), `NAME=WEIGHTS.safetensors` or
    /// `features=DIR` ([`METHODS_HELP`]). Names must be unique.
    pub fn parse(specs: &[String], options: MethodOptions) -> Result<Methods> {
        let MethodOptions { compute, subpixel } = options;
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
                    Some(model) => Method::shipped(model, device()?, subpixel)?,
                    None => Method::classical(spec, subpixel).map_err(|_| {
                        anyhow::anyhow!(
                            "unknown method {spec:?} in --methods: expected a classical method (fast, \
                             harris, shi, sift, orb), a shipped network ({}), NAME=WEIGHTS.safetensors \
                             or features=DIR",
                            ShippedModel::ALL.map(ShippedModel::method_name).join(", ")
                        )
                    })?,
                },
                Some(("features", dir)) => Method::features(Path::new(dir))?,
                Some((name, weights)) => Method::network(name, Path::new(weights), device()?, subpixel)?,
            };
            if list.iter().any(|m| m.name() == method.name()) {
                bail!("method name {:?} is given twice in --methods", method.name());
            }
            list.push(method);
        }
        if list.is_empty() {
            bail!("--methods is empty");
        }
        Ok(Methods { specs: specs.to_vec(), subpixel, list })
    }

    /// What `report.json` records of the sub-pixel setting: `{"on": bool, "methods": {name: the
    /// refinement each method applied, "none" where it has none or the setting is off}}`.
    pub fn subpixel_record(&self) -> serde_json::Value {
        let methods: serde_json::Map<String, serde_json::Value> =
            self.list.iter().map(|m| (m.name().to_string(), m.subpixel().into())).collect();
        serde_json::json!({"on": self.subpixel, "methods": methods})
    }

    /// Whether sub-pixel refinement was asked for ([`MethodOptions::subpixel`]).
    pub fn subpixel(&self) -> bool {
        self.subpixel
    }

    /// `--compare a:b` names two different methods of this run (checked before anything is
    /// evaluated; whether the two have values to compare is known only after, see
    /// [`crate::BenchReport::add_comparison`]).
    pub fn check_comparison(&self, a: &str, b: &str) -> Result<()> {
        anyhow::ensure!(
            a != b,
            "--compare {a}:{b}: a method compared with itself; expected two different methods"
        );
        for m in [a, b] {
            anyhow::ensure!(
                self.list.iter().any(|x| x.name() == m),
                "--compare {a}:{b}: no method named {m} among --methods"
            );
        }
        Ok(())
    }

    /// Read every feature file of one table — `images` lists each image key with the size of the
    /// image it belongs to — before anything is evaluated, so that a bad file fails the run at
    /// once, naming it. A folder whose files hold no keypoint at all cannot be measured and is
    /// refused (one image without keypoints is legitimate and scores as such); its files must all
    /// have descriptors or none (without them the method is left out of the descriptor tables,
    /// like a classical detector). Networks and classical methods need no check.
    pub fn check_features(&self, images: &[(String, [u32; 2])]) -> Result<()> {
        for method in &self.list {
            let Method::Features { dir, descriptors, .. } = method else { continue };
            let (mut points, mut with, mut without) = (0usize, None, None);
            for (key, size) in images {
                let path = feature_file::key_path(dir, key);
                let det = feature_file::read_for_image(&path, (size[0], size[1]))?;
                points += det.len();
                let slot = if det.descriptors.is_some() { &mut with } else { &mut without };
                slot.get_or_insert(path);
            }
            anyhow::ensure!(
                points > 0,
                "features={}: none of the {} feature files this run reads holds a keypoint (e.g. {}): \
                 there is nothing to measure",
                dir.display(),
                images.len(),
                images
                    .first()
                    .map(|(k, _)| feature_file::key_path(dir, k).display().to_string())
                    .unwrap_or_default()
            );
            if let (Some(a), Some(b)) = (&with, &without) {
                bail!(
                    "features={}: {} has descriptors but {} has none; expected all files with a \
                     'descriptors' array or none",
                    dir.display(),
                    a.display(),
                    b.display()
                );
            }
            let has = with.is_some();
            if descriptors.get().is_some_and(|&before| before != has) {
                let example = with.or(without).map(|p| p.display().to_string()).unwrap_or_default();
                bail!(
                    "features={}: {example} {} descriptors, unlike the files of the other table; \
                     expected all files with a 'descriptors' array or none",
                    dir.display(),
                    if has { "has" } else { "has no" }
                );
            }
            let _ = descriptors.set(has);
        }
        Ok(())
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

/// The protocol line's words for the sub-pixel setting (`report.md`).
pub(crate) fn subpixel_rule(on: bool) -> String {
    if on {
        "sub-pixel keypoints (--subpixel true: networks refined on their probability map, Harris and \
         Shi–Tomasi by cornerSubPix, SIFT at its own positions, each within ±0.5 px of its pixel; FAST \
         and ORB on pixels)"
            .into()
    } else {
        "keypoints on integer pixels (--subpixel false)".into()
    }
}

fn folder_name(dir: &Path) -> String {
    dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "features".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cpu() -> MethodOptions {
        let compute = ComputeChoice {
            device: superpoint_net::DeviceChoice::Cpu,
            precision: superpoint_net::PrecisionChoice::Fp32,
        };
        MethodOptions { compute, subpixel: false }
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
