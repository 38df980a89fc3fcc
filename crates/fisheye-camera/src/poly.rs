//! The radial polynomial `ρ = p(θ) = Σ_{i=1..n} k_i θ^i` (no constant term) and its exact inverse.

use anyhow::{bail, Result};

/// Maximum number of coefficients accepted (SPEC §2: n = 4 by default, up to 6).
pub const MAX_COEFFS: usize = 6;

/// A radial polynomial with its invertible range `[0, θ_max]`.
///
/// `θ` in radians, `ρ` in pixels (distance from the principal point, x-direction units).
#[derive(Clone, Debug, PartialEq)]
pub struct RadialPoly {
    /// `k1..kn`: `coeffs[i]` multiplies `θ^(i+1)`.
    coeffs: Vec<f64>,
    theta_max: f64,
    rho_max: f64,
}

impl RadialPoly {
    /// Build the polynomial and find `θ_max` = the first zero of `p'(θ)` in `(0, π]` (π if none).
    ///
    /// Errors when a coefficient is not finite, when there are 0 or more than 6 coefficients, or when
    /// the polynomial is not invertible at all (`p'(0) = k1 ≤ 0`).
    pub fn new(coeffs: &[f64]) -> Result<Self> {
        if coeffs.is_empty() || coeffs.len() > MAX_COEFFS {
            bail!("radial polynomial needs 1..={MAX_COEFFS} coefficients, got {}", coeffs.len());
        }
        if let Some(i) = coeffs.iter().position(|c| !c.is_finite()) {
            bail!("coefficient k{} is not finite ({})", i + 1, coeffs[i]);
        }
        if coeffs[0] <= 0.0 {
            bail!("coefficient k1 = {} must be > 0: p(θ) is not increasing at θ = 0, so the model is not invertible", coeffs[0]);
        }
        let mut p = RadialPoly { coeffs: coeffs.to_vec(), theta_max: std::f64::consts::PI, rho_max: 0.0 };
        p.theta_max = p.first_derivative_zero();
        p.rho_max = p.eval(p.theta_max);
        if !(p.rho_max > 0.0) {
            bail!("p(θ_max) = {} is not positive: the model is not invertible", p.rho_max);
        }
        Ok(p)
    }

    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// The end of the invertible range (radians).
    pub fn theta_max(&self) -> f64 {
        self.theta_max
    }

    /// `p(θ_max)`: the largest radius (pixels) that can be unprojected.
    pub fn rho_max(&self) -> f64 {
        self.rho_max
    }

    /// `p(θ)`, Horner's scheme.
    #[inline]
    pub fn eval(&self, theta: f64) -> f64 {
        let mut acc = 0.0;
        for &k in self.coeffs.iter().rev() {
            acc = acc * theta + k;
        }
        acc * theta
    }

    /// `p'(θ)`.
    #[inline]
    pub fn deriv(&self, theta: f64) -> f64 {
        let mut acc = 0.0;
        for (i, &k) in self.coeffs.iter().enumerate().rev() {
            acc = acc * theta + (i + 1) as f64 * k;
        }
        acc
    }

    /// `(p(θ), p'(θ))` in one pass.
    #[inline]
    pub fn eval_with_deriv(&self, theta: f64) -> (f64, f64) {
        // p(θ) = θ q(θ), q = Σ k_i θ^(i-1); p' = q + θ q'.
        let mut q = 0.0;
        let mut dq = 0.0;
        for &k in self.coeffs.iter().rev() {
            dq = dq * theta + q;
            q = q * theta + k;
        }
        (q * theta, q + theta * dq)
    }

    fn first_derivative_zero(&self) -> f64 {
        use std::f64::consts::PI;
        // Scan for the first sign change of p' (p'(0) = k1 > 0), then bisect.
        const STEPS: usize = 4096;
        let mut prev = 0.0;
        for i in 1..=STEPS {
            let t = PI * i as f64 / STEPS as f64;
            if self.deriv(t) <= 0.0 {
                let (mut lo, mut hi) = (prev, t);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if self.deriv(mid) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                    if hi - lo <= 1e-15 {
                        break;
                    }
                }
                return lo;
            }
            prev = t;
        }
        PI
    }

    /// The smallest `θ ∈ [0, θ_max]` with `p(θ) = ρ`, or `None` when `ρ > p(θ_max)` or `ρ` is not finite.
    ///
    /// Safeguarded Newton iteration on the bracket `[0, θ_max]` (p is strictly increasing there), to
    /// `|p(θ) − ρ| ≤ 1e-12·ρ` or machine precision.
    pub fn inverse(&self, rho: f64) -> Option<f64> {
        if !(rho >= 0.0) || rho > self.rho_max {
            return None;
        }
        if rho == 0.0 {
            return Some(0.0);
        }
        let (mut lo, mut hi) = (0.0, self.theta_max);
        let mut t = (rho / self.coeffs[0]).min(self.theta_max);
        for _ in 0..100 {
            let (f, df) = self.eval_with_deriv(t);
            let r = f - rho;
            if r.abs() <= 1e-13 * rho {
                return Some(t);
            }
            if r > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let mut next = t - r / df;
            if !(next > lo && next < hi) || !next.is_finite() {
                next = 0.5 * (lo + hi);
            }
            if (next - t).abs() <= 1e-16 * t.max(1e-300) {
                return Some(next);
            }
            t = next;
        }
        Some(t)
    }
}
