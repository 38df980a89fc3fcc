//! The project's own camera file (`docs/formats.md` §1): `{"model": NAME, <the model's fields>,
//! "size": [width, height]}` — pixels and radians, `docs/conventions.md` §1 conventions.
//!
//! | `model` | fields (in this order) |
//! |---|---|
//! | `radial_poly` | `coefficients` `[k1, …, kn]`, `principal_point` `[cx, cy]`, `aspect_ratio` |
//! | `kannala_brandt` | `focal` `[fx, fy]`, `principal_point`, `skew` (optional, 0), `k` `[k1, k2, k3, k4]` |
//! | `ocam` | `cam2world` `[a0, …]`, `world2cam` (optional, `[]`), `centre` `[x, y]`, `affine` `[[A00, A01], [A10, A11]]` |
//! | `double_sphere` | `focal`, `principal_point`, `xi`, `alpha` |
//! | `ucm` | `focal`, `principal_point`, `xi` |
//! | `eucm` | `focal`, `principal_point`, `alpha`, `beta` |
//!
//! Extra fields may follow `size`; the reader ignores them.

use super::tree::{self, At, Node};
use crate::model::{CameraModel, MODEL_NAMES};
use crate::poly::MAX_COEFFS;
use crate::{CameraPart, FisheyeCamera};
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;
use serde_json::{Map, Value};
use std::path::Path;

/// The value of the `model` field of a radial-polynomial camera.
pub const MODEL_NAME: &str = "radial_poly";

#[derive(Serialize)]
struct CameraFile<'a> {
    model: &'static str,
    /// The model's fields, in the documented order (`CameraModel` serialises untagged).
    #[serde(flatten)]
    fields: &'a CameraModel,
    size: [u32; 2],
    #[serde(flatten)]
    extra: &'a Map<String, Value>,
}

/// The names a model's file uses (besides `model` and `size`), which extra fields must not reuse.
fn field_names(model: &CameraModel) -> &'static [&'static str] {
    match model {
        CameraModel::RadialPoly { .. } => &["coefficients", "principal_point", "aspect_ratio"],
        CameraModel::KannalaBrandt { .. } => &["focal", "principal_point", "skew", "k"],
        CameraModel::OCam { .. } => &["cam2world", "world2cam", "centre", "affine"],
        CameraModel::DoubleSphere { .. } => &["focal", "principal_point", "xi", "alpha"],
        CameraModel::Unified { .. } => &["focal", "principal_point", "xi"],
        CameraModel::ExtendedUnified { .. } => &["focal", "principal_point", "alpha", "beta"],
    }
}

/// The fields to serialise; `extra` must not reuse the names of the format.
fn camera_file<'a>(cam: &'a FisheyeCamera, extra: &'a Map<String, Value>) -> Result<CameraFile<'a>> {
    let model = cam.model();
    if let Some(k) = extra
        .keys()
        .find(|k| k.as_str() == "model" || k.as_str() == "size" || field_names(model).contains(&k.as_str()))
    {
        bail!("extra camera-file field `{k}` would overwrite a field of the format");
    }
    Ok(CameraFile { model: model.name(), fields: model, size: crate::Camera::size(cam), extra })
}

/// The camera as a `docs/formats.md` §1 JSON object, followed by `extra` fields (which must not reuse
/// the names of the format).
pub fn camera_to_json(cam: &FisheyeCamera, extra: &Map<String, Value>) -> Result<Value> {
    Ok(serde_json::to_value(camera_file(cam, extra)?)?)
}

/// Parse a `docs/formats.md` §1 camera object. Errors name the field.
pub fn camera_from_json(doc: &Value) -> Result<FisheyeCamera> {
    camera_from_tree(&At::root(&Node::from_json_value(doc)))
}

