//! The fisheye camera: one of the models of [`CameraModel`] with its image size
//! (`docs/conventions.md` §2), the one camera type every warp, bank, LUT, mask and benchmark uses.

use crate::model::CameraModel;
use crate::{Camera, RadialPoly};
use anyhow::{bail, Context, Result};
use std::f64::consts::PI;

/// A calibrated central camera of any supported model ([`CameraModel`]): projection and exact
/// unprojection, its valid range (`θ_max`), resize, crop and square framing.
///
/// The radial-polynomial model (`FisheyeCamera::new`): projection of `(X, Y, Z)`: `χ = √(X²+Y²)`,
/// `θ = atan2(χ, Z)`, `ρ = p(θ)`, `u = cx + ρ·X/χ`, `v = cy + a·ρ·Y/χ` (pixels; `(cx, cy)` when `χ = 0`).
#[derive(Clone, Debug)]
pub struct FisheyeCamera {
    model: CameraModel,
    /// Shared and immutable: a camera is cloned into every warp and stays small.
    kernel: std::sync::Arc<Kernel>,
    /// `[width, height]` in pixels.
    size: [u32; 2],
}

impl PartialEq for FisheyeCamera {
    /// The kernel is derived from the model.
    fn eq(&self, other: &Self) -> bool {
        self.model == other.model && self.size == other.size
    }
}

/// Largest image side (pixels) a camera may declare: beyond it, grids of rays run to gigabytes.
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// The part of a camera a validation error of [`FisheyeCamera::new`] or
/// [`FisheyeCamera::from_model`] is about, so that a file reader can name its own field for it
/// (`principal_point`, `intrinsic.cx_offset`, …) instead of one field for every error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraPart {
    /// The radial polynomial's coefficients.
    Coefficients,
    /// The principal point (OCam: the distortion centre).
    PrincipalPoint,
    AspectRatio,
    /// The image size.
    Size,
}

/// A validation error about one [`CameraPart`]; its text says what was found and what was expected.
#[derive(Debug)]
pub struct InvalidCamera {
    pub part: CameraPart,
    pub message: String,
}

impl std::fmt::Display for InvalidCamera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for InvalidCamera {}

fn invalid(part: CameraPart, message: String) -> anyhow::Error {
    InvalidCamera { part, message }.into()
}

/// A model compiled for evaluation: what projection and unprojection need, precomputed.
#[derive(Clone, Debug)]
enum Kernel {
    /// `radial_poly` (pixel-unit polynomial, `fy = a`, no skew) and `kannala_brandt` (the polynomial
    /// `θ + k1θ³ + … + k4θ⁹` in normalised units, then `fx, fy, skew`).
    Radial {
        poly: RadialPoly,
        pixel_poly: bool,
        f: [f64; 2],
        /// `1/fx` (1 for `radial_poly`, so its `x` stays exact).
        inv_fx: f64,
        c: [f64; 2],
        skew: f64,
    },
    OCam(OCamKernel),
    DoubleSphere {
        f: [f64; 2],
        c: [f64; 2],
        xi: f64,
        alpha: f64,
        cos_min: f64,
        r2_max: f64,
    },
    /// EUCM, and UCM as EUCM with `β = 1`, `α = ξ/(1+ξ)`, `f_α = f/(1+ξ)`.
    Eucm {
        f: [f64; 2],
        c: [f64; 2],
        alpha: f64,
        beta: f64,
        w: f64,
        cos_min: f64,
        r2_max: f64,
    },
}

#[derive(Clone, Debug)]
struct OCamKernel {
    /// `a0…an`.
    pol: Vec<f64>,
    /// `i·a_i`, the derivative's coefficients.
    dpol: Vec<f64>,
    inv: Vec<f64>,
    c: [f64; 2],
    a: [[f64; 2]; 2],
    a_inv: [[f64; 2]; 2],
    /// Sensor radius where `θ(ρ)` stops increasing (or the scan's end), and `θ` there.
    rho_max: f64,
    theta_max: f64,
}

