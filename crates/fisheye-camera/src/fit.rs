//! Fitting the radial polynomial to a RobotCar distortion LUT (`docs/conventions.md` §3).
//!
//! Every finite LUT entry pairs an undistorted pixel `(col, row)` with the distorted pixel `d` it
//! samples. With the undistorted principal point `c_u`, the pinhole focal lengths `f` and
//! `n = ((col − c_u,x)/f_x, (row − c_u,y)/f_y)`, `r = |n|`, `θ = atan r`, the fisheye model predicts
//! `d = c_d + p(θ)·n/r` (aspect ratio 1). Least squares over the 2-D pixel residuals refines, jointly,
//! `k1..k4`, the distorted principal point `c_d` and `c_u` (radial symmetry makes both identifiable),
//! by Levenberg–Marquardt, starting from the recipe of `docs/conventions.md` §3: `c_u` from the intrinsics, `c_d` = the LUT
//! interpolated at `c_u`, and `k` from a linear fit of `ρ = |d − c_d|` against `θ`.

use crate::io::robotcar::RobotCarModel;
use crate::FisheyeCamera;
use anyhow::{anyhow, bail, Context, Result};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Number of polynomial coefficients fitted (`docs/conventions.md` §3: k1..k4).
pub const FIT_COEFFS: usize = 4;
const NP: usize = FIT_COEFFS + 4;

type Mat = SMatrix<f64, NP, NP>;
type Vect = SVector<f64, NP>;

/// What the fit found and how well (pixels, radians).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Camera name of the models folder.
    pub camera: String,
    /// Fitted `k1..k4` (pixels per rad^i).
    pub coefficients: Vec<f64>,
    /// LUT entries used (finite, not at the principal point).
    pub entries_used: usize,
    /// RMS of the 2-D residual `|d − predicted|` over the entries (pixels).
    pub rms_px: f64,
    /// Largest 2-D residual (pixels).
    pub max_px: f64,
    /// `[min, max]` of θ over the entries (radians).
    pub theta_range_rad: [f64; 2],
    /// Same in degrees.
    pub theta_range_deg: [f64; 2],
    /// `θ_max` of the fitted polynomial (radians).
    pub theta_max_rad: f64,
    /// Distorted principal point: the LUT at the intrinsics' `(cx, cy)` (start) and fitted (pixels).
    pub distorted_principal_point_initial: [f64; 2],
    pub distorted_principal_point: [f64; 2],
    /// How far the fit moved it (pixels).
    pub distorted_principal_point_shift_px: f64,
    /// Undistorted principal point: the intrinsics' `(cx, cy)` (start) and fitted (pixels).
    pub undistorted_principal_point_initial: [f64; 2],
    pub undistorted_principal_point: [f64; 2],
    /// How far the fit moved it (pixels; ≈ √2 would mean the SDK's values are 1-based).
    pub undistorted_principal_point_shift_px: f64,
    /// Levenberg–Marquardt iterations taken.
    pub iterations: usize,
}

/// One LUT entry: undistorted pixel and distorted pixel.
#[derive(Clone, Copy)]
struct Sample {
    u: [f64; 2],
    d: [f64; 2],
}

/// Parameters: `k1..k4`, `c_d`, `c_u`.
#[derive(Clone, Copy, Debug)]
struct Params([f64; NP]);

impl Params {
    fn k(&self) -> &[f64] {
        &self.0[..FIT_COEFFS]
    }
    fn cd(&self) -> [f64; 2] {
        [self.0[FIT_COEFFS], self.0[FIT_COEFFS + 1]]
    }
    fn cu(&self) -> [f64; 2] {
        [self.0[FIT_COEFFS + 2], self.0[FIT_COEFFS + 3]]
    }
}

/// Normalised undistorted coordinates closer than this to the axis are skipped (`p(θ)/r` is 0/0 there).
const MIN_R: f64 = 1e-9;

