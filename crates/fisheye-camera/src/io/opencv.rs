//! OpenCV FileStorage calibrations of the `cv::fisheye` (Kannala–Brandt) model, in YAML
//! (`%YAML:1.0`, `!!opencv-matrix`) or JSON (`"type_id": "opencv-matrix"`) — one reader for both
//! syntaxes, over the document tree (`docs/formats.md` §1).
//!
//! - `camera_matrix` (or `K`): `[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`; skew = `s/fx` (OpenCV's alpha).
//! - `dist_coeffs` (or `distortion_coefficients`, `D`): `k1 k2 k3 k4`. Five, eight, twelve or fourteen
//!   values are the pinhole radial-tangential model of `cv::calibrateCamera`, which is refused.
//! - Image size: `resolution` `[w, h]`, or `image_width` + `image_height`, or `width` + `height`.

use super::tree::{yaml_number, At};
use crate::model::CameraModel;
use crate::{Camera, FisheyeCamera};
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;

const MATRIX_KEYS: [&str; 2] = ["camera_matrix", "K"];
const DIST_KEYS: [&str; 3] = ["dist_coeffs", "distortion_coefficients", "D"];

/// True when the document has a field of an OpenCV calibration (its camera matrix or distortion).
pub(crate) fn detect(doc: &At) -> bool {
    MATRIX_KEYS.iter().chain(&DIST_KEYS).any(|k| doc.node.has(k))
}

pub(crate) fn camera_from_tree(doc: &At) -> Result<FisheyeCamera> {
    let km = doc.first_of(&MATRIX_KEYS)?;
    let (rows, cols, k) = km.matrix()?;
    if rows * cols != 9 {
        bail!("{}: expected a 3×3 camera matrix, found {rows}×{cols}", km.name());
    }
    let (fx, s, cx, fy, cy) = (k[0], k[1], k[2], k[4], k[5]);
    if fx == 0.0 || fy == 0.0 {
        bail!("{}: singular camera matrix: fx = K[0][0] = {fx}, fy = K[1][1] = {fy}", km.name());
    }
    if k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        bail!(
            "{}: expected a camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]], found bottom rows {:?}",
            km.name(),
            &k[3..]
        );
    }
    if let Some(dm) = doc.opt("distortion_model")? {
        let name = dm.str()?;
        match name.to_ascii_lowercase().as_str() {
            "equidistant" | "fisheye" | "kannala_brandt" | "kb4" => {}
            "plumb_bob" | "rational_polynomial" | "radtan" | "radial-tangential" => bail!(
                "{}: `{name}` is the pinhole radial-tangential model, not a fisheye model this project supports",
                dm.name()
            ),
            _ => bail!("{}: unknown distortion model `{name}` (expected `equidistant`)", dm.name()),
        }
    }
    let dm = doc.first_of(&DIST_KEYS)?;
    let (r, c, d) = dm.matrix()?;
    if r != 1 && c != 1 {
        bail!("{}: expected a row or a column of coefficients, found a {r}×{c} matrix", dm.name());
    }
    let k = match d.len() {
        4 => [d[0], d[1], d[2], d[3]],
        n @ (5 | 8 | 12 | 14) => bail!(
            "{}: {n} coefficients are OpenCV's pinhole radial-tangential model (`cv::calibrateCamera`), \
             not a fisheye model this project supports; a `cv::fisheye` calibration has 4 (k1, k2, k3, k4)",
            dm.name()
        ),
        n => bail!("{}: expected 4 coefficients k1, k2, k3, k4 (`cv::fisheye`), found {n}", dm.name()),
    };
    let size = image_size(doc)?;
    let model = CameraModel::KannalaBrandt { focal: [fx, fy], principal_point: [cx, cy], skew: s / fx, k };
    FisheyeCamera::from_model(model, size).with_context(|| format!("fields `{}`, `{}`", km.path(), dm.path()))
}

/// The image size from `resolution`, `image_width`/`image_height` or `width`/`height`.
fn image_size(doc: &At) -> Result<[u32; 2]> {
    if let Some(r) = doc.opt("resolution")? {
        let (_, _, v) = r.matrix()?;
        if v.len() != 2 {
            bail!("{}: expected [width, height], found {} values", r.name(), v.len());
        }
        let dim = |x: f64| -> Result<u32> {
            if !(x >= 1.0 && x <= u32::MAX as f64 && x.fract() == 0.0) {
                bail!("{}: {x} is not a positive whole number of pixels", r.name());
            }
            Ok(x as u32)
        };
        return Ok([dim(v[0])?, dim(v[1])?]);
    }
    for (w, h) in [("image_width", "image_height"), ("width", "height")] {
        if doc.node.has(w) || doc.node.has(h) {
            return Ok([doc.get(w)?.dimension()?, doc.get(h)?.dimension()?]);
        }
    }
    Err(anyhow!(
        "missing image size: none of the fields `resolution` ([width, height]), `image_width` and \
         `image_height`, or `width` and `height` is present"
    ))
}

/// `(K row-major, [k1..k4])` of a camera OpenCV's fisheye model holds.
pub(crate) fn form(model: &CameraModel) -> Result<([f64; 9], [f64; 4])> {
    let ([fx, fy], [cx, cy], skew, k) = super::convert::kannala_brandt_form(model)
        .map_err(|e| anyhow!("{e}, so it has no OpenCV fisheye form"))?;
    Ok(([fx, skew * fx, cx, 0.0, fy, cy, 0.0, 0.0, 1.0], k))
}

/// FileStorage YAML, as OpenCV writes it.
pub(crate) fn yaml_text(cam: &FisheyeCamera) -> Result<String> {
    let (k, d) = form(cam.model())?;
    let [w, h] = cam.size();
    let matrix = |name: &str, rows: usize, cols: usize, data: &[f64]| {
        let data: Vec<String> = data.iter().map(|v| yaml_number(*v)).collect();
        format!(
            "{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {} ]\n",
            data.join(", ")
        )
    };
    Ok(format!(
        "%YAML:1.0\n---\n{}{}image_width: {w}\nimage_height: {h}\n",
        matrix("camera_matrix", 3, 3, &k),
        matrix("dist_coeffs", 4, 1, &d)
    ))
}

#[derive(Serialize)]
struct JsonMatrix<'a> {
    type_id: &'static str,
    rows: usize,
    cols: usize,
    dt: &'static str,
    data: &'a [f64],
}

#[derive(Serialize)]
struct JsonFile<'a> {
    camera_matrix: JsonMatrix<'a>,
    dist_coeffs: JsonMatrix<'a>,
    image_width: u32,
    image_height: u32,
}

/// FileStorage JSON.
pub(crate) fn json_text(cam: &FisheyeCamera) -> Result<String> {
    let (k, d) = form(cam.model())?;
    let [w, h] = cam.size();
    let m = |rows, cols, data| JsonMatrix { type_id: "opencv-matrix", rows, cols, dt: "d", data };
    let file =
        JsonFile { camera_matrix: m(3, 3, &k), dist_coeffs: m(4, 1, &d), image_width: w, image_height: h };
    let mut text = serde_json::to_string_pretty(&file)?;
    text.push('\n');
    Ok(text)
}
