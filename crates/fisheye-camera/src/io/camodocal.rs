//! camodocal calibration YAML, as VINS-Mono and VINS-Fusion read it (`docs/formats.md` §1):
//! `%YAML:1.0`, `model_type` (compared without case), `image_width`, `image_height` and per model:
//!
//! - `KANNALA_BRANDT`: `projection_parameters {k2, k3, k4, k5, mu, mv, u0, v0}` — camodocal's
//!   `r(θ) = θ + k2θ³ + k3θ⁵ + k4θ⁷ + k5θ⁹` is Kannala–Brandt with `k1…k4 = k2…k5`, `fx = mu`, `fy = mv`.
//! - `MEI`: `mirror_parameters {xi}`, `distortion_parameters {k1, k2, p1, p2}` (all zero: the unified
//!   model; anything else is refused), `projection_parameters {gamma1, gamma2, u0, v0}` (`fx = gamma1`).
//! - `SCARAMUZZA`: `poly_parameters {p0…p4}` (cam2world), `inv_poly_parameters {p0…p19}` (world2cam),
//!   `affine_parameters {ac, ad, ae, cx, cy}`. camodocal works in `(x = column, y = row)` with the ray
//!   `(x, y, −p(ρ))` and projects with `q = [[ac, ad], [ae, 1]]·m + (cx, cy)`: the OCam model with
//!   that affine matrix and centre, as they are. Trailing zero coefficients (camodocal's fixed-size
//!   arrays) are dropped.

use super::tree::{yaml_number, At};
use crate::model::CameraModel;
use crate::{Camera, FisheyeCamera};
use anyhow::{anyhow, bail, Context, Result};
use std::fmt::Write;

const POLY_SIZE: usize = 5;
const INV_POLY_SIZE: usize = 20;

pub(crate) fn detect(doc: &At) -> bool {
    doc.node.has("model_type")
}

pub(crate) fn camera_from_tree(doc: &At) -> Result<FisheyeCamera> {
    let type_field = doc.get("model_type")?;
    let model_type = type_field.str()?;
    let size = [doc.get("image_width")?.dimension()?, doc.get("image_height")?.dimension()?];
    let group = |g: &str, keys: &[&str]| -> Result<Vec<f64>> {
        let at = doc.get(g)?;
        keys.iter().map(|k| at.get(k)?.number()).collect()
    };
    let (model, fields) = match model_type.to_ascii_lowercase().as_str() {
        "kannala_brandt" => {
            let p = group("projection_parameters", &["k2", "k3", "k4", "k5", "mu", "mv", "u0", "v0"])?;
            let model = CameraModel::KannalaBrandt {
                focal: [p[4], p[5]],
                principal_point: [p[6], p[7]],
                skew: 0.0,
                k: [p[0], p[1], p[2], p[3]],
            };
            (model, "projection_parameters")
        }
        "mei" => {
            let xi = doc.get("mirror_parameters")?.get("xi")?.number()?;
            let d = group("distortion_parameters", &["k1", "k2", "p1", "p2"])?;
            if d.iter().any(|v| *v != 0.0) {
                bail!(
                    "field `distortion_parameters`: k1, k2, p1, p2 = {d:?}: the unified model with radial-tangential \
                     distortion is not a model this project supports (only all zero)"
                );
            }
            let p = group("projection_parameters", &["gamma1", "gamma2", "u0", "v0"])?;
            (
                CameraModel::Unified { focal: [p[0], p[1]], principal_point: [p[2], p[3]], xi },
                "projection_parameters",
            )
        }
        "scaramuzza" => {
            let names = |n: usize| (0..n).map(|i| format!("p{i}")).collect::<Vec<String>>();
            let polys = |g: &str, n: usize| -> Result<Vec<f64>> {
                let at = doc.get(g)?;
                names(n).iter().map(|k| at.get(k)?.number()).collect()
            };
            let pol = super::convert::trim_zeros(polys("poly_parameters", POLY_SIZE)?, 1);
            let inv = super::convert::trim_zeros(polys("inv_poly_parameters", INV_POLY_SIZE)?, 0);
            let a = group("affine_parameters", &["ac", "ad", "ae", "cx", "cy"])?;
            let model = CameraModel::OCam {
                cam2world: pol,
                world2cam: inv,
                centre: [a[3], a[4]],
                affine: [[a[0], a[1]], [a[2], 1.0]],
            };
            (model, "poly_parameters")
        }
        "pinhole" | "pinhole_full" => {
            bail!(
                "{}: a `{model_type}` camera is not a fisheye model this project supports",
                type_field.name()
            )
        }
        _ => bail!(
            "{}: `{model_type}` is not supported (expected KANNALA_BRANDT, MEI or SCARAMUZZA)",
            type_field.name()
        ),
    };
    FisheyeCamera::from_model(model, size).with_context(|| format!("field `{fields}`"))
}