impl FisheyeCamera {
    /// The radial-polynomial camera (`docs/conventions.md` §2). Errors on non-finite values, a
    /// non-positive aspect ratio or size, or a non-invertible polynomial, naming the field: a
    /// coefficient non-finite or beyond [`RadialPoly::MAX_COEFF`], a non-positive k1, a principal
    /// point more than an image size outside the image, a non-positive aspect ratio, or a side of 0
    /// or above [`MAX_IMAGE_SIDE`].
    /// Each error is an [`InvalidCamera`] naming the part it is about.
    pub fn new(coeffs: &[f64], principal_point: [f64; 2], aspect_ratio: f64, size: [u32; 2]) -> Result<Self> {
        let poly =
            RadialPoly::new(coeffs).map_err(|e| invalid(CameraPart::Coefficients, format!("{e:#}")))?;
        if !principal_point.iter().all(|v| v.is_finite()) {
            let m = format!("principal point {principal_point:?} is not finite; expected finite pixels");
            return Err(invalid(CameraPart::PrincipalPoint, m));
        }
        if !(aspect_ratio.is_finite() && aspect_ratio > 0.0) {
            let m = format!("aspect ratio {aspect_ratio} must be finite and > 0");
            return Err(invalid(CameraPart::AspectRatio, m));
        }
        if !(1e-3..=1e3).contains(&aspect_ratio) {
            let m = format!("aspect ratio {aspect_ratio} is outside [0.001, 1000]: not a camera");
            return Err(invalid(CameraPart::AspectRatio, m));
        }
        let model = CameraModel::RadialPoly { coefficients: coeffs.to_vec(), principal_point, aspect_ratio };
        Self::check_frame(&model, size)?;
        let kernel = Kernel::Radial {
            poly,
            pixel_poly: true,
            f: [1.0, aspect_ratio],
            inv_fx: 1.0,
            c: principal_point,
            skew: 0.0,
        };
        Ok(FisheyeCamera { model, kernel: kernel.into(), size })
    }

    /// A camera of any model. Errors name the parameter out of range (`CameraModel` documents each
    /// range), a principal point more than an image size outside the image, a side of 0 or above
    /// [`MAX_IMAGE_SIDE`], or a model with no valid pixel in the image.
    pub fn from_model(model: CameraModel, size: [u32; 2]) -> Result<Self> {
        if let CameraModel::RadialPoly { coefficients, principal_point, aspect_ratio } = &model {
            return Self::new(coefficients, *principal_point, *aspect_ratio, size);
        }
        model.validate().with_context(|| format!("{} camera", model.title()))?;
        Self::check_frame(&model, size)?;
        let kernel = Kernel::compile(&model, size).with_context(|| format!("{} camera", model.title()))?;
        let cam = FisheyeCamera { model, kernel: kernel.into(), size };
        if !cam.has_valid_pixel() {
            bail!("the {} camera has no valid pixel in its {}×{} image", cam.model.title(), size[0], size[1]);
        }
        Ok(cam)
    }

    fn check_frame(model: &CameraModel, size: [u32; 2]) -> Result<()> {
        if size[0] == 0 || size[1] == 0 {
            return Err(invalid(CameraPart::Size, format!("image size {size:?} must be positive")));
        }
        if size.iter().any(|&s| s > MAX_IMAGE_SIDE) {
            let m = format!(
                "image size {size:?} is beyond the {MAX_IMAGE_SIDE} px per side this library handles"
            );
            return Err(invalid(CameraPart::Size, m));
        }
        let (w, h) = (size[0] as f64, size[1] as f64);
        let principal_point @ [cx, cy] = model.principal_point();
        if !((-w..=2.0 * w).contains(&cx) && (-h..=2.0 * h).contains(&cy)) {
            let m = format!(
                "principal point {principal_point:?} is more than an image size outside the {}×{} image \
                 (expected x in [{}, {}] and y in [{}, {}] px)",
                size[0],
                size[1],
                -w,
                2.0 * w,
                -h,
                2.0 * h
            );
            return Err(invalid(CameraPart::PrincipalPoint, m));
        }
        Ok(())
    }

    /// True when some pixel of a 65×65 grid over the image (corners included) or the principal
    /// point unprojects.
    fn has_valid_pixel(&self) -> bool {
        let [w, h] = self.size.map(|s| (s - 1) as f64);
        let [cx, cy] = self.principal_point();
        (0..=64)
            .any(|i| (0..=64).any(|j| self.unproject([w * i as f64 / 64.0, h * j as f64 / 64.0]).is_some()))
            || (crate::inside_image([cx, cy], self.size) && self.unproject([cx, cy]).is_some())
    }

