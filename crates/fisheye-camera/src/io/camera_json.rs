//! The project's own camera file (`docs/formats.md` §1):
//! `{"model": "radial_poly", "coefficients": [k1, …, kn], "principal_point": [cx, cy],
//! "aspect_ratio": a, "size": [width, height]}` — pixels and radians, `docs/conventions.md` §1 conventions.
//! Extra fields may follow; the reader ignores them.

use super::json_fields::{dimension_value, field, number, numbers};
use crate::poly::MAX_COEFFS;
use crate::FisheyeCamera;
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;
use serde_json::{Map, Value};
use std::path::Path;

/// The value of the `model` field.
pub const MODEL_NAME: &str = "radial_poly";

#[derive(Serialize)]
struct CameraFile<'a> {
    model: &'static str,
    coefficients: &'a [f64],
    principal_point: [f64; 2],
    aspect_ratio: f64,
    size: [u32; 2],
    #[serde(flatten)]
    extra: &'a Map<String, Value>,
}

/// The fields to serialise; `extra` must not reuse the five names of the format.
fn camera_file<'a>(cam: &'a FisheyeCamera, extra: &'a Map<String, Value>) -> Result<CameraFile<'a>> {
    const RESERVED: [&str; 5] = ["model", "coefficients", "principal_point", "aspect_ratio", "size"];
    if let Some(k) = extra.keys().find(|k| RESERVED.contains(&k.as_str())) {
        bail!("extra camera-file field `{k}` would overwrite a field of the format");
    }
    Ok(CameraFile {
        model: MODEL_NAME,
        coefficients: cam.coeffs(),
        principal_point: cam.principal_point(),
        aspect_ratio: cam.aspect_ratio(),
        size: crate::Camera::size(cam),
        extra,
    })
}

/// The camera as a `docs/formats.md` §1 JSON object, followed by `extra` fields (which must not reuse the five
/// names of the format).
pub fn camera_to_json(cam: &FisheyeCamera, extra: &Map<String, Value>) -> Result<Value> {
    Ok(serde_json::to_value(camera_file(cam, extra)?)?)
}

/// Parse a `docs/formats.md` §1 camera object. Errors name the field.
pub fn camera_from_json(doc: &Value) -> Result<FisheyeCamera> {
    let model = field(doc, "model")?;
    if model.as_str() != Some(MODEL_NAME) {
        bail!("field `model`: expected \"{MODEL_NAME}\", found {model}");
    }
    let coeffs = numbers(doc, "coefficients", 1..=MAX_COEFFS)?;
    let pp = numbers(doc, "principal_point", 2..=2)?;
    let aspect = number(doc, "aspect_ratio")?;
    let size = field(doc, "size")?
        .as_array()
        .filter(|a| a.len() == 2)
        .ok_or_else(|| anyhow!("field `size`: expected [width, height]"))?;
    let size = [dimension_value(&size[0], "size[0]")?, dimension_value(&size[1], "size[1]")?];
    if aspect <= 0.0 {
        bail!("field `aspect_ratio`: {aspect} must be > 0");
    }
    FisheyeCamera::new(&coeffs, [pp[0], pp[1]], aspect, size).context("field `coefficients`")
}

/// Write the camera file atomically (pretty-printed JSON, trailing newline).
pub fn write_camera_json(path: &Path, cam: &FisheyeCamera, extra: &Map<String, Value>) -> Result<()> {
    // Serialised from the struct, so the format's fields come first, in the documented order (`docs/formats.md` §1).
    let mut text = serde_json::to_string_pretty(&camera_file(cam, extra)?)?;
    text.push('\n');
    atomic_file::write_bytes(path, text.as_bytes())
}

/// Read a `docs/formats.md` §1 camera file. Errors name the file and the field.
pub fn read_camera_json(path: &Path) -> Result<FisheyeCamera> {
    let doc = super::json_fields::read_json(path)?;
    camera_from_json(&doc).with_context(|| format!("camera file {}", path.display()))
}