/// The file's parameter groups: `(model_type, [(group, [(name, value)])])`.
#[allow(clippy::type_complexity)]
pub(crate) fn form(model: &CameraModel) -> Result<(&'static str, Vec<(&'static str, Vec<(String, f64)>)>)> {
    let named = |names: &[&str], v: &[f64]| -> Vec<(String, f64)> {
        names.iter().zip(v).map(|(n, v)| (n.to_string(), *v)).collect()
    };
    Ok(match model {
        CameraModel::Unified { focal: [fx, fy], principal_point: [cx, cy], xi } => (
            "MEI",
            vec![
                ("mirror_parameters", named(&["xi"], &[*xi])),
                ("distortion_parameters", named(&["k1", "k2", "p1", "p2"], &[0.0; 4])),
                ("projection_parameters", named(&["gamma1", "gamma2", "u0", "v0"], &[*fx, *fy, *cx, *cy])),
            ],
        ),
        CameraModel::OCam { .. } => {
            let CameraModel::OCam { cam2world, world2cam, centre, affine } =
                super::convert::ocam_normalised(model, (1, 1))?
            else {
                unreachable!()
            };
            let pol = super::convert::trim_zeros(cam2world, 1);
            let inv = super::convert::trim_zeros(world2cam, 0);
            if pol.len() > POLY_SIZE {
                bail!("camodocal's SCARAMUZZA model holds {POLY_SIZE} cam2world coefficients; this camera has {}", pol.len());
            }
            if inv.is_empty() {
                bail!("camodocal's SCARAMUZZA model projects with the inverse polynomial (world2cam), which this camera lacks");
            }
            if inv.len() > INV_POLY_SIZE {
                bail!(
                    "camodocal's SCARAMUZZA model holds {INV_POLY_SIZE} world2cam coefficients; this camera has {}",
                    inv.len()
                );
            }
            let padded = |v: &[f64], n: usize| -> Vec<(String, f64)> {
                (0..n).map(|i| (format!("p{i}"), v.get(i).copied().unwrap_or(0.0))).collect()
            };
            (
                "scaramuzza",
                vec![
                    ("poly_parameters", padded(&pol, POLY_SIZE)),
                    ("inv_poly_parameters", padded(&inv, INV_POLY_SIZE)),
                    (
                        "affine_parameters",
                        named(
                            &["ac", "ad", "ae", "cx", "cy"],
                            &[affine[0][0], affine[0][1], affine[1][0], centre[0], centre[1]],
                        ),
                    ),
                ],
            )
        }
        CameraModel::DoubleSphere { .. } | CameraModel::ExtendedUnified { .. } => {
            bail!("a {} camera has no camodocal form", model.title())
        }
        _ => {
            let ([fx, fy], [cx, cy], k) = super::convert::kannala_brandt_no_skew(model, "camodocal")
                .map_err(|e| anyhow!("{e}: no camodocal form"))?;
            (
                "KANNALA_BRANDT",
                vec![(
                    "projection_parameters",
                    named(
                        &["k2", "k3", "k4", "k5", "mu", "mv", "u0", "v0"],
                        &[k[0], k[1], k[2], k[3], fx, fy, cx, cy],
                    ),
                )],
            )
        }
    })
}

/// The file as camodocal's `writeToYamlFile` lays it out (an OpenCV FileStorage YAML).
pub(crate) fn text(cam: &FisheyeCamera) -> Result<String> {
    let (model_type, groups) = form(cam.model())?;
    let [w, h] = cam.size();
    let mut s = format!(
        "%YAML:1.0\n---\nmodel_type: {model_type}\ncamera_name: camera\nimage_width: {w}\nimage_height: {h}\n"
    );
    for (g, values) in groups {
        writeln!(s, "{g}:").unwrap();
        for (k, v) in values {
            writeln!(s, "   {k}: {}", yaml_number(v)).unwrap();
        }
    }
    Ok(s)
}