    /// The model and its parameters.
    pub fn model(&self) -> &CameraModel {
        &self.model
    }

    /// The radial polynomial of a `radial_poly` camera (pixels) or of a `kannala_brandt` one
    /// (normalised: `θ + k1θ³ + …`); `None` for other models.
    pub fn poly(&self) -> Option<&RadialPoly> {
        match &*self.kernel {
            Kernel::Radial { poly, .. } => Some(poly),
            _ => None,
        }
    }
    /// The coefficients `k1…kn` of a `radial_poly` camera (pixels per radianⁱ); empty for other models.
    pub fn coeffs(&self) -> &[f64] {
        match &self.model {
            CameraModel::RadialPoly { coefficients, .. } => coefficients,
            _ => &[],
        }
    }
    /// The principal point `[cx, cy]` in pixels (OCam: the distortion centre).
    pub fn principal_point(&self) -> [f64; 2] {
        self.model.principal_point()
    }
    /// The vertical pixel scale relative to the horizontal one on the optical axis (`a` of
    /// `radial_poly`, `fy/fx` of the focal-length models, the affine matrix's column scale of OCam).
    pub fn aspect_ratio(&self) -> f64 {
        if let CameraModel::RadialPoly { aspect_ratio, .. } = &self.model {
            return *aspect_ratio;
        }
        let [fx, fy] = self.axis_focal();
        fy / fx
    }
    /// Pixels per radian on the optical axis, `[horizontal, vertical]`: the image scale at the
    /// centre (`dρ/dθ` at θ = 0), what a pinhole camera of the same centre resolution would take
    /// as its focal lengths.
    pub fn axis_focal(&self) -> [f64; 2] {
        match &*self.kernel {
            Kernel::Radial { poly, pixel_poly: true, f, .. } => {
                let k1 = poly.coeffs()[0];
                [k1, k1 * f[1]]
            }
            Kernel::Radial { f, .. } => *f,
            Kernel::OCam(k) => {
                // ray ≈ (m, −a0 − a1ρ): one radian is ρ = |a0| sensor units (a1 = 0 in OCamCalib's fits).
                let s = -k.pol[0];
                let col = |j: usize| (k.a[0][j] * k.a[0][j] + k.a[1][j] * k.a[1][j]).sqrt();
                [s * col(0), s * col(1)]
            }
            Kernel::DoubleSphere { f, xi, alpha, .. } => {
                // Near the axis n ≈ α + (1 − α)(1 + ξ).
                let n = alpha + (1.0 - alpha) * (1.0 + xi);
                f.map(|v| v / n)
            }
            // n ≈ α + (1 − α) = 1 on the axis.
            Kernel::Eucm { f, .. } => *f,
        }
    }
    /// End of the valid range of θ (radians, from the optical axis): points beyond it cannot be
    /// projected.
    pub fn theta_max(&self) -> f64 {
        match &*self.kernel {
            Kernel::Radial { poly, .. } => poly.theta_max(),
            Kernel::OCam(k) => k.theta_max,
            Kernel::DoubleSphere { cos_min, .. } | Kernel::Eucm { cos_min, .. } => cos_min.acos(),
        }
    }
    /// The largest image radius that can be unprojected, along the x axis from the principal point
    /// (pixels); infinite where every pixel unprojects.
    pub fn rho_max(&self) -> f64 {
        match &*self.kernel {
            Kernel::Radial { poly, f, .. } => poly.rho_max() * f[0],
            Kernel::OCam(k) => k.rho_max * k.a[0][0].hypot(k.a[1][0]),
            Kernel::DoubleSphere { f, r2_max, .. } | Kernel::Eucm { f, r2_max, .. } => r2_max.sqrt() * f[0],
        }
    }
    /// Full field of view the *model* can represent, `2·θ_max`, in degrees — not what the image covers
    /// (360° for WoodScape's cameras, whose `θ_max = π`); that is [`Camera::field_of_view`].
    pub fn fov_deg(&self) -> f64 {
        2.0 * self.theta_max().to_degrees()
    }

