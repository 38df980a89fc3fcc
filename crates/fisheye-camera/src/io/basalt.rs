//! Basalt calibration JSON (`docs/formats.md` §1): `value0.intrinsics[i]` =
//! `{"camera_type", "intrinsics": {…}}` and `value0.resolution[i]` = `[w, h]`.
//!
//! | `camera_type` | `intrinsics` | model |
//! |---|---|---|
//! | `kb4` | `fx fy cx cy k1 k2 k3 k4` | `kannala_brandt` |
//! | `ds` | `fx fy cx cy xi alpha` | `double_sphere` |
//! | `eucm` | `fx fy cx cy alpha beta` | `eucm` |
//! | `ucm` | `fx fy cx cy alpha` (Basalt's α form: `ξ = α/(1−α)`, `f = f_α/(1−α)`) | `ucm` |
//!
//! `pinhole` (and any other type) is refused.

use super::tree::At;
use super::Selector;
use crate::model::CameraModel;
use crate::{Camera, FisheyeCamera};
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;

pub(crate) fn detect(doc: &At) -> bool {
    doc.node.has("value0")
}

pub(crate) fn camera_from_tree(doc: &At, selector: Option<&Selector>) -> Result<FisheyeCamera> {
    let v0 = doc.get("value0")?;
    let cams = v0.get("intrinsics")?.items()?;
    if cams.is_empty() {
        bail!("field `value0.intrinsics`: no camera");
    }
    let names: Vec<String> = (0..cams.len()).map(|i| format!("cam{i}")).collect();
    let i = super::pick(&names, selector, false)?;
    let cam = &cams[i];
    let type_field = cam.get("camera_type")?;
    let camera_type = type_field.str()?;
    let p = cam.get("intrinsics")?;
    let n = |k: &str| p.get(k)?.number();
    let focal = [n("fx")?, n("fy")?];
    let pp = [n("cx")?, n("cy")?];
    let model = match camera_type {
        "kb4" => CameraModel::KannalaBrandt {
            focal,
            principal_point: pp,
            skew: 0.0,
            k: [n("k1")?, n("k2")?, n("k3")?, n("k4")?],
        },
        "ds" => CameraModel::DoubleSphere { focal, principal_point: pp, xi: n("xi")?, alpha: n("alpha")? },
        "eucm" => {
            CameraModel::ExtendedUnified { focal, principal_point: pp, alpha: n("alpha")?, beta: n("beta")? }
        }
        "ucm" => CameraModel::unified_from_alpha(focal, pp, n("alpha")?)
            .with_context(|| format!("field `{}`", p.path()))?,
        "pinhole" => bail!("{}: a pinhole camera is not a fisheye camera", type_field.name()),
        other => bail!(
            "{}: camera type `{other}` is not supported (expected kb4, ds, eucm or ucm)",
            type_field.name()
        ),
    };
    let res = v0.get("resolution")?.index(i).map_err(|e| anyhow!("{e}: camera {i} has no resolution"))?;
    let size = res.size()?;
    FisheyeCamera::from_model(model, size).with_context(|| format!("field `{}`", p.path()))
}

/// `(camera_type, [(name, value)])` in Basalt's order.
pub(crate) fn form(model: &CameraModel) -> Result<(&'static str, Vec<(&'static str, f64)>)> {
    let base = |[fx, fy]: [f64; 2], [cx, cy]: [f64; 2]| vec![("fx", fx), ("fy", fy), ("cx", cx), ("cy", cy)];
    Ok(match model {
        CameraModel::DoubleSphere { focal, principal_point, xi, alpha } => {
            let mut v = base(*focal, *principal_point);
            v.extend([("xi", *xi), ("alpha", *alpha)]);
            ("ds", v)
        }
        CameraModel::ExtendedUnified { focal, principal_point, alpha, beta } => {
            let mut v = base(*focal, *principal_point);
            v.extend([("alpha", *alpha), ("beta", *beta)]);
            ("eucm", v)
        }
        CameraModel::Unified { principal_point, .. } => {
            let (focal, alpha) = model.unified_alpha().expect("a unified model");
            let mut v = base(focal, *principal_point);
            v.push(("alpha", alpha));
            ("ucm", v)
        }
        CameraModel::OCam { .. } => bail!("an OCamCalib camera has no Basalt form"),
        _ => {
            let (focal, pp, k) = super::convert::kannala_brandt_no_skew(model, "Basalt")
                .map_err(|e| anyhow!("{e}: no Basalt form"))?;
            let mut v = base(focal, pp);
            v.extend([("k1", k[0]), ("k2", k[1]), ("k3", k[2]), ("k4", k[3])]);
            ("kb4", v)
        }
    })
}

#[derive(Serialize)]
struct Pose {
    px: f64,
    py: f64,
    pz: f64,
    qx: f64,
    qy: f64,
    qz: f64,
    qw: f64,
}

#[derive(Serialize)]
struct Intrinsics {
    camera_type: &'static str,
    intrinsics: Ordered,
}

/// Named numbers serialised as an object in their own order (serde_json's map would sort them).
struct Ordered(Vec<(&'static str, f64)>);

impl Serialize for Ordered {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// Basalt's calibration fields, all of which its loader requires.
#[derive(Serialize)]
struct Calibration {
    #[serde(rename = "T_imu_cam")]
    t_imu_cam: [Pose; 1],
    intrinsics: [Intrinsics; 1],
    resolution: [[u32; 2]; 1],
    calib_accel_bias: [f64; 9],
    calib_gyro_bias: [f64; 12],
    imu_update_rate: f64,
    accel_noise_std: [f64; 3],
    gyro_noise_std: [f64; 3],
    accel_bias_std: [f64; 3],
    gyro_bias_std: [f64; 3],
    cam_time_offset_ns: i64,
    vignette: [f64; 0],
}

#[derive(Serialize)]
struct File {
    value0: Calibration,
}

/// A calibration of one camera. The fields that are not the camera's (its pose in the IMU frame,
/// the IMU's biases and noise) are placeholders: identity pose, zeros, a 200 Hz rate.
pub(crate) fn text(cam: &FisheyeCamera) -> Result<String> {
    let (camera_type, params) = form(cam.model())?;
    let file = File {
        value0: Calibration {
            t_imu_cam: [Pose { px: 0.0, py: 0.0, pz: 0.0, qx: 0.0, qy: 0.0, qz: 0.0, qw: 1.0 }],
            intrinsics: [Intrinsics { camera_type, intrinsics: Ordered(params) }],
            resolution: [cam.size()],
            calib_accel_bias: [0.0; 9],
            calib_gyro_bias: [0.0; 12],
            imu_update_rate: 200.0,
            accel_noise_std: [0.0; 3],
            gyro_noise_std: [0.0; 3],
            accel_bias_std: [0.0; 3],
            gyro_bias_std: [0.0; 3],
            cam_time_offset_ns: 0,
            vignette: [],
        },
    };
    let mut text = serde_json::to_string_pretty(&file)?;
    text.push('\n');
    Ok(text)
}
