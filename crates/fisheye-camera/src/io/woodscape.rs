//! WoodScape calibration JSON (`docs/conventions.md` §2): `intrinsic.{k1..k4, width, height, aspect_ratio, cx_offset,
//! cy_offset}`; the principal point is `cx = width/2 + cx_offset − 0.5`, `cy = height/2 + cy_offset − 0.5`
//! (the offsets are relative to the image centre in a corner-origin convention; the −0.5 moves them to
//! `docs/conventions.md` §1's centre-origin pixels). `poly_order`, when given, must be the number of
//! coefficients `k1, k2, …` the file gives.

use super::tree::{self, At, Node};
use crate::poly::MAX_COEFFS;
use crate::{Camera, CameraPart, FisheyeCamera};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use serde_json::Value;
use std::path::Path;

/// Parse a WoodScape calibration document. Errors name the field.
pub fn camera_from_woodscape_json(doc: &Value) -> Result<FisheyeCamera> {
    camera_from_tree(&At::root(&Node::from_json_value(doc)))
}

pub(crate) fn camera_from_tree(doc: &At) -> Result<FisheyeCamera> {
    let intr = doc.get("intrinsic")?;
    if let Some(model) = intr.opt("model")? {
        if model.str().ok() != Some("radial_poly") {
            bail!("field `intrinsic.model`: expected \"radial_poly\", found {}", model.node.describe());
        }
    }
    // The coefficients given: k1, k2, … up to the first one missing.
    let given = (1..=MAX_COEFFS + 1).take_while(|i| intr.node.has(&format!("k{i}"))).count();
    match intr.opt("poly_order")? {
        Some(p) => {
            let order = p.number()?;
            if order != given as f64 {
                let missing = if (given as f64) < order {
                    format!("; `intrinsic.k{}` is missing", given + 1)
                } else {
                    String::new()
                };
                bail!(
                    "field `intrinsic.poly_order`: {order} disagrees with the {given} coefficients given \
                     (`intrinsic.k1`, `intrinsic.k2`, …){missing}"
                );
            }
        }
        None if given < 4 => bail!("field `intrinsic.k{}`: missing", given + 1),
        None => {}
    }
    if given > MAX_COEFFS {
        bail!("fields `intrinsic.k1`…: {given} coefficients, at most {MAX_COEFFS} are supported");
    }
    let coeffs = (1..=given).map(|i| intr.get(&format!("k{i}"))?.number()).collect::<Result<Vec<f64>>>()?;
    let (width, height) = (intr.get("width")?.dimension()?, intr.get("height")?.dimension()?);
    let aspect = intr.get("aspect_ratio")?.number()?;
    if aspect <= 0.0 {
        bail!("field `intrinsic.aspect_ratio`: {aspect} must be > 0");
    }
    let cx = width as f64 / 2.0 + intr.get("cx_offset")?.number()? - 0.5;
    let cy = height as f64 / 2.0 + intr.get("cy_offset")?.number()? - 0.5;
    FisheyeCamera::new(&coeffs, [cx, cy], aspect, [width, height]).map_err(|e| {
        let coefficients = format!("fields `intrinsic.k1`…`intrinsic.k{given}`");
        super::blame(e, &coefficients, |part| {
            Some(match part {
                CameraPart::Coefficients => coefficients.clone(),
                CameraPart::PrincipalPoint => "fields `intrinsic.cx_offset`, `intrinsic.cy_offset` \
                     (principal point = width/2 + cx_offset − 0.5, height/2 + cy_offset − 0.5)"
                    .into(),
                CameraPart::AspectRatio => "field `intrinsic.aspect_ratio`".into(),
                CameraPart::Size => "fields `intrinsic.width`, `intrinsic.height`".into(),
            })
        })
    })
}

/// Read a WoodScape calibration file. Errors name the file and the field.
pub fn read_woodscape_json(path: &Path) -> Result<FisheyeCamera> {
    let ctx = || format!("WoodScape calibration {}", path.display());
    let doc = tree::parse_json(&tree::read_text(path)?).with_context(ctx)?;
    camera_from_tree(&At::root(&doc)).with_context(ctx)
}

#[derive(Serialize)]
struct File {
    intrinsic: Intrinsic,
}

/// WoodScape's field order (alphabetical, as its files have it); sizes as floats, as WoodScape writes them.
#[derive(Serialize)]
struct Intrinsic {
    aspect_ratio: f64,
    cx_offset: f64,
    cy_offset: f64,
    height: f64,
    #[serde(flatten)]
    k: serde_json::Map<String, Value>,
    model: &'static str,
    poly_order: usize,
    width: f64,
}

/// The calibration text of a radial-polynomial camera of at most four coefficients (fewer are padded
/// with zeros; a Kannala–Brandt camera with no skew and `k2 = k3 = k4 = 0` is one). Only `intrinsic` is written (WoodScape's `extrinsic` and `name` are not
/// camera intrinsics).
pub(crate) fn woodscape_text(cam: &FisheyeCamera) -> Result<String> {
    let (mut coeffs, [cx, cy], aspect) = super::convert::radial_poly_form(cam.model())
        .context("WoodScape's calibration holds the radial polynomial only")?;
    if coeffs.len() > 4 {
        bail!(
            "WoodScape's calibration holds k1…k4 (its tools read no more); this camera's polynomial has {} \
             coefficients",
            coeffs.len()
        );
    }
    // WoodScape's tools read k1…k4: a shorter polynomial gets zero terms (the same camera).
    coeffs.resize(4, 0.0);
    let [w, h] = cam.size();
    let k = coeffs.iter().enumerate().map(|(i, v)| (format!("k{}", i + 1), Value::from(*v))).collect();
    let file = File {
        intrinsic: Intrinsic {
            aspect_ratio: aspect,
            cx_offset: cx - w as f64 / 2.0 + 0.5,
            cy_offset: cy - h as f64 / 2.0 + 0.5,
            height: h as f64,
            k,
            model: "radial_poly",
            poly_order: coeffs.len(),
            width: w as f64,
        },
    };
    let mut text = serde_json::to_string_pretty(&file)?;
    text.push('\n');
    Ok(text)
}