    /// The same camera for the image resized to `new_size` (`docs/conventions.md` §1: `x' = (x + 0.5)·s − 0.5`).
    /// Radial polynomial: coefficients scale by the horizontal factor, a non-uniform resize changes
    /// the aspect ratio; other models scale their focal lengths (OCam: its affine matrix).
    pub fn resized(&self, new_size: [u32; 2]) -> Result<Self> {
        let sx = new_size[0] as f64 / self.size[0] as f64;
        let sy = new_size[1] as f64 / self.size[1] as f64;
        Self::from_model(self.model.resized([sx, sy]), new_size)
    }

    /// The same camera for the sub-image whose top-left pixel is `(x0, y0)` in this image.
    pub fn cropped(&self, offset: [u32; 2], new_size: [u32; 2]) -> Result<Self> {
        if offset[0] + new_size[0] > self.size[0] || offset[1] + new_size[1] > self.size[1] {
            bail!("crop {new_size:?} at {offset:?} does not fit in the {:?} image", self.size);
        }
        Self::from_model(self.model.shifted([-(offset[0] as f64), -(offset[1] as f64)]), new_size)
    }

    /// Centre-crop to a square (offset `floor((W − H)/2)` along the longer side, `docs/conventions.md` §8), then resize
    /// to `side × side`.
    pub fn square_resized(&self, side: u32) -> Result<Self> {
        self.square_framed(side, SquareFraming::Crop)
    }

    /// The camera of the square `framing` makes of this camera's frame, resized to `side × side`.
    pub fn square_framed(&self, side: u32, framing: SquareFraming) -> Result<Self> {
        let ([x0, y0], s) = framing.square(self.size);
        Self::from_model(self.model.shifted([-(x0 as f64), -(y0 as f64)]), [s, s])?.resized([side, side])
    }
}

impl FisheyeCamera {
    /// `Ok` when `other` is the same camera of the same image in effect: the same size, and every
    /// pixel of a 33×33 grid over the image (corners included) either invalid in both or
    /// unprojecting to rays within 1e-9 rad of each other. What a camera file converted to another
    /// format must satisfy; the error names the first pixel that differs.
    pub fn check_same_rays(&self, other: &FisheyeCamera) -> Result<()> {
        anyhow::ensure!(self.size == other.size, "size {:?} became {:?}", self.size, other.size);
        let [w, h] = self.size;
        for j in 0..=32 {
            for i in 0..=32 {
                let px = [(w - 1) as f64 * i as f64 / 32.0, (h - 1) as f64 * j as f64 / 32.0];
                match (self.unproject(px), other.unproject(px)) {
                    (Some(p), Some(q)) => {
                        // the angle between the rays, accurate near 0 (acos is not)
                        let c =
                            [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]];
                        let dot = p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
                        let angle = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt().atan2(dot);
                        anyhow::ensure!(angle <= 1e-9, "pixel {px:?}: rays {angle:.3e} rad apart");
                    }
                    (None, None) => {}
                    _ => bail!("pixel {px:?} is valid in one camera only"),
                }
            }
        }
        Ok(())
    }
}

/// How a `W × H` frame becomes the square image every detector, warp and metric works on
/// (`docs/conventions.md` §8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SquareFraming {
    /// The centred `min(W, H)` square (offset `floor((W − H)/2)` along the longer side): the
    /// paper's protocol; the ends of the longer side are lost.
    #[default]
    Crop,
    /// The whole frame, centred in a `max(W, H)` square whose padding is black (and where
    /// keypoints are never kept): nothing is lost.
    Pad,
}

impl SquareFraming {
    /// The square's top-left corner in frame pixels (negative where it is padding) and its side.
    pub fn square(self, size: [u32; 2]) -> ([i64; 2], u32) {
        let [w, h] = size;
        match self {
            SquareFraming::Crop => {
                let s = w.min(h);
                ([((w - s) / 2) as i64, ((h - s) / 2) as i64], s)
            }
            SquareFraming::Pad => {
                let s = w.max(h);
                ([-(((s - w) / 2) as i64), -(((s - h) / 2) as i64)], s)
            }
        }
    }
}

/// Points per block of [`FisheyeCamera::project_block`].
pub const PROJECT_BLOCK: usize = 64;

/// Steps of the scan for the end of OCam's monotonic range.
const OCAM_SCAN_STEPS: usize = 4096;

