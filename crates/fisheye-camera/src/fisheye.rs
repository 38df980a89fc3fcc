//! The radial-polynomial fisheye camera (`docs/conventions.md` §2), the model of WoodScape and of the paper.

use crate::{Camera, RadialPoly};
use anyhow::{bail, Result};

/// Radial-polynomial fisheye camera.
///
/// Projection of `(X, Y, Z)`: `χ = √(X²+Y²)`, `θ = atan2(χ, Z)`, `ρ = p(θ)`,
/// `u = cx + ρ·X/χ`, `v = cy + a·ρ·Y/χ` (pixels; `(cx, cy)` when `χ = 0`).
#[derive(Clone, Debug, PartialEq)]
pub struct FisheyeCamera {
    poly: RadialPoly,
    /// Principal point `[cx, cy]` in pixels (`docs/conventions.md` §1 convention).
    principal_point: [f64; 2],
    /// `a`: vertical pixel scale relative to horizontal.
    aspect_ratio: f64,
    /// `[width, height]` in pixels.
    size: [u32; 2],
}

/// Largest image side (pixels) a camera may declare: beyond it, grids of rays run to gigabytes.
pub const MAX_IMAGE_SIDE: u32 = 16_384;

impl FisheyeCamera {
    /// Errors on non-finite values, a non-positive aspect ratio or size, or a non-invertible polynomial.
    /// Errors name the field: a coefficient non-finite or beyond [`RadialPoly::MAX_COEFF`], a
    /// non-positive k1, a principal point more than an image size outside the image, a
    /// non-positive aspect ratio, or a side of 0 or above [`MAX_IMAGE_SIDE`].
    pub fn new(coeffs: &[f64], principal_point: [f64; 2], aspect_ratio: f64, size: [u32; 2]) -> Result<Self> {
        let poly = RadialPoly::new(coeffs)?;
        if !principal_point.iter().all(|v| v.is_finite()) {
            bail!("principal point {principal_point:?} is not finite");
        }
        if !(aspect_ratio.is_finite() && aspect_ratio > 0.0) {
            bail!("aspect ratio {aspect_ratio} must be finite and > 0");
        }
        if size[0] == 0 || size[1] == 0 {
            bail!("image size {size:?} must be positive");
        }
        if size.iter().any(|&s| s > MAX_IMAGE_SIDE) {
            bail!("image size {size:?} is beyond the {MAX_IMAGE_SIDE} px per side this library handles");
        }
        let (w, h) = (size[0] as f64, size[1] as f64);
        let [cx, cy] = principal_point;
        if !((-w..=2.0 * w).contains(&cx) && (-h..=2.0 * h).contains(&cy)) {
            bail!(
                "principal point {principal_point:?} is more than an image size outside the {}×{} image",
                size[0],
                size[1]
            );
        }
        Ok(FisheyeCamera { poly, principal_point, aspect_ratio, size })
    }

    pub fn poly(&self) -> &RadialPoly {
        &self.poly
    }
    pub fn coeffs(&self) -> &[f64] {
        self.poly.coeffs()
    }
    pub fn principal_point(&self) -> [f64; 2] {
        self.principal_point
    }
    pub fn aspect_ratio(&self) -> f64 {
        self.aspect_ratio
    }
    /// End of the invertible range of θ (radians): points beyond it cannot be projected.
    pub fn theta_max(&self) -> f64 {
        self.poly.theta_max()
    }
    /// `p(θ_max)`: the largest radius (pixels, x-direction units) that can be unprojected.
    pub fn rho_max(&self) -> f64 {
        self.poly.rho_max()
    }
    /// Full field of view the *model* can represent, `2·θ_max`, in degrees — not what the image covers
    /// (360° for WoodScape's cameras, whose `θ_max = π`); that is [`Camera::field_of_view`].
    pub fn fov_deg(&self) -> f64 {
        2.0 * self.theta_max().to_degrees()
    }

    /// The same camera for the image resized to `new_size` (`docs/conventions.md` §1: `x' = (x + 0.5)·s − 0.5`).
    /// Coefficients scale by the horizontal factor; a non-uniform resize changes the aspect ratio.
    pub fn resized(&self, new_size: [u32; 2]) -> Result<Self> {
        let sx = new_size[0] as f64 / self.size[0] as f64;
        let sy = new_size[1] as f64 / self.size[1] as f64;
        let coeffs: Vec<f64> = self.coeffs().iter().map(|k| k * sx).collect();
        let pp = [(self.principal_point[0] + 0.5) * sx - 0.5, (self.principal_point[1] + 0.5) * sy - 0.5];
        FisheyeCamera::new(&coeffs, pp, self.aspect_ratio * sy / sx, new_size)
    }