/// Residual `d − predicted` and its Jacobian w.r.t. the parameters (rows x, y), or `None` on the axis.
#[inline]
fn residual(s: &Sample, p: &Params, f: [f64; 2]) -> Option<([f64; 2], [[f64; NP]; 2])> {
    let cu = p.cu();
    let cd = p.cd();
    let a = (s.u[0] - cu[0]) / f[0];
    let b = (s.u[1] - cu[1]) / f[1];
    let r = (a * a + b * b).sqrt();
    if r < MIN_R {
        return None;
    }
    let theta = r.atan();
    // p(θ), p'(θ) and the powers θ^i.
    let mut pow = [0.0; FIT_COEFFS];
    let (mut rho, mut drho, mut t) = (0.0, 0.0, 1.0);
    for (i, k) in p.k().iter().enumerate() {
        drho += (i + 1) as f64 * k * t;
        t *= theta;
        pow[i] = t;
        rho += k * t;
    }
    let g = rho / r;
    let dg = (drho / (1.0 + r * r) - g) / r;
    let res = [s.d[0] - (cd[0] + g * a), s.d[1] - (cd[1] + g * b)];
    // Jacobian of the prediction; the residual's is its negative.
    let mut j = [[0.0; NP]; 2];
    for i in 0..FIT_COEFFS {
        j[0][i] = pow[i] / r * a;
        j[1][i] = pow[i] / r * b;
    }
    j[0][FIT_COEFFS] = 1.0;
    j[1][FIT_COEFFS + 1] = 1.0;
    // ∂pred/∂a, ∂pred/∂b, then ∂a/∂cu_x = −1/f_x, ∂b/∂cu_y = −1/f_y.
    let (pxa, pxb) = (g + a * dg * a / r, a * dg * b / r);
    let (pya, pyb) = (b * dg * a / r, g + b * dg * b / r);
    j[0][FIT_COEFFS + 2] = -pxa / f[0];
    j[0][FIT_COEFFS + 3] = -pxb / f[1];
    j[1][FIT_COEFFS + 2] = -pya / f[0];
    j[1][FIT_COEFFS + 3] = -pyb / f[1];
    Some((res, j))
}

/// Sum of squared residuals, `JᵀJ` and `Jᵀr` (with J the prediction's Jacobian) over all samples.
fn normal_equations(samples: &[Sample], p: &Params, f: [f64; 2]) -> (f64, Mat, Vect) {
    samples
        .par_chunks(8192)
        .map(|chunk| {
            let (mut cost, mut jtj, mut jtr) = (0.0, Mat::zeros(), Vect::zeros());
            for s in chunk {
                if let Some((res, j)) = residual(s, p, f) {
                    for (rk, jk) in res.iter().zip(&j) {
                        let jv = Vect::from_column_slice(jk);
                        cost += rk * rk;
                        jtj.ger(1.0, &jv, &jv, 1.0);
                        jtr.axpy(*rk, &jv, 1.0);
                    }
                }
            }
            (cost, jtj, jtr)
        })
        .reduce(|| (0.0, Mat::zeros(), Vect::zeros()), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2))
}

/// Linear least squares of `ρ = Σ k_i θ^i` (the radial formulation of `docs/conventions.md` §2) for the initial `k`.
fn initial_coeffs(samples: &[Sample], cd: [f64; 2], cu: [f64; 2], f: [f64; 2]) -> Result<Vec<f64>> {
    let mut ata = DMatrix::<f64>::zeros(FIT_COEFFS, FIT_COEFFS);
    let mut atb = DVector::<f64>::zeros(FIT_COEFFS);
    for s in samples {
        let (a, b) = ((s.u[0] - cu[0]) / f[0], (s.u[1] - cu[1]) / f[1]);
        let theta = (a * a + b * b).sqrt().atan();
        let rho = ((s.d[0] - cd[0]).powi(2) + (s.d[1] - cd[1]).powi(2)).sqrt();
        let row: Vec<f64> = (1..=FIT_COEFFS as i32).map(|i| theta.powi(i)).collect();
        for i in 0..FIT_COEFFS {
            atb[i] += row[i] * rho;
            for j in 0..FIT_COEFFS {
                ata[(i, j)] += row[i] * row[j];
            }
        }
    }
    let sol =
        ata.lu().solve(&atb).ok_or_else(|| anyhow!("initial linear fit is singular (too few distinct θ)"))?;
    Ok(sol.iter().copied().collect())
}

