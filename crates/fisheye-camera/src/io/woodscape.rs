//! WoodScape calibration JSON (`docs/conventions.md` §2): `intrinsic.{k1..k4, width, height, aspect_ratio, cx_offset,
//! cy_offset}`; the principal point is `cx = width/2 + cx_offset − 0.5`, `cy = height/2 + cy_offset − 0.5`
//! (the offsets are relative to the image centre in a corner-origin convention; the −0.5 moves them to
//! `docs/conventions.md` §1's centre-origin pixels).

use super::json_fields::{field, number};
use crate::FisheyeCamera;
use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::path::Path;

/// Parse a WoodScape calibration document. Errors name the field.
pub fn camera_from_woodscape_json(doc: &Value) -> Result<FisheyeCamera> {
    if let Ok(model) = field(doc, "intrinsic.model") {
        if model.as_str() != Some("radial_poly") {
            bail!("field `intrinsic.model`: expected \"radial_poly\", found {model}");
        }
    }
    let coeffs = ["k1", "k2", "k3", "k4"]
        .iter()
        .map(|k| number(doc, &format!("intrinsic.{k}")))
        .collect::<Result<Vec<f64>>>()?;
    let dim = |name: &str| -> Result<u32> {
        let path = format!("intrinsic.{name}");
        super::json_fields::dimension_value(field(doc, &path)?, &path)
    };
    let (width, height) = (dim("width")?, dim("height")?);
    let aspect = number(doc, "intrinsic.aspect_ratio")?;
    if aspect <= 0.0 {
        bail!("field `intrinsic.aspect_ratio`: {aspect} must be > 0");
    }
    let cx = width as f64 / 2.0 + number(doc, "intrinsic.cx_offset")? - 0.5;
    let cy = height as f64 / 2.0 + number(doc, "intrinsic.cy_offset")? - 0.5;
    FisheyeCamera::new(&coeffs, [cx, cy], aspect, [width, height]).context("fields `intrinsic.k1..k4`")
}

/// Read a WoodScape calibration file. Errors name the file and the field.
pub fn read_woodscape_json(path: &Path) -> Result<FisheyeCamera> {
    let doc = super::json_fields::read_json(path)?;
    camera_from_woodscape_json(&doc).with_context(|| format!("WoodScape calibration {}", path.display()))
}