impl Kernel {
    /// Precompute a validated non-radial-poly model.
    fn compile(model: &CameraModel, size: [u32; 2]) -> Result<Kernel> {
        Ok(match model {
            CameraModel::RadialPoly { .. } => unreachable!("radial_poly is built by FisheyeCamera::new"),
            CameraModel::KannalaBrandt { focal, principal_point, skew, k } => {
                // the largest normalised radius of the image: at a corner (×1.01 for rounding)
                let [w, h] = size.map(|s| s as f64 - 0.5);
                let corner_radius = [[-0.5, -0.5], [w, -0.5], [-0.5, h], [w, h]]
                    .iter()
                    .map(|&[u, v]| {
                        let y = (v - principal_point[1]) / focal[1];
                        ((u - principal_point[0]) / focal[0] - skew * y).hypot(y)
                    })
                    .fold(0.0, f64::max);
                let poly = RadialPoly::with_table_range(
                    &[1.0, 0.0, k[0], 0.0, k[1], 0.0, k[2], 0.0, k[3]],
                    1.01 * corner_radius,
                )
                .context("the distortion polynomial θ(1 + k1θ² + … + k4θ⁸)")?;
                Kernel::Radial {
                    poly,
                    pixel_poly: false,
                    f: *focal,
                    inv_fx: 1.0 / focal[0],
                    c: *principal_point,
                    skew: *skew,
                }
            }
            CameraModel::OCam { cam2world, world2cam, centre, affine } => {
                Kernel::OCam(OCamKernel::new(cam2world, world2cam, *centre, *affine)?)
            }
            &CameraModel::DoubleSphere { focal, principal_point, xi, alpha } => {
                let w1 = if alpha > 0.5 { (1.0 - alpha) / alpha } else { alpha / (1.0 - alpha) };
                let w2 = (w1 + xi) / (2.0 * w1 * xi + xi * xi + 1.0).sqrt();
                let r2_max = if alpha > 0.5 { 1.0 / (2.0 * alpha - 1.0) } else { f64::INFINITY };
                Kernel::DoubleSphere { f: focal, c: principal_point, xi, alpha, cos_min: -w2, r2_max }
            }
            &CameraModel::Unified { focal, principal_point, xi } => {
                let alpha = xi / (1.0 + xi);
                Kernel::eucm(focal.map(|f| f / (1.0 + xi)), principal_point, alpha, 1.0)
            }
            &CameraModel::ExtendedUnified { focal, principal_point, alpha, beta } => {
                Kernel::eucm(focal, principal_point, alpha, beta)
            }
        })
    }

    fn eucm(f: [f64; 2], c: [f64; 2], alpha: f64, beta: f64) -> Kernel {
        let w = if alpha > 0.5 { (1.0 - alpha) / alpha } else { alpha / (1.0 - alpha) };
        // z > −w·√(β(x²+y²) + z²) on the unit sphere: cos θ > −√(w²β / (1 − w² + w²β)).
        let cos_min = -(w * w * beta / (1.0 - w * w + w * w * beta)).sqrt();
        let r2_max = if alpha > 0.5 { 1.0 / ((2.0 * alpha - 1.0) * beta) } else { f64::INFINITY };
        Kernel::Eucm { f, c, alpha, beta, w, cos_min, r2_max }
    }
}

/// `Σ c_i x^i` (Horner).
#[inline]
fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

