//! The camera models a calibration can name (`docs/conventions.md` §2): their parameters as the
//! calibration tools state them, validated, in this project's pixel and axis conventions.
//!
//! Every model is central and exact: projection is the model's own formula and unprojection its own
//! inverse (closed form, or a root solve to 1e-12), never a fit of one model to another.
//!
//! | model | parameters | projection of `(X, Y, Z)` |
//! |---|---|---|
//! | `radial_poly` | `k1…kn` (px), `cx cy`, aspect `a` | `ρ = Σ k_i θ^i`, `(cx + ρX/χ, cy + aρY/χ)` |
//! | `kannala_brandt` | `fx fy cx cy`, skew `s`, `k1…k4` | `θ_d = θ(1 + k1θ² + … + k4θ⁸)`, `x_d = θ_d X/χ`, `(fx(x_d + s·y_d) + cx, fy·y_d + cy)` |
//! | `ocam` | cam2world `a0…an`, world2cam, centre, affine | pixel `= A·m + c`, ray `∝ (m_x, m_y, −p(|m|))` |
//! | `double_sphere` | `fx fy cx cy ξ α` | `fx·X/(α d₂ + (1−α)(ξ d₁ + Z)) + cx`, … |
//! | `ucm` | `fx fy cx cy ξ` | `fx·X/(Z + ξ d) + cx`, … |
//! | `eucm` | `fx fy cx cy α β` | `fx·X/(α ρ + (1−α) Z) + cx`, `ρ = √(β(X²+Y²) + Z²)` |
//!
//! (`χ = √(X²+Y²)`, `θ = atan2(χ, Z)`, `d = |X|`.)

use anyhow::{bail, Result};

/// Largest magnitude accepted for a dimensionless distortion coefficient or a model parameter.
pub const MAX_PARAM: f64 = 1e7;

/// The parameters of a camera model, in this project's conventions: pixels with integer pixel centres
/// (`docs/conventions.md` §1), camera frame x right, y down, z forward, angles in radians.
///
/// Serialises untagged, as the fields of the project's camera file in their documented order
/// (`docs/formats.md` §1; the file adds `model` and `size`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum CameraModel {
    /// The radial polynomial of WoodScape and the paper (and the RobotCar fit):
    /// `ρ = k1 θ + k2 θ² + … + kn θⁿ` in pixels, pixel `(cx + ρ X/χ, cy + a ρ Y/χ)`.
    RadialPoly {
        /// `k1…kn` (1 ≤ n ≤ 9), pixels per radianⁱ.
        coefficients: Vec<f64>,
        /// `[cx, cy]`, pixels.
        principal_point: [f64; 2],
        /// `a`: vertical pixel scale relative to horizontal.
        aspect_ratio: f64,
    },
    /// Kannala–Brandt as OpenCV's `cv2.fisheye`, Kalibr's `equidistant` and Basalt's `kb4` write it:
    /// `θ_d = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸)`, `x_d = θ_d X/χ`, `y_d = θ_d Y/χ`,
    /// pixel `(fx(x_d + skew·y_d) + cx, fy y_d + cy)`. θ is measured from the axis, so rays beyond
    /// 90° project too, up to where `θ_d` stops increasing.
    KannalaBrandt {
        /// `[fx, fy]`, pixels.
        focal: [f64; 2],
        /// `[cx, cy]`, pixels.
        principal_point: [f64; 2],
        /// OpenCV's `alpha` (the skew relative to `fx`); 0 for Kalibr and Basalt.
        skew: f64,
        /// `[k1, k2, k3, k4]`.
        k: [f64; 4],
    },
    /// OCamCalib (Scaramuzza), in this project's axes. A pixel `q = [x, y]` has sensor coordinates
    /// `m = A⁻¹(q − centre)`; its ray is `(m_x, m_y, −p(|m|))` with `p(ρ) = a0 + a1 ρ + … + an ρⁿ`
    /// (`a0 < 0`: OCamCalib's z axis points backwards). OCamCalib's own files give the centre as
    /// (row, column) and the affine matrix `[[c, d], [e, 1]]` in (row, column) order; the readers
    /// swap both into `[x, y]` order (so `affine = [[1, e], [d, c]]`).
    OCam {
        /// `a0…an` of the direct polynomial (cam2world), sensor units (≈ pixels).
        cam2world: Vec<f64>,
        /// OCamCalib's inverse polynomial (world2cam) in `t = θ − π/2`: only a starting guess for the
        /// exact projection (empty when unknown, and then not written).
        #[serde(skip_serializing_if = "Vec::is_empty")]
        world2cam: Vec<f64>,
        /// `[cx, cy]` = (column, row) of the distortion centre, pixels.
        centre: [f64; 2],
        /// `A` in `[x, y]` order: `q − centre = A·m`.
        affine: [[f64; 2]; 2],
    },
    /// Double Sphere (Usenko, Demmel, Cremers 2018): `d₁ = |X|`, `d₂ = √(X² + Y² + (ξ d₁ + Z)²)`,
    /// pixel `(fx X / n + cx, fy Y / n + cy)` with `n = α d₂ + (1 − α)(ξ d₁ + Z)`.
    DoubleSphere {
        focal: [f64; 2],
        principal_point: [f64; 2],
        /// ξ ∈ [−1, 1].
        xi: f64,
        /// α ∈ [0, 1].
        alpha: f64,
    },
    /// The unified camera model (Geyer–Daniilidis, Mei; Kalibr's `omni` without distortion):
    /// pixel `(fx X/(Z + ξ d) + cx, fy Y/(Z + ξ d) + cy)`, `d = |X|`. Basalt's `ucm` writes it with
    /// `α = ξ/(1 + ξ)` and focal lengths `f/(1 + ξ)` ([`CameraModel::unified_from_alpha`]).
    Unified {
        focal: [f64; 2],
        principal_point: [f64; 2],
        /// ξ ≥ 0 (0 is a pinhole).
        xi: f64,
    },
    /// The extended unified camera model (Khomutenko et al. 2016): `ρ = √(β(X² + Y²) + Z²)`,
    /// pixel `(fx X/(α ρ + (1 − α) Z) + cx, …)`.
    ExtendedUnified {
        focal: [f64; 2],
        principal_point: [f64; 2],
        /// α ∈ [0, 1].
        alpha: f64,
        /// β > 0.
        beta: f64,
    },
}