/// Fit `k1..k4` and both principal points to the LUT of `model`. The result is a fisheye camera of
/// the LUT's size with aspect ratio 1, principal point = the fitted distorted one.
///
/// Errors when too few finite entries exist, when the fitted polynomial is not invertible (`k1 ≤ 0`)
/// or not monotone over the θ range the data covers.
pub fn fit_lut(model: &RobotCarModel) -> Result<(FisheyeCamera, FitReport)> {
    let lut = &model.lut;
    let [w, h] = lut.size;
    let f = model.pinhole.focal;
    let samples: Vec<Sample> = (0..h)
        .flat_map(|row| (0..w).map(move |col| (col, row)))
        .map(|(col, row)| Sample { u: [col as f64, row as f64], d: lut.at(col, row) })
        .filter(|s| s.d[0].is_finite() && s.d[1].is_finite())
        .collect();
    if samples.len() < 4 * NP {
        bail!("LUT of `{}`: only {} finite entries, too few to fit", model.name, samples.len());
    }
    let cu0 = model.pinhole.principal_point;
    // The documented start (`docs/conventions.md` §3): the LUT interpolated at the principal point, else the nearest finite entry.
    let cd0 = lut.interpolate(cu0).unwrap_or_else(|| {
        let d2 = |s: &Sample| (s.u[0] - cu0[0]).powi(2) + (s.u[1] - cu0[1]).powi(2);
        samples.iter().min_by(|a, b| d2(a).total_cmp(&d2(b))).expect("samples is not empty").d
    });
    let k0 = initial_coeffs(&samples, cd0, cu0, f)?;
    let mut params = Params([0.0; NP]);
    params.0[..FIT_COEFFS].copy_from_slice(&k0);
    params.0[FIT_COEFFS..].copy_from_slice(&[cd0[0], cd0[1], cu0[0], cu0[1]]);

    // Levenberg–Marquardt with Marquardt's diagonal scaling.
    let (mut cost, mut jtj, mut jtr) = normal_equations(&samples, &params, f);
    let mut lambda = 1e-6;
    let mut iterations = 0;
    for _ in 0..100 {
        iterations += 1;
        let mut a = jtj;
        for i in 0..NP {
            a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
        }
        let Some(step) = a.cholesky().map(|c| c.solve(&jtr)) else {
            lambda *= 10.0;
            continue;
        };
        let mut trial = params;
        for i in 0..NP {
            trial.0[i] += step[i];
        }
        let (c2, jtj2, jtr2) = normal_equations(&samples, &trial, f);
        if c2 <= cost {
            let converged = cost - c2 <= 1e-12 * cost || step.norm() <= 1e-12;
            (params, cost, jtj, jtr) = (trial, c2, jtj2, jtr2);
            lambda = (lambda * 0.1).max(1e-12);
            if converged {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
        }
    }

    // Residual statistics and θ range at the solution.
    let (mut sum2, mut max, mut used) = (0.0f64, 0.0f64, 0usize);
    let (mut tlo, mut thi) = (f64::INFINITY, 0.0f64);
    for s in &samples {
        if let Some((res, _)) = residual(s, &params, f) {
            let e2 = res[0] * res[0] + res[1] * res[1];
            sum2 += e2;
            max = max.max(e2.sqrt());
            used += 1;
            let cu = params.cu();
            let (a, b) = ((s.u[0] - cu[0]) / f[0], (s.u[1] - cu[1]) / f[1]);
            let t = (a * a + b * b).sqrt().atan();
            tlo = tlo.min(t);
            thi = thi.max(t);
        }
    }
    let coeffs = params.k().to_vec();
    let cam = FisheyeCamera::new(&coeffs, params.cd(), 1.0, lut.size)
        .with_context(|| format!("fitted polynomial of `{}` (k = {coeffs:?})", model.name))?;
    if cam.theta_max() < thi {
        bail!(
            "fitted polynomial of `{}` (k = {coeffs:?}) is not monotone over the data: p'(θ) = 0 at θ = {:.4} rad, \
             the LUT reaches θ = {thi:.4} rad",
            model.name,
            cam.theta_max()
        );
    }
    let dist = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let report = FitReport {
        camera: model.name.clone(),
        coefficients: coeffs,
        entries_used: used,
        rms_px: (sum2 / used as f64).sqrt(),
        max_px: max,
        theta_range_rad: [tlo, thi],
        theta_range_deg: [tlo.to_degrees(), thi.to_degrees()],
        theta_max_rad: cam.theta_max(),
        distorted_principal_point_initial: cd0,
        distorted_principal_point: params.cd(),
        distorted_principal_point_shift_px: dist(cd0, params.cd()),
        undistorted_principal_point_initial: cu0,
        undistorted_principal_point: params.cu(),
        undistorted_principal_point_shift_px: dist(cu0, params.cu()),
        iterations,
    };
    Ok((cam, report))
}