impl OCamKernel {
    fn new(pol: &[f64], inv: &[f64], c: [f64; 2], a: [[f64; 2]; 2]) -> Result<Self> {
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let a_inv = [[a[1][1] / det, -a[0][1] / det], [-a[1][0] / det, a[0][0] / det]];
        let dpol: Vec<f64> = pol.iter().enumerate().skip(1).map(|(i, k)| i as f64 * k).collect();
        let mut k = OCamKernel {
            pol: pol.to_vec(),
            dpol,
            inv: inv.to_vec(),
            c,
            a,
            a_inv,
            rho_max: 0.0,
            theta_max: 0.0,
        };
        // θ(ρ) = atan2(ρ, −p(ρ)) increases while −p(ρ) + ρ p'(ρ) > 0 (and stays below π); scan
        // to 10·|a0| (far beyond any lens's image: |a0| is about one radian), then bisect.
        let end = 10.0 * pol[0].abs();
        let rising = |rho: f64| -k.poly(rho) + rho * k.dpoly(rho) > 0.0;
        let mut rho_max = end;
        let mut prev = 0.0;
        for i in 1..=OCAM_SCAN_STEPS {
            let r = end * i as f64 / OCAM_SCAN_STEPS as f64;
            if !rising(r) {
                let (mut lo, mut hi) = (prev, r);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if rising(mid) {
                        lo = mid
                    } else {
                        hi = mid
                    }
                    if hi - lo <= 1e-12 * hi {
                        break;
                    }
                }
                rho_max = lo;
                break;
            }
            prev = r;
        }
        k.rho_max = rho_max;
        k.theta_max = rho_max.atan2(-k.poly(rho_max));
        if !(k.theta_max > 0.0) {
            bail!("the cam2world polynomial has no valid range");
        }
        Ok(k)
    }

    #[inline]
    fn poly(&self, rho: f64) -> f64 {
        horner(&self.pol, rho)
    }
    #[inline]
    fn dpoly(&self, rho: f64) -> f64 {
        horner(&self.dpol, rho)
    }

    /// The sensor radius of a ray at angle `θ ∈ (0, θ_max]` from the axis: the root of
    /// `g(ρ) = ρ cos θ + p(ρ) sin θ` on `[0, ρ_max]` (where the pixel ray `(ρ, −p(ρ))` is parallel to
    /// `(sin θ, cos θ)`), by Newton's iteration from world2cam's guess, bracketed.
    fn radius(&self, theta: f64) -> f64 {
        let (sin, cos) = theta.sin_cos();
        let g = |r: f64| r * cos + self.poly(r) * sin;
        let (mut lo, mut hi) = (0.0, self.rho_max);
        let guess = if self.inv.is_empty() { f64::NAN } else { horner(&self.inv, theta - PI / 2.0) };
        let mut r = if guess > lo && guess < hi { guess } else { self.rho_max * theta / self.theta_max };
        for _ in 0..100 {
            let gr = g(r);
            if gr < 0.0 {
                lo = r
            } else {
                hi = r
            }
            let dg = cos + self.dpoly(r) * sin;
            let mut next = r - gr / dg;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - r).abs() <= 1e-13 * r.max(1.0);
            r = next;
            if done {
                break;
            }
        }
        r
    }
}

impl FisheyeCamera {
    /// [`Camera::project`] as straight-line arithmetic: `[NaN, NaN]` where `project` gives `None`
    /// (the same values otherwise, bit for bit: `project` is this). Branch-free for the closed-form
    /// models, so loops over it vectorise.
    #[inline(always)]
    pub fn project_lane(&self, p: [f64; 3]) -> [f64; 2] {
        match &*self.kernel {
            Kernel::Radial { poly, pixel_poly, f, c, skew, .. } => {
                let [x, y, z] = p;
                let chi = (x * x + y * y).sqrt();
                let [cx, cy] = *c;
                // θ = 0 on the axis in front, π behind it; NaN at the origin and for non-finite input
                // (which also fails `θ ≤ θ_max`)
                let theta = crate::angle::incidence_angle(chi, z);
                let finite = chi.is_finite() & z.is_finite();
                let valid = finite & (theta <= poly.theta_max());
                // ρ/χ, and anything finite on the axis (there X = Y = 0: the principal point)
                let s = if chi > 0.0 { poly.eval(theta) / chi } else { 0.0 };
                let (u, v) = if *pixel_poly {
                    (cx + s * x, cy + f[1] * s * y)
                } else {
                    let (xd, yd) = (s * x, s * y);
                    (cx + f[0] * (xd + skew * yd), cy + f[1] * yd)
                };
                if valid {
                    [u, v]
                } else {
                    [f64::NAN; 2]
                }
            }
            Kernel::OCam(k) => {
                let [x, y, z] = p;
                let chi = (x * x + y * y).sqrt();
                let theta = crate::angle::incidence_angle(chi, z);
                if !(chi.is_finite() && z.is_finite() && theta <= k.theta_max) {
                    return [f64::NAN; 2];
                }
                if chi == 0.0 {
                    return k.c;
                }
                let rho = k.radius(theta);
                let (mx, my) = (rho * x / chi, rho * y / chi);
                [k.c[0] + k.a[0][0] * mx + k.a[0][1] * my, k.c[1] + k.a[1][0] * mx + k.a[1][1] * my]
            }
            &Kernel::DoubleSphere { f, c, xi, alpha, cos_min, .. } => {
                let [x, y, z] = p;
                let r2 = x * x + y * y;
                let d1 = (r2 + z * z).sqrt();
                let k = xi * d1 + z;
                let d2 = (r2 + k * k).sqrt();
                let n = alpha * d2 + (1.0 - alpha) * k;
                let valid = (z > cos_min * d1) & d1.is_finite() & (d1 > 0.0);
                if valid {
                    [f[0] * x / n + c[0], f[1] * y / n + c[1]]
                } else {
                    [f64::NAN; 2]
                }
            }
            &Kernel::Eucm { f, c, alpha, beta, w, .. } => {
                let [x, y, z] = p;
                let rho = (beta * (x * x + y * y) + z * z).sqrt();
                let n = alpha * rho + (1.0 - alpha) * z;
                let valid = (z > -w * rho) & rho.is_finite() & (rho > 0.0);
                if valid {
                    [f[0] * x / n + c[0], f[1] * y / n + c[1]]
                } else {
                    [f64::NAN; 2]
                }
            }
        }
    }