/// The model names of the project's camera file (`docs/formats.md` §1), in [`CameraModel`]'s order.
pub const MODEL_NAMES: [&str; 6] = ["radial_poly", "kannala_brandt", "ocam", "double_sphere", "ucm", "eucm"];

impl CameraModel {
    /// The model's name in the project's camera file.
    pub fn name(&self) -> &'static str {
        match self {
            CameraModel::RadialPoly { .. } => MODEL_NAMES[0],
            CameraModel::KannalaBrandt { .. } => MODEL_NAMES[1],
            CameraModel::OCam { .. } => MODEL_NAMES[2],
            CameraModel::DoubleSphere { .. } => MODEL_NAMES[3],
            CameraModel::Unified { .. } => MODEL_NAMES[4],
            CameraModel::ExtendedUnified { .. } => MODEL_NAMES[5],
        }
    }

    /// A human name for messages and `camera-info`.
    pub fn title(&self) -> &'static str {
        match self {
            CameraModel::RadialPoly { .. } => "radial polynomial (WoodScape)",
            CameraModel::KannalaBrandt { .. } => "Kannala–Brandt (OpenCV fisheye)",
            CameraModel::OCam { .. } => "OCamCalib (Scaramuzza)",
            CameraModel::DoubleSphere { .. } => "Double Sphere",
            CameraModel::Unified { .. } => "unified (UCM)",
            CameraModel::ExtendedUnified { .. } => "extended unified (EUCM)",
        }
    }

    /// The principal point (OCam: the distortion centre), `[cx, cy]` in pixels.
    pub fn principal_point(&self) -> [f64; 2] {
        match self {
            CameraModel::RadialPoly { principal_point, .. }
            | CameraModel::KannalaBrandt { principal_point, .. }
            | CameraModel::DoubleSphere { principal_point, .. }
            | CameraModel::Unified { principal_point, .. }
            | CameraModel::ExtendedUnified { principal_point, .. } => *principal_point,
            CameraModel::OCam { centre, .. } => *centre,
        }
    }

    /// The model's parameters as named numbers, in a fixed order (for printing and fingerprints).
    pub fn parameters(&self) -> Vec<(String, f64)> {
        let named = |names: &[&str], values: &[f64]| -> Vec<(String, f64)> {
            names.iter().zip(values).map(|(n, v)| (n.to_string(), *v)).collect()
        };
        match self {
            CameraModel::RadialPoly { coefficients, principal_point: [cx, cy], aspect_ratio } => {
                let mut v: Vec<(String, f64)> =
                    coefficients.iter().enumerate().map(|(i, k)| (format!("k{}", i + 1), *k)).collect();
                v.extend(named(&["cx", "cy", "aspect_ratio"], &[*cx, *cy, *aspect_ratio]));
                v
            }
            CameraModel::KannalaBrandt { focal: [fx, fy], principal_point: [cx, cy], skew, k } => named(
                &["fx", "fy", "cx", "cy", "skew", "k1", "k2", "k3", "k4"],
                &[*fx, *fy, *cx, *cy, *skew, k[0], k[1], k[2], k[3]],
            ),
            CameraModel::OCam { cam2world, world2cam, centre: [cx, cy], affine } => {
                let mut v: Vec<(String, f64)> =
                    cam2world.iter().enumerate().map(|(i, a)| (format!("a{i}"), *a)).collect();
                v.extend(named(
                    &["cx", "cy", "A00", "A01", "A10", "A11"],
                    &[*cx, *cy, affine[0][0], affine[0][1], affine[1][0], affine[1][1]],
                ));
                v.extend(world2cam.iter().enumerate().map(|(i, b)| (format!("inv{i}"), *b)));
                v
            }
            CameraModel::DoubleSphere { focal: [fx, fy], principal_point: [cx, cy], xi, alpha } => {
                named(&["fx", "fy", "cx", "cy", "xi", "alpha"], &[*fx, *fy, *cx, *cy, *xi, *alpha])
            }
            CameraModel::Unified { focal: [fx, fy], principal_point: [cx, cy], xi } => {
                named(&["fx", "fy", "cx", "cy", "xi"], &[*fx, *fy, *cx, *cy, *xi])
            }
            CameraModel::ExtendedUnified { focal: [fx, fy], principal_point: [cx, cy], alpha, beta } => {
                named(&["fx", "fy", "cx", "cy", "alpha", "beta"], &[*fx, *fy, *cx, *cy, *alpha, *beta])
            }
        }
    }

    /// OCamCalib's file parameters (`calib_results.txt`, MATLAB's `ocam_model`): the direct and
    /// inverse polynomials, the centre as (row, column) and the affine `c, d, e`.
    pub fn ocam_from_file(
        cam2world: Vec<f64>,
        world2cam: Vec<f64>,
        centre_row_col: [f64; 2],
        cde: [f64; 3],
    ) -> Self {
        let [c, d, e] = cde;
        CameraModel::OCam {
            cam2world,
            world2cam,
            centre: [centre_row_col[1], centre_row_col[0]],
            affine: [[1.0, e], [d, c]],
        }
    }

    /// The inverse of [`CameraModel::ocam_from_file`] for an OCam model: `(cam2world, world2cam,
    /// centre (row, column), [c, d, e])`, the sensor units rescaled so that the affine matrix has
    /// OCamCalib's `1` (exact up to rounding). `None` for other models.
    #[allow(clippy::type_complexity)]
    pub fn ocam_file_parameters(&self) -> Option<(Vec<f64>, Vec<f64>, [f64; 2], [f64; 3])> {
        let CameraModel::OCam { cam2world, world2cam, centre, affine } = self else { return None };
        // q − c = A m = (A/k)(k m): sensor units m' = k m, with p'(ρ') = k·p(ρ'/k).
        let k = affine[0][0];
        let a = |i: usize, j: usize| affine[i][j] / k;
        let pol = cam2world.iter().enumerate().map(|(i, ai)| ai * k.powi(1 - i as i32)).collect();
        let inv = world2cam.iter().map(|b| b * k).collect();
        Some((pol, inv, [centre[1], centre[0]], [a(1, 1), a(1, 0), a(0, 1)]))
    }

    /// The unified model from Basalt's `α` form: `ξ = α/(1 − α)`, `f = f_α/(1 − α)`.
    pub fn unified_from_alpha(focal: [f64; 2], principal_point: [f64; 2], alpha: f64) -> Result<Self> {
        if !(alpha.is_finite() && (0.0..1.0).contains(&alpha)) {
            bail!("field `alpha`: {alpha} must be in [0, 1) for the unified model");
        }
        let s = 1.0 - alpha;
        Ok(CameraModel::Unified { focal: focal.map(|f| f / s), principal_point, xi: alpha / s })
    }

    /// A unified model's Basalt form `(f_α, α)`: `α = ξ/(1 + ξ)`, `f_α = f/(1 + ξ)`.
    pub fn unified_alpha(&self) -> Option<([f64; 2], f64)> {
        let CameraModel::Unified { focal, xi, .. } = self else { return None };
        Some((focal.map(|f| f / (1.0 + xi)), xi / (1.0 + xi)))
    }

    /// Check every parameter's range; errors name the parameter.
    pub(crate) fn validate(&self) -> Result<()> {
        for (name, v) in self.parameters() {
            if !v.is_finite() {
                bail!("parameter `{name}` = {v} is not finite");
            }
            if v.abs() > MAX_PARAM {
                bail!("parameter `{name}` = {v:e} is beyond ±{MAX_PARAM:e}: no camera has it");
            }
        }
        let positive_focal = |focal: &[f64; 2]| -> Result<()> {
            if !(focal[0] > 0.0 && focal[1] > 0.0) {
                bail!("focal lengths `fx`, `fy` = {focal:?} must be > 0");
            }
            if focal[1] / focal[0] > 1e3 || focal[0] / focal[1] > 1e3 {
                bail!("focal lengths `fx`, `fy` = {focal:?} differ by more than 1000×: not a camera");
            }
            Ok(())
        };
        match self {
            CameraModel::RadialPoly { aspect_ratio, .. } => {
                if !(*aspect_ratio > 0.0) {
                    bail!("parameter `aspect_ratio` = {aspect_ratio} must be > 0");
                }
                if !(1e-3..=1e3).contains(aspect_ratio) {
                    bail!("parameter `aspect_ratio` = {aspect_ratio} is outside [0.001, 1000]: not a camera");
                }
            }
            CameraModel::KannalaBrandt { focal, .. } => positive_focal(focal)?,
            CameraModel::OCam { cam2world, world2cam, affine, .. } => {
                if cam2world.is_empty() || cam2world.len() > 16 {
                    bail!("cam2world polynomial needs 1..=16 coefficients, found {}", cam2world.len());
                }
                if world2cam.len() > 32 {
                    bail!("world2cam polynomial has {} coefficients, more than 32", world2cam.len());
                }
                if !(cam2world[0] < 0.0) {
                    bail!(
                        "cam2world coefficient a0 = {} must be negative (OCamCalib's z axis points away from the scene)",
                        cam2world[0]
                    );
                }
                let det = affine[0][0] * affine[1][1] - affine[0][1] * affine[1][0];
                if !(det.abs() > 1e-9) {
                    bail!("affine matrix {affine:?} is singular (determinant {det:e})");
                }
            }
            CameraModel::DoubleSphere { focal, xi, alpha, .. } => {
                positive_focal(focal)?;
                if !(-1.0..=1.0).contains(xi) {
                    bail!("parameter `xi` = {xi} must be in [−1, 1] for the Double Sphere model");
                }
                if !(0.0..=1.0).contains(alpha) {
                    bail!("parameter `alpha` = {alpha} must be in [0, 1] for the Double Sphere model");
                }
            }
            CameraModel::Unified { focal, xi, .. } => {
                positive_focal(focal)?;
                if !(*xi >= 0.0) {
                    bail!("parameter `xi` = {xi} must be ≥ 0 for the unified model");
                }
            }
            CameraModel::ExtendedUnified { focal, alpha, beta, .. } => {
                positive_focal(focal)?;
                if !(0.0..=1.0).contains(alpha) {
                    bail!("parameter `alpha` = {alpha} must be in [0, 1] for the extended unified model");
                }
                if !(*beta > 0.0) {
                    bail!("parameter `beta` = {beta} must be > 0 for the extended unified model");
                }
            }
        }
        Ok(())
    }

    /// The model for the image resized by `[sx, sy]` (`x' = (x + 0.5)·sx − 0.5`).
    pub(crate) fn resized(&self, [sx, sy]: [f64; 2]) -> CameraModel {
        let pp = |[cx, cy]: [f64; 2]| [(cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5];
        let f = |[fx, fy]: [f64; 2]| [fx * sx, fy * sy];
        let mut m = self.clone();
        match &mut m {
            CameraModel::RadialPoly { coefficients, principal_point, aspect_ratio } => {
                coefficients.iter_mut().for_each(|k| *k *= sx);
                *principal_point = pp(*principal_point);
                *aspect_ratio = *aspect_ratio * sy / sx;
            }
            CameraModel::KannalaBrandt { focal, principal_point, .. }
            | CameraModel::DoubleSphere { focal, principal_point, .. }
            | CameraModel::Unified { focal, principal_point, .. }
            | CameraModel::ExtendedUnified { focal, principal_point, .. } => {
                *focal = f(*focal);
                *principal_point = pp(*principal_point);
            }
            CameraModel::OCam { centre, affine, .. } => {
                *centre = pp(*centre);
                affine[0] = affine[0].map(|v| v * sx);
                affine[1] = affine[1].map(|v| v * sy);
            }
        }
        m
    }

    /// The model with its principal point moved by `delta` pixels (a crop or a padding).
    pub(crate) fn shifted(&self, delta: [f64; 2]) -> CameraModel {
        let mut m = self.clone();
        let p = match &mut m {
            CameraModel::RadialPoly { principal_point, .. }
            | CameraModel::KannalaBrandt { principal_point, .. }
            | CameraModel::DoubleSphere { principal_point, .. }
            | CameraModel::Unified { principal_point, .. }
            | CameraModel::ExtendedUnified { principal_point, .. } => principal_point,
            CameraModel::OCam { centre, .. } => centre,
        };
        *p = [p[0] + delta[0], p[1] + delta[1]];
        m
    }
}
