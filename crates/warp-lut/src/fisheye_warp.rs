//! The random Euclidean fisheye warp of `docs/conventions.md` §4: `F(x) = π(R·π⁻¹(x) + t)` with its exact inverse.

use crate::ImageMapping;
use anyhow::{bail, Result};
use fisheye_camera::{Camera, FisheyeCamera};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// The parameters of one Euclidean motion: one entry of a warp bank (`docs/conventions.md` §4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarpParams {
    /// `(rx, ry, rz)` in degrees; `R = Rz(rz)·Ry(ry)·Rx(rx)`, active right-handed (`docs/conventions.md` §8).
    pub rotation_deg: [f64; 3],
    /// `(tx, ty, tz)` in unit-sphere units (camera frame: x right, y down, z forward).
    pub translation: [f64; 3],
}

/// The largest rotation angle about one axis a warp may hold, in degrees.
pub const MAX_ANGLE_DEG: f64 = 180.0;

impl WarpParams {
    /// No rotation, no translation.
    pub const IDENTITY: WarpParams = WarpParams { rotation_deg: [0.0; 3], translation: [0.0; 3] };

    /// `R = Rz·Ry·Rx` with `Rx(a) = [[1,0,0],[0,cos a,−sin a],[0,sin a,cos a]]` and likewise `Ry`, `Rz`.
    pub fn rotation_matrix(&self) -> [[f64; 3]; 3] {
        let [ax, ay, az] = self.rotation_deg.map(f64::to_radians);
        let (sx, cx) = ax.sin_cos();
        let (sy, cy) = ay.sin_cos();
        let (sz, cz) = az.sin_cos();
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cx, -sx, 0.0, sx, cx);
        let ry = Matrix3::new(cy, 0.0, sy, 0.0, 1.0, 0.0, -sy, 0.0, cy);
        let rz = Matrix3::new(cz, -sz, 0.0, sz, cz, 0.0, 0.0, 0.0, 1.0);
        let r = rz * ry * rx;
        std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)]))
    }

    /// Errors unless every value is finite, every angle within ±[`MAX_ANGLE_DEG`] (each axis's
    /// rotations are all reached there; larger angles only lose precision — at 1e300° not one
    /// significant digit of the angle's sine is left) and `|t| < 1` (the camera centre stays inside
    /// the unit sphere, which makes the warp a bijection of the sphere and its inverse exact).
    pub fn validate(&self) -> Result<()> {
        if !self.rotation_deg.iter().chain(&self.translation).all(|v| v.is_finite()) {
            bail!("warp {self:?} has a non-finite value");
        }
        if let Some(a) = self.rotation_deg.iter().find(|a| a.abs() > MAX_ANGLE_DEG) {
            bail!(
                "warp rotation_deg {:?}: {a:?}° is outside [-{MAX_ANGLE_DEG}°, {MAX_ANGLE_DEG}°] (an \
                 angle about one axis needs no more)",
                self.rotation_deg
            );
        }
        let t2: f64 = self.translation.iter().map(|v| v * v).sum();
        if t2 >= 1.0 {
            bail!(
                "warp translation {:?} has norm {} ≥ 1: the warp is not invertible",
                self.translation,
                t2.sqrt()
            );
        }
        Ok(())
    }
}