    /// [`FisheyeCamera::project_lane`] of `n ≤` [`PROJECT_BLOCK`] points given as coordinate
    /// arrays (`x[i], y[i], z[i]`), into `u, v` (pixels; NaN where invalid). All slices must have
    /// the same length.
    #[inline]
    pub fn project_block(&self, x: &[f64], y: &[f64], z: &[f64], u: &mut [f64], v: &mut [f64]) {
        let n = x.len();
        assert!(n <= PROJECT_BLOCK && y.len() == n && z.len() == n && u.len() == n && v.len() == n);
        for i in 0..n {
            [u[i], v[i]] = self.project_lane([x[i], y[i], z[i]]);
        }
    }

    /// The unit ray of normalised radial coordinates `(x, y)` (pixels for `radial_poly`) under the
    /// radial kernels: `θ = p⁻¹(|(x, y)|)`.
    #[inline(always)]
    fn radial_ray(poly: &RadialPoly, x: f64, y: f64) -> Option<[f64; 3]> {
        let rho = (x * x + y * y).sqrt();
        if rho == 0.0 {
            return Some([0.0, 0.0, 1.0]);
        }
        let theta = poly.inverse(rho)?;
        let (sin, cos) = theta.sin_cos();
        let s = sin / rho;
        Some([s * x, s * y, cos])
    }
}

/// A unit vector along `(x, y, z)`.
#[inline(always)]
fn normalised([x, y, z]: [f64; 3]) -> [f64; 3] {
    let n = (x * x + y * y + z * z).sqrt();
    [x / n, y / n, z / n]
}