    /// The same camera for the sub-image whose top-left pixel is `(x0, y0)` in this image.
    pub fn cropped(&self, offset: [u32; 2], new_size: [u32; 2]) -> Result<Self> {
        if offset[0] + new_size[0] > self.size[0] || offset[1] + new_size[1] > self.size[1] {
            bail!("crop {new_size:?} at {offset:?} does not fit in the {:?} image", self.size);
        }
        let pp = [self.principal_point[0] - offset[0] as f64, self.principal_point[1] - offset[1] as f64];
        FisheyeCamera::new(self.coeffs(), pp, self.aspect_ratio, new_size)
    }

    /// Centre-crop to a square (offset `floor((W − H)/2)` along the longer side, `docs/conventions.md` §8), then resize
    /// to `side × side`.
    pub fn square_resized(&self, side: u32) -> Result<Self> {
        self.square_framed(side, SquareFraming::Crop)
    }

    /// The camera of the square `framing` makes of this camera's frame, resized to `side × side`.
    pub fn square_framed(&self, side: u32, framing: SquareFraming) -> Result<Self> {
        let ([x0, y0], s) = framing.square(self.size);
        let pp = [self.principal_point[0] - x0 as f64, self.principal_point[1] - y0 as f64];
        FisheyeCamera::new(self.coeffs(), pp, self.aspect_ratio, [s, s])?.resized([side, side])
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

impl FisheyeCamera {
    /// [`Camera::project`] as straight-line arithmetic: `[NaN, NaN]` where `project` gives `None`
    /// (the same values otherwise, bit for bit: `project` is this). Branch-free, so loops over it
    /// vectorise.
    #[inline(always)]
    pub fn project_lane(&self, p: [f64; 3]) -> [f64; 2] {
        let [x, y, z] = p;
        let chi = (x * x + y * y).sqrt();
        let [cx, cy] = self.principal_point;
        // θ = 0 on the axis in front, π behind it; NaN at the origin and for non-finite input
        // (which also fails `θ ≤ θ_max`)
        let theta = crate::angle::incidence_angle(chi, z);
        let finite = chi.is_finite() & z.is_finite();
        let valid = finite & (theta <= self.poly.theta_max());
        // ρ/χ, and anything finite on the axis (there X = Y = 0: the principal point)
        let s = if chi > 0.0 { self.poly.eval(theta) / chi } else { 0.0 };
        let (u, v) = (cx + s * x, cy + self.aspect_ratio * s * y);
        if valid {
            [u, v]
        } else {
            [f64::NAN; 2]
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
}

impl Camera for FisheyeCamera {
    /// `docs/conventions.md` §2 projection. `None` for a non-finite point, the origin, or `θ > θ_max`. On the optical
    /// axis (`χ = 0`) the result is the principal point: in front of the camera always, behind it
    /// (`θ = π`) only when the model reaches `θ_max = π`.
    #[inline]
    fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        let [u, v] = self.project_lane(p);
        (!u.is_nan()).then_some([u, v])
    }

    /// `docs/conventions.md` §2 unprojection to a unit ray. `None` for a non-finite pixel or `ρ > p(θ_max)`.
    #[inline]
    fn unproject(&self, px: [f64; 2]) -> Option<[f64; 3]> {
        let x = px[0] - self.principal_point[0];
        let y = (px[1] - self.principal_point[1]) / self.aspect_ratio;
        let rho = (x * x + y * y).sqrt();
        if rho == 0.0 {
            return Some([0.0, 0.0, 1.0]);
        }
        let theta = self.poly.inverse(rho)?;
        let (sin, cos) = theta.sin_cos();
        let s = sin / rho;
        Some([s * x, s * y, cos])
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
    /// Same results as the per-pixel method, computed in two passes per run of columns: first all the
    /// root solves (a short, call-free loop whose iterations overlap in the CPU), then the trigonometry.
    fn unproject_grid_with<T: Send>(&self, out: &mut [T], conv: impl Fn([f64; 3]) -> T + Sync) {
        use rayon::prelude::*;
        let [w, h] = self.size;
        assert_eq!(out.len(), w as usize * h as usize, "grid output is not W·H long");
        let [cx, cy] = self.principal_point;
        out.par_chunks_mut(w as usize).enumerate().for_each(|(row, dst)| {
            let y = (row as f64 - cy) / self.aspect_ratio;
            let mut theta = [0.0; GRID_CHUNK];
            for (c0, run) in dst.chunks_mut(GRID_CHUNK).enumerate().map(|(i, r)| (i * GRID_CHUNK, r)) {
                for (i, t) in theta[..run.len()].iter_mut().enumerate() {
                    let x = (c0 + i) as f64 - cx;
                    *t = self.poly.inverse((x * x + y * y).sqrt()).unwrap_or(f64::NAN);
                }
                for (i, o) in run.iter_mut().enumerate() {
                    let x = (c0 + i) as f64 - cx;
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
