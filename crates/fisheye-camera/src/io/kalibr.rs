//! Kalibr camchain YAML (`docs/formats.md` §1): one `camN` entry per camera with `camera_model`,
//! `intrinsics`, `distortion_model`, `distortion_coeffs` and `resolution` `[w, h]`.
//!
//! | `camera_model` + `distortion_model` | `intrinsics` | model |
//! |---|---|---|
//! | `pinhole` + `equidistant` | `fu fv pu pv`, `distortion_coeffs` `k1 k2 k3 k4` | `kannala_brandt` |
//! | `omni` + `none` | `xi fu fv pu pv` | `ucm` |
//! | `ds` + `none` | `xi alpha fu fv pu pv` | `double_sphere` |
//! | `eucm` + `none` | `alpha beta fu fv pu pv` | `eucm` |
//!
//! `pinhole` or `omni` with `radtan` (radial-tangential) distortion are refused, as is a pinhole
//! without distortion (not a fisheye camera).

use super::tree::{yaml_list, At};
use super::Selector;
use crate::model::CameraModel;
use crate::{Camera, FisheyeCamera};
use anyhow::{anyhow, bail, Context, Result};

/// The `camN` keys of the document, in camera order (by N).
fn camera_keys(doc: &At) -> Vec<String> {
    let mut keys: Vec<(u32, String)> = doc
        .node
        .keys()
        .into_iter()
        .filter_map(|k| k.strip_prefix("cam").and_then(|n| n.parse().ok()).map(|n| (n, k.to_string())))
        .collect();
    keys.sort();
    keys.into_iter().map(|(_, k)| k).collect()
}

/// True when the document has a `camN` entry that is a map.
pub(crate) fn detect(doc: &At) -> bool {
    camera_keys(doc).iter().any(|k| doc.get(k).is_ok_and(|c| c.entries_len().is_some()))
}

pub(crate) fn camera_from_tree(doc: &At, selector: Option<&Selector>) -> Result<FisheyeCamera> {
    let keys = camera_keys(doc);
    if keys.is_empty() {
        bail!("no camera: a Kalibr camchain has entries `cam0`, `cam1`, …");
    }
    let i = super::pick(&keys, selector, true)?;
    let cam = doc.get(&keys[i])?;
    let model_field = cam.get("camera_model")?;
    let camera_model = model_field.str()?;
    let distortion = match cam.opt("distortion_model")? {
        Some(d) => d.str()?.to_string(),
        None => "none".to_string(),
    };
    let dist_field = cam.opt("distortion_coeffs")?;
    let intr = cam.get("intrinsics")?;
    let size = cam.get("resolution")?.size()?;
    let no_distortion = |what: &str| -> Result<()> {
        if distortion != "none" {
            bail!(
                "field `{}.distortion_model`: `{distortion}` on a `{what}` camera is not supported (only `none`)",
                cam.path()
            );
        }
        Ok(())
    };
    let model = match (camera_model, distortion.as_str()) {
        ("pinhole", "equidistant") => {
            let [fu, fv, pu, pv] = intr.array::<4>()?;
            let k = dist_field.ok_or_else(|| anyhow!("field `{}.distortion_coeffs`: missing", cam.path()))?;
            CameraModel::KannalaBrandt { focal: [fu, fv], principal_point: [pu, pv], skew: 0.0, k: k.array::<4>()? }
        }
        ("pinhole" | "omni", "radtan") => bail!(
            "field `{}.distortion_model`: a `{camera_model}` camera with radial-tangential (`radtan`) distortion \
             is not a fisheye model this project supports",
            cam.path()
        ),
        ("pinhole", "none") => bail!(
            "field `{}.camera_model`: a pinhole camera without distortion is not a fisheye camera",
            cam.path()
        ),
        ("omni", _) => {
            no_distortion("omni")?;
            let [xi, fu, fv, pu, pv] = intr.array::<5>()?;
            CameraModel::Unified { focal: [fu, fv], principal_point: [pu, pv], xi }
        }
        ("ds", _) => {
            no_distortion("ds")?;
            let [xi, alpha, fu, fv, pu, pv] = intr.array::<6>()?;
            CameraModel::DoubleSphere { focal: [fu, fv], principal_point: [pu, pv], xi, alpha }
        }
        ("eucm", _) => {
            no_distortion("eucm")?;
            let [alpha, beta, fu, fv, pu, pv] = intr.array::<6>()?;
            CameraModel::ExtendedUnified { focal: [fu, fv], principal_point: [pu, pv], alpha, beta }
        }
        ("pinhole", other) => bail!(
            "field `{}.distortion_model`: `{other}` is not supported (a pinhole camera needs `equidistant`)",
            cam.path()
        ),
        (other, _) => bail!(
            "{}: camera model `{other}` is not supported (expected pinhole, omni, ds or eucm)",
            model_field.name()
        ),
    };
    FisheyeCamera::from_model(model, size).with_context(|| format!("field `{}.intrinsics`", cam.path()))
}

/// `(camera_model, distortion_model, intrinsics, distortion_coeffs)`.
pub(crate) fn form(model: &CameraModel) -> Result<(&'static str, &'static str, Vec<f64>, Vec<f64>)> {
    Ok(match model {
        CameraModel::DoubleSphere { focal: [fu, fv], principal_point: [pu, pv], xi, alpha } => {
            ("ds", "none", vec![*xi, *alpha, *fu, *fv, *pu, *pv], vec![])
        }
        CameraModel::ExtendedUnified { focal: [fu, fv], principal_point: [pu, pv], alpha, beta } => {
            ("eucm", "none", vec![*alpha, *beta, *fu, *fv, *pu, *pv], vec![])
        }
        CameraModel::Unified { focal: [fu, fv], principal_point: [pu, pv], xi } => {
            ("omni", "none", vec![*xi, *fu, *fv, *pu, *pv], vec![])
        }
        CameraModel::OCam { .. } => bail!("an OCamCalib camera has no Kalibr form"),
        _ => {
            let ([fu, fv], [pu, pv], k) = super::convert::kannala_brandt_no_skew(model, "Kalibr")
                .map_err(|e| anyhow!("{e}: no Kalibr form"))?;
            ("pinhole", "equidistant", vec![fu, fv, pu, pv], k.to_vec())
        }
    })
}

/// A camchain of one camera, `cam0`.
pub(crate) fn text(cam: &FisheyeCamera) -> Result<String> {
    let (camera_model, distortion_model, intrinsics, coeffs) = form(cam.model())?;
    let [w, h] = cam.size();
    Ok(format!(
        "cam0:\n  camera_model: {camera_model}\n  intrinsics: {}\n  distortion_model: {distortion_model}\n  \
         distortion_coeffs: {}\n  resolution: [{w}, {h}]\n",
        yaml_list(&intrinsics),
        yaml_list(&coeffs)
    ))
}