impl Camera for FisheyeCamera {
    /// The model's projection (`docs/conventions.md` §2). `None` for a non-finite point, the origin,
    /// or a point beyond the model's valid range (`θ > θ_max`). On the optical axis (`χ = 0`) the
    /// result is the principal point: in front of the camera always, behind it (`θ = π`) only when
    /// the model reaches `θ_max = π`.
    #[inline]
    fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        let [u, v] = self.project_lane(p);
        (!u.is_nan()).then_some([u, v])
    }

    /// The model's exact unprojection to a unit ray. `None` for a non-finite pixel or one beyond
    /// the model's valid range.
    #[inline]
    fn unproject(&self, px: [f64; 2]) -> Option<[f64; 3]> {
        match &*self.kernel {
            Kernel::Radial { poly, f, inv_fx, c, skew, .. } => {
                let y = (px[1] - c[1]) / f[1];
                let x = (px[0] - c[0]) * inv_fx - skew * y;
                Self::radial_ray(poly, x, y)
            }
            Kernel::OCam(k) => {
                let (dx, dy) = (px[0] - k.c[0], px[1] - k.c[1]);
                let mx = k.a_inv[0][0] * dx + k.a_inv[0][1] * dy;
                let my = k.a_inv[1][0] * dx + k.a_inv[1][1] * dy;
                let rho = (mx * mx + my * my).sqrt();
                if !(rho <= k.rho_max) {
                    return None;
                }
                Some(normalised([mx, my, -k.poly(rho)]))
            }
            &Kernel::DoubleSphere { f, c, xi, alpha, cos_min, r2_max } => {
                let mx = (px[0] - c[0]) / f[0];
                let my = (px[1] - c[1]) / f[1];
                let r2 = mx * mx + my * my;
                if !(r2 < r2_max) {
                    return None;
                }
                let mz = (1.0 - alpha * alpha * r2)
                    / (alpha * (1.0 - (2.0 * alpha - 1.0) * r2).sqrt() + 1.0 - alpha);
                let disc = mz * mz + (1.0 - xi * xi) * r2;
                if !(disc >= 0.0) {
                    return None;
                }
                let k = (mz * xi + disc.sqrt()) / (mz * mz + r2);
                let ray = normalised([k * mx, k * my, k * mz - xi]);
                (ray[2] > cos_min).then_some(ray)
            }
            &Kernel::Eucm { f, c, alpha, beta, cos_min, r2_max, .. } => {
                let mx = (px[0] - c[0]) / f[0];
                let my = (px[1] - c[1]) / f[1];
                let r2 = mx * mx + my * my;
                if !(r2 < r2_max) {
                    return None;
                }
                let gamma = 1.0 - alpha;
                let k = (1.0 - alpha * alpha * beta * r2)
                    / (alpha * (1.0 - (alpha - gamma) * beta * r2).sqrt() + gamma);
                let ray = normalised([mx, my, k]);
                (ray[2] > cos_min).then_some(ray)
            }
        }
    }

    fn size(&self) -> [u32; 2] {
        self.size
    }

    fn unproject_grid_into(&self, out: &mut [[f32; 3]]) {
        self.unproject_grid_with(out, |r| r.map(|v| v as f32));
    }

    fn unproject_grid_f64(&self) -> Vec<[f64; 3]> {
        let mut out = vec![[f64::NAN; 3]; self.size[0] as usize * self.size[1] as usize];
        self.unproject_grid_with(&mut out, |r| r);
        out
    }
}

/// Columns per pass of the two-pass grid unprojection.
const GRID_CHUNK: usize = 256;

impl FisheyeCamera {
    /// [`Camera::unproject`] of every pixel centre, row-major, converted by `conv` (invalid → all NaN).
    ///
    /// Same results as the per-pixel method. For the radial kernels it runs in two passes per run of
    /// columns: first all the root solves (a short, call-free loop whose iterations overlap in the
    /// CPU), then the trigonometry; the closed-form models go pixel by pixel.
    fn unproject_grid_with<T: Send>(&self, out: &mut [T], conv: impl Fn([f64; 3]) -> T + Sync) {
        use rayon::prelude::*;
        let [w, h] = self.size;
        assert_eq!(out.len(), w as usize * h as usize, "grid output is not W·H long");
        let Kernel::Radial { poly, f, inv_fx, c: [cx, cy], skew, .. } = &*self.kernel else {
            out.par_chunks_mut(w as usize).enumerate().for_each(|(row, dst)| {
                for (col, o) in dst.iter_mut().enumerate() {
                    *o = conv(self.unproject([col as f64, row as f64]).unwrap_or([f64::NAN; 3]));
                }
            });
            return;
        };
        out.par_chunks_mut(w as usize).enumerate().for_each(|(row, dst)| {
            let y = (row as f64 - cy) / f[1];
            let mut theta = [0.0; GRID_CHUNK];
            let norm_x = |col: usize| (col as f64 - cx) * inv_fx - skew * y;
            for (c0, run) in dst.chunks_mut(GRID_CHUNK).enumerate().map(|(i, r)| (i * GRID_CHUNK, r)) {
                for (i, t) in theta[..run.len()].iter_mut().enumerate() {
                    let x = norm_x(c0 + i);
                    *t = poly.inverse((x * x + y * y).sqrt()).unwrap_or(f64::NAN);
                }
                for (i, o) in run.iter_mut().enumerate() {
                    let x = norm_x(c0 + i);
                    let rho = (x * x + y * y).sqrt();
                    let t = theta[i];
                    *o = conv(if t.is_nan() {
                        [f64::NAN; 3]
                    } else if rho == 0.0 {
                        [0.0, 0.0, 1.0]
                    } else {
                        let (sin, cos) = t.sin_cos();
                        let s = sin / rho;
                        [s * x, s * y, cos]
                    });
                }
            }
        });
    }
}