/// Parse a `docs/formats.md` §1 camera from the document tree. Errors name the field.
pub(crate) fn camera_from_tree(doc: &At) -> Result<FisheyeCamera> {
    let model_field = doc.get("model")?;
    let name = model_field.str().map_err(|_| {
        anyhow!(
            "field `model`: expected one of {}, found {}",
            MODEL_NAMES.join(", "),
            model_field.node.describe()
        )
    })?;
    let size = doc.get("size")?.size()?;
    let pair = |k: &str| doc.get(k)?.array::<2>();
    let num = |k: &str| doc.get(k)?.number();
    let model = match name {
        "radial_poly" => {
            let coefficients = doc.get("coefficients")?.numbers(1..=MAX_COEFFS)?;
            let principal_point = pair("principal_point")?;
            let aspect_ratio = num("aspect_ratio")?;
            if aspect_ratio <= 0.0 {
                bail!("field `aspect_ratio`: {aspect_ratio} must be > 0");
            }
            return FisheyeCamera::new(&coefficients, principal_point, aspect_ratio, size).map_err(|e| {
                super::blame(e, "fields of model `radial_poly`", |part| {
                    Some(format!("field `{}`", field(part, "principal_point")))
                })
            });
        }
        "kannala_brandt" => CameraModel::KannalaBrandt {
            focal: pair("focal")?,
            principal_point: pair("principal_point")?,
            skew: doc.opt("skew")?.map(|a| a.number()).transpose()?.unwrap_or(0.0),
            k: doc.get("k")?.array::<4>()?,
        },
        "ocam" => {
            let affine = doc.get("affine")?;
            let rows = affine.items()?;
            if rows.len() != 2 {
                bail!("field `affine`: expected [[A00, A01], [A10, A11]], found {} rows", rows.len());
            }
            CameraModel::OCam {
                cam2world: doc.get("cam2world")?.numbers(1..=16)?,
                world2cam: doc.opt("world2cam")?.map(|a| a.numbers(0..=32)).transpose()?.unwrap_or_default(),
                centre: pair("centre")?,
                affine: [rows[0].array::<2>()?, rows[1].array::<2>()?],
            }
        }
        "double_sphere" => CameraModel::DoubleSphere {
            focal: pair("focal")?,
            principal_point: pair("principal_point")?,
            xi: num("xi")?,
            alpha: num("alpha")?,
        },
        "ucm" => CameraModel::Unified {
            focal: pair("focal")?,
            principal_point: pair("principal_point")?,
            xi: num("xi")?,
        },
        "eucm" => CameraModel::ExtendedUnified {
            focal: pair("focal")?,
            principal_point: pair("principal_point")?,
            alpha: num("alpha")?,
            beta: num("beta")?,
        },
        other => bail!("field `model`: expected one of {}, found \"{other}\"", MODEL_NAMES.join(", ")),
    };
    let centre = if name == "ocam" { "centre" } else { "principal_point" };
    FisheyeCamera::from_model(model, size).map_err(|e| {
        super::blame(e, &format!("fields of model `{name}`"), |part| {
            matches!(part, CameraPart::PrincipalPoint | CameraPart::Size)
                .then(|| format!("field `{}`", field(part, centre)))
        })
    })
}

/// The field of the project's file that holds `part` (`centre`: the principal point's name).
fn field(part: CameraPart, centre: &str) -> &str {
    match part {
        CameraPart::Coefficients => "coefficients",
        CameraPart::PrincipalPoint => centre,
        CameraPart::AspectRatio => "aspect_ratio",
        CameraPart::Size => "size",
    }
}

/// The file's text: pretty-printed JSON with a trailing newline.
pub(crate) fn camera_json_text(cam: &FisheyeCamera, extra: &Map<String, Value>) -> Result<String> {
    // Serialised from the struct, so the format's fields come first, in the documented order (`docs/formats.md` §1).
    let mut text = serde_json::to_string_pretty(&camera_file(cam, extra)?)?;
    text.push('\n');
    Ok(text)
}

/// Write the camera file atomically (pretty-printed JSON, trailing newline).
pub fn write_camera_json(path: &Path, cam: &FisheyeCamera, extra: &Map<String, Value>) -> Result<()> {
    let text = camera_json_text(cam, extra)?;
    atomic_file::write_bytes(path, text.as_bytes())
}

/// Read a `docs/formats.md` §1 camera file. Errors name the file and the field.
pub fn read_camera_json(path: &Path) -> Result<FisheyeCamera> {
    let ctx = || format!("camera file {}", path.display());
    let doc = tree::parse_json(&tree::read_text(path)?).with_context(ctx)?;
    camera_from_tree(&At::root(&doc)).with_context(ctx)
}