/// `F(x) = π(R·π⁻¹(x) + t)` on one camera: image A is the original, B the warped image, both of
/// the camera's size. `forward` = F (A → B), `inverse` = F⁻¹ (B → A), pixels (`docs/conventions.md` §1).
#[derive(Clone, Debug)]
pub struct FisheyeWarp<C: Camera = FisheyeCamera> {
    camera: C,
    params: WarpParams,
    r: [[f64; 3]; 3],
    t: [f64; 3],
    /// `|t|² − 1` (< 0), the constant term of the inverse's quadratic.
    t2_minus_1: f64,
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl<C: Camera> FisheyeWarp<C> {
    /// Errors as [`WarpParams::validate`].
    pub fn new(camera: C, params: WarpParams) -> Result<Self> {
        params.validate()?;
        let t = params.translation;
        Ok(FisheyeWarp { camera, params, r: params.rotation_matrix(), t, t2_minus_1: dot(t, t) - 1.0 })
    }

    pub fn camera(&self) -> &C {
        &self.camera
    }
    pub fn params(&self) -> WarpParams {
        self.params
    }

    /// F applied to a unit ray `d = π⁻¹(x)` of image A: `π(R·d + t)`, pixels of B.
    #[inline]
    pub fn forward_ray(&self, d: [f64; 3]) -> Option<[f64; 2]> {
        self.camera.project(self.forward_point(d))
    }

    /// F⁻¹ applied to a unit ray `d = π⁻¹(x')` of image B: `λ = d·t + √((d·t)² − |t|² + 1)`,
    /// `X = Rᵀ(λ·d − t)` (a point of the unit sphere), `π(X)`, pixels of A.
    #[inline]
    pub fn inverse_ray(&self, d: [f64; 3]) -> Option<[f64; 2]> {
        self.camera.project(self.inverse_point(d))
    }

    /// The point F projects for a ray `d` of A: `R·d + t` (camera frame of B).
    #[inline(always)]
    pub fn forward_point(&self, d: [f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [dot(r[0], d) + self.t[0], dot(r[1], d) + self.t[1], dot(r[2], d) + self.t[2]]
    }

    /// The point F⁻¹ projects for a ray `d` of B: `Rᵀ(λ·d − t)` (camera frame of A); NaN where the
    /// ray does not meet the translated sphere (`(d·t)² − |t|² + 1 < 0`, only for non-unit or NaN
    /// rays since `|t| < 1`). Straight-line arithmetic.
    #[inline(always)]
    pub fn inverse_point(&self, d: [f64; 3]) -> [f64; 3] {
        let dt = dot(d, self.t);
        // √ of a negative number is NaN, which every later step keeps
        let lambda = dt + (dt * dt - self.t2_minus_1).sqrt();
        let p = [lambda * d[0] - self.t[0], lambda * d[1] - self.t[1], lambda * d[2] - self.t[2]];
        let r = &self.r;
        [
            r[0][0] * p[0] + r[1][0] * p[1] + r[2][0] * p[2],
            r[0][1] * p[0] + r[1][1] * p[1] + r[2][1] * p[2],
            r[0][2] * p[0] + r[1][2] * p[1] + r[2][2] * p[2],
        ]
    }
}

impl<C: Camera> ImageMapping for FisheyeWarp<C> {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        self.forward_ray(self.camera.unproject(a)?)
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        self.inverse_ray(self.camera.unproject(b)?)
    }
    fn size_a(&self) -> [u32; 2] {
        self.camera.size()
    }
    fn size_b(&self) -> [u32; 2] {
        self.camera.size()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{test_camera, test_camera_equidistant};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn mat_mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
    }

    #[test]
    fn rotation_matrix_is_rz_ry_rx_active() {
        // 90° about x maps y to z: Rx·(0,1,0) = (0, cos, sin) = (0,0,1).
        let rx = WarpParams { rotation_deg: [90.0, 0.0, 0.0], translation: [0.0; 3] }.rotation_matrix();
        assert!((rx[2][1] - 1.0).abs() < 1e-15 && rx[1][2] + 1.0 < 1e-15);
        // 90° about z maps x to y.
        let rz = WarpParams { rotation_deg: [0.0, 0.0, 90.0], translation: [0.0; 3] }.rotation_matrix();
        assert!((rz[1][0] - 1.0).abs() < 1e-15);
        // 90° about y maps z to x.
        let ry = WarpParams { rotation_deg: [0.0, 90.0, 0.0], translation: [0.0; 3] }.rotation_matrix();
        assert!((ry[0][2] - 1.0).abs() < 1e-15);
        // Composition order: R = Rz·Ry·Rx.
        let (a, b, c) = (10.0, -20.0, 25.0);
        let one = |v: [f64; 3]| WarpParams { rotation_deg: v, translation: [0.0; 3] }.rotation_matrix();
        let expected = mat_mul(one([0.0, 0.0, c]), mat_mul(one([0.0, b, 0.0]), one([a, 0.0, 0.0])));
        let got = one([a, b, c]);
        for i in 0..3 {
            for j in 0..3 {
                assert!((got[i][j] - expected[i][j]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn rejects_translation_outside_unit_sphere_and_nan() {
        let cam = test_camera(64);
        let bad = WarpParams { rotation_deg: [0.0; 3], translation: [0.6, 0.6, 0.6] };
        assert!(FisheyeWarp::new(cam.clone(), bad).unwrap_err().to_string().contains("not invertible"));
        let nan = WarpParams { rotation_deg: [f64::NAN, 0.0, 0.0], translation: [0.0; 3] };
        assert!(FisheyeWarp::new(cam, nan).is_err());
    }

    /// The inverse puts points back on the unit sphere: F⁻¹(F(x)) = x and F(F⁻¹(x')) = x'.
    #[test]
    fn round_trips_are_exact_wherever_valid() {
        for cam in [test_camera(256), test_camera_equidistant(256)] {
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let (mut n_fwd, mut n_inv) = (0, 0);
            for _ in 0..50 {
                let params = WarpParams {
                    rotation_deg: std::array::from_fn(|_| rng.random_range(-30.0..30.0)),
                    translation: std::array::from_fn(|_| rng.random_range(-0.3..0.3)),
                };
                let w = FisheyeWarp::new(cam.clone(), params).unwrap();
                for _ in 0..200 {
                    let x = [rng.random_range(-0.5..255.5), rng.random_range(-0.5..255.5)];
                    if let Some(y) = w.forward(x) {
                        let back = w.inverse(y).expect("F⁻¹ defined at F(x)");
                        assert!((back[0] - x[0]).hypot(back[1] - x[1]) <= 1e-6, "{x:?} → {y:?} → {back:?}");
                        n_fwd += 1;
                    }
                    if let Some(y) = w.inverse(x) {
                        let back = w.forward(y).expect("F defined at F⁻¹(x')");
                        assert!((back[0] - x[0]).hypot(back[1] - x[1]) <= 1e-6, "{x:?} → {y:?} → {back:?}");
                        n_inv += 1;
                    }
                }
            }
            assert!(n_fwd > 5000 && n_inv > 5000, "too few valid samples: {n_fwd} {n_inv}");
        }
    }

    /// Independent check of F on one point: a pure translation along the optical axis moves an
    /// equidistant camera's off-axis point inwards (θ shrinks) by the hand-computed amount.
    #[test]
    fn forward_matches_hand_computed_value() {
        let cam = test_camera_equidistant(256); // ρ = f·θ, principal point (127.5, 127.5)
        let f = cam.coeffs()[0];
        let params = WarpParams { rotation_deg: [0.0; 3], translation: [0.0, 0.0, 0.5] };
        let w = FisheyeWarp::new(cam.clone(), params).unwrap();
        let theta: f64 = 0.8;
        let x = [127.5 + f * theta, 127.5];
        let (s, c) = theta.sin_cos();
        let theta2 = s.atan2(c + 0.5);
        let y = w.forward(x).unwrap();
        assert!((y[0] - (127.5 + f * theta2)).abs() < 1e-9 && (y[1] - 127.5).abs() < 1e-9, "{y:?}");
    }

    #[test]
    fn identity_params_map_every_pixel_to_itself() {
        let w = FisheyeWarp::new(test_camera(64), WarpParams::IDENTITY).unwrap();
        for p in [[0.0, 0.0], [31.5, 10.25], [63.0, 63.0]] {
            let y = w.forward(p).unwrap();
            assert!((y[0] - p[0]).abs() < 1e-9 && (y[1] - p[1]).abs() < 1e-9);
        }
    }
}
