//! The radial polynomial `ρ = p(θ) = Σ_{i=1..n} k_i θ^i` (no constant term) and its exact inverse.
//!
//! The inverse `θ(ρ)` is the product's hot path (every pixel of every warp LUT goes through it), so it
//! runs in stages: a cubic Hermite table of `θ(ρ)` over `[0, ρ_max]` gives a guess accurate to
//! ~1e-15 rad, and evaluating `p` there checks the tolerance. When the check fails, one Newton step
//! follows, accepted when a rigorous bound on its residual meets the tolerance; where even that fails
//! (near a flat end of `p`, where `p'(θ_max) = 0`), a bracketed, safeguarded Newton iteration takes
//! over. The answer is never a guess.

use anyhow::{bail, Result};
use std::fmt;
use std::sync::Arc;

/// Maximum number of coefficients accepted (`docs/conventions.md` §2: n = 4 by default, up to 9, so
/// that the Kannala–Brandt polynomial `θ + k1θ³ + … + k4θ⁹` is one of them).
pub const MAX_COEFFS: usize = 9;

/// Relative residual `|p(θ) − ρ| / ρ` that [`RadialPoly::inverse`] guarantees.
///
/// The product's contract is 1e-9 (`docs/conventions.md` §2 / issue); the solver aims three orders tighter.
pub const INVERSE_REL_TOL: f64 = 1e-12;

/// Number of intervals of the `θ(ρ)` interpolation table.
const TABLE_INTERVALS: usize = 4096;

/// A radial polynomial with its invertible range `[0, θ_max]`.
///
/// `θ` in radians, `ρ` in pixels (distance from the principal point, x-direction units).
#[derive(Clone)]
pub struct RadialPoly {
    /// `k1..kn`: `coeffs[i]` multiplies `θ^(i+1)`.
    coeffs: Vec<f64>,
    /// The same coefficients padded with zeros to [`MAX_COEFFS`], for branch-free evaluation.
    padded: [f64; MAX_COEFFS],
    /// `i·k_i`, padded likewise: the coefficients of `p'`.
    deriv_coeffs: [f64; MAX_COEFFS],
    theta_max: f64,
    rho_max: f64,
    /// Upper bound of `|p''(θ)|` on `[0, θ_max]` (pixels / rad²), for the Newton residual bound.
    d2_bound: f64,
    /// Shared: clones of a camera are cheap.
    table: Arc<InverseTable>,
}

/// Everything else is derived from the coefficients.
impl PartialEq for RadialPoly {
    fn eq(&self, other: &Self) -> bool {
        self.coeffs == other.coeffs
    }
}

impl fmt::Debug for RadialPoly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RadialPoly")
            .field("coeffs", &self.coeffs)
            .field("theta_max", &self.theta_max)
            .field("rho_max", &self.rho_max)
            .finish_non_exhaustive()
    }
}

impl RadialPoly {
    /// Build the polynomial and find `θ_max` = the first zero of `p'(θ)` in `(0, π]` (π if none).
    ///
    /// Errors when a coefficient is not finite, when there are 0 or more than 9 coefficients, or when
    /// the polynomial is not invertible at all (`p'(0) = k1 ≤ 0`).
    /// Largest coefficient magnitude accepted (pixels per radianⁱ): real cameras are below 10⁴.
    pub const MAX_COEFF: f64 = 1e7;

    pub fn new(coeffs: &[f64]) -> Result<Self> {
        Self::with_table_range(coeffs, f64::INFINITY)
    }

    /// [`RadialPoly::new`] whose interpolation table covers only `[0, min(ρ_max, table_rho)]`: the
    /// radii an image actually has. A polynomial whose valid range reaches far beyond its image (a
    /// Kannala–Brandt `θ_d(π)` is often 100× the image's largest radius) would otherwise spend its
    /// table where no pixel is. Radii beyond the table are solved by the bracketed solver: still
    /// exact, only slower.
    pub fn with_table_range(coeffs: &[f64], table_rho: f64) -> Result<Self> {
        if coeffs.is_empty() || coeffs.len() > MAX_COEFFS {
            bail!("radial polynomial needs 1..={MAX_COEFFS} coefficients, got {}", coeffs.len());
        }
        if let Some(i) = coeffs.iter().position(|c| !c.is_finite()) {
            bail!("coefficient k{} is not finite ({})", i + 1, coeffs[i]);
        }
        if let Some(i) = coeffs.iter().position(|c| c.abs() > Self::MAX_COEFF) {
            bail!(
                "coefficient k{} = {:e} is beyond ±{:e}: no camera has it, and the polynomial overflows",
                i + 1,
                coeffs[i],
                Self::MAX_COEFF
            );
        }
        if coeffs[0] <= 0.0 {
            bail!(
                "coefficient k1 = {} must be > 0: p(θ) is not increasing at θ = 0, so the model is not invertible",
                coeffs[0]
            );
        }
        let mut padded = [0.0; MAX_COEFFS];
        padded[..coeffs.len()].copy_from_slice(coeffs);
        let mut p = RadialPoly {
            coeffs: coeffs.to_vec(),
            padded,
            deriv_coeffs: std::array::from_fn(|i| (i + 1) as f64 * padded[i]),
            theta_max: std::f64::consts::PI,
            rho_max: 0.0,
            d2_bound: 0.0,
            table: Arc::default(),
        };
        p.theta_max = p.first_derivative_zero();
        p.rho_max = p.eval(p.theta_max);
        if !(p.rho_max > 0.0 && p.rho_max.is_finite()) {
            bail!("p(θ_max) = {} is not positive and finite: the model is not invertible", p.rho_max);
        }
        // |p''(θ)| ≤ Σ i(i−1)|k_i| θ_max^(i−2) on [0, θ_max].
        p.d2_bound = coeffs
            .iter()
            .enumerate()
            .skip(1)
            .map(|(j, k)| {
                let i = (j + 1) as f64;
                i * (i - 1.0) * k.abs() * p.theta_max.powi(j as i32 - 1)
            })
            .sum();
        p.table = Arc::new(InverseTable::build(&p, p.rho_max.min(table_rho)));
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

    /// `p(θ)`. Estrin's scheme (short dependency chains: this is the hot path of unprojection):
    /// `p = θ·((k1 + k2θ) + θ²(k3 + k4θ) + θ⁴((k5 + k6θ) + θ²(k7 + k8θ)) + θ⁸k9)`. The zero
    /// coefficients past a polynomial's degree add exact zeros, so a degree-6 polynomial evaluates
    /// to the same bits as with a six-term scheme.
    #[inline]
    pub fn eval(&self, theta: f64) -> f64 {
        let k = &self.padded;
        let t2 = theta * theta;
        let t4 = t2 * t2;
        theta
            * ((k[0] + k[1] * theta)
                + t2 * (k[2] + k[3] * theta)
                + t4 * ((k[4] + k[5] * theta) + t2 * (k[6] + k[7] * theta))
                + (t4 * t4) * k[8])
    }

    /// `p'(θ) = Σ i·k_i θ^(i−1)`, Estrin's scheme.
    #[inline]
    pub fn deriv(&self, theta: f64) -> f64 {
        let d = &self.deriv_coeffs;
        let t2 = theta * theta;
        let t4 = t2 * t2;
        (d[0] + d[1] * theta)
            + t2 * (d[2] + d[3] * theta)
            + t4 * ((d[4] + d[5] * theta) + t2 * (d[6] + d[7] * theta))
            + (t4 * t4) * d[8]
    }

    /// `(p(θ), p'(θ))`.
    #[inline]
    pub fn eval_with_deriv(&self, theta: f64) -> (f64, f64) {
        (self.eval(theta), self.deriv(theta))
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
    /// `p` is strictly increasing on `[0, θ_max]`, so the root is unique there. The result satisfies
    /// `|p(θ) − ρ| ≤` [`INVERSE_REL_TOL`]`·ρ` (or is the closest double where `p` is flat).
    #[inline]
    pub fn inverse(&self, rho: f64) -> Option<f64> {
        if !(0.0..=self.rho_max).contains(&rho) {
            return None;
        }
        if rho == 0.0 {
            return Some(0.0);
        }
        if rho > self.table.rho_end {
            return Some(self.inverse_bracketed(rho, f64::NAN));
        }
        // The table alone is usually exact to the tolerance: verify by evaluating p.
        let guess = self.table.guess(rho);
        if (self.eval(guess) - rho).abs() <= INVERSE_REL_TOL * rho && guess >= 0.0 && guess <= self.theta_max
        {
            return Some(guess);
        }
        Some(self.refine(rho, guess))
    }

    /// The slow path of [`RadialPoly::inverse`]: one Newton step from the table's guess, accepted when
    /// the bound on its residual (Taylor: `p(θ) − ρ = ½ p''(ξ)·step²`) meets the tolerance, else the
    /// bracketed solver.
    #[cold]
    #[inline(never)]
    fn refine(&self, rho: f64, guess: f64) -> f64 {
        let (f, df) = self.eval_with_deriv(guess);
        let step = (f - rho) / df;
        let theta = guess - step;
        if 0.5 * self.d2_bound * step * step <= INVERSE_REL_TOL * rho
            && theta >= 0.0
            && theta <= self.theta_max
        {
            return theta;
        }
        self.inverse_bracketed(rho, guess)
    }

    /// The bracketed solver: Newton's iteration on `[0, θ_max]` with bisection whenever a step leaves
    /// the bracket, to `|p(θ) − ρ| ≤ 1e-13·ρ` or machine precision. `start` is any initial guess.
    /// Requires `0 < ρ ≤ ρ_max`.
    pub fn inverse_bracketed(&self, rho: f64, start: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, self.theta_max);
        let mut t = if start > lo && start < hi { start } else { (rho / self.coeffs[0]).min(hi) };
        for _ in 0..200 {
            let (f, df) = self.eval_with_deriv(t);
            let r = f - rho;
            if r.abs() <= 1e-13 * rho {
                return t;
            }
            if r > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let mut next = t - r / df;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - t).abs() <= 1e-16 * t.max(1e-300) {
                return next;
            }
            t = next;
        }
        t
    }
}

/// Piecewise-cubic (Hermite) interpolant of `θ(ρ)` on `TABLE_INTERVALS` uniform intervals of
/// `[0, ρ_max]`: per interval, the coefficients of `θ(ρ_i + s·h)` as a cubic in `s ∈ [0, 1]`.
#[derive(Default)]
struct InverseTable {
    /// `1 / h`, the reciprocal interval width (1 / pixels).
    inv_h: f64,
    cubics: Vec<[f64; 4]>,
    /// The table's last radius (pixels): `ρ_max` unless limited.
    rho_end: f64,
}

impl InverseTable {
    fn build(p: &RadialPoly, rho_end: f64) -> Self {
        let n = TABLE_INTERVALS;
        let h = rho_end / n as f64;
        // Node values θ_i (exact) and scaled slopes h·dθ/dρ = h / p'(θ_i).
        let nodes: Vec<(f64, f64)> = (0..=n)
            .map(|i| {
                let theta = if i == 0 {
                    0.0
                } else if i == n && rho_end == p.rho_max {
                    p.theta_max
                } else {
                    p.inverse_bracketed(h * i as f64, f64::NAN)
                };
                (theta, h / p.deriv(theta))
            })
            .collect();
        let cubics = nodes
            .windows(2)
            .map(|w| {
                let ((t0, m0), (t1, m1)) = (w[0], w[1]);
                // Hermite basis rewritten in powers of s.
                [t0, m0, 3.0 * (t1 - t0) - 2.0 * m0 - m1, 2.0 * (t0 - t1) + m0 + m1]
            })
            .collect();
        InverseTable { inv_h: 1.0 / h, cubics, rho_end }
    }

    /// Interpolated `θ(ρ)` for `0 ≤ ρ ≤ ρ_max` (may be NaN in an interval touching a flat end of `p`).
    #[inline]
    fn guess(&self, rho: f64) -> f64 {
        let x = rho * self.inv_h;
        let i = (x as usize).min(self.cubics.len() - 1);
        let s = x - i as f64;
        let c = &self.cubics[i];
        (c[0] + s * c[1]) + (s * s) * (c[2] + s * c[3])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A polynomial whose derivative vanishes inside (0, π): p' = 1 − θ²  → θ_max = 1, ρ_max = 2/3.
    fn flat_end() -> RadialPoly {
        RadialPoly::new(&[300.0, 0.0, -100.0]).unwrap()
    }

    #[test]
    fn theta_max_is_first_zero_of_derivative() {
        let p = flat_end();
        assert!((p.theta_max() - 1.0).abs() < 1e-12, "{}", p.theta_max());
        assert!((p.rho_max() - 200.0).abs() < 1e-9);
        let mono = RadialPoly::new(&[300.0, -10.0, 20.0]).unwrap();
        assert_eq!(mono.theta_max(), std::f64::consts::PI);
    }

    #[test]
    fn rejects_non_invertible() {
        assert!(RadialPoly::new(&[0.0, 1.0]).is_err());
        assert!(RadialPoly::new(&[-3.0, 1.0]).is_err());
        assert!(RadialPoly::new(&[]).is_err());
        assert!(RadialPoly::new(&[1.0; 10]).is_err());
        let e = RadialPoly::new(&[1.0, f64::NAN]).unwrap_err().to_string();
        assert!(e.contains("k2"), "{e}");
    }

    #[test]
    fn inverse_meets_tolerance_everywhere_including_flat_end() {
        for p in [flat_end(), RadialPoly::new(&[330.0, -25.0, 40.0, -6.0]).unwrap()] {
            let n = 200_000;
            for i in 0..=n {
                let rho = p.rho_max() * i as f64 / n as f64;
                let t = p.inverse(rho).unwrap();
                assert!((0.0..=p.theta_max()).contains(&t));
                let r = (p.eval(t) - rho).abs();
                assert!(r <= 1e-9 * rho.max(1e-300) || rho == 0.0, "rho {rho}: residual {r}");
            }
            assert_eq!(p.inverse(p.rho_max() * (1.0 + 1e-12)), None);
            assert_eq!(p.inverse(f64::NAN), None);
            assert_eq!(p.inverse(-1.0), None);
        }
    }

    #[test]
    fn inverse_matches_hand_computed_linear_and_cubic() {
        // p(θ) = 2θ  → θ = ρ/2.
        let lin = RadialPoly::new(&[2.0]).unwrap();
        assert!((lin.inverse(1.5).unwrap() - 0.75).abs() < 1e-15);
        // p(θ) = θ + θ³: p(1) = 2, p(0.5) = 0.625.
        let cub = RadialPoly::new(&[1.0, 0.0, 1.0]).unwrap();
        assert!((cub.inverse(2.0).unwrap() - 1.0).abs() < 1e-12);
        assert!((cub.inverse(0.625).unwrap() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let p = RadialPoly::new(&[330.0, -25.0, 40.0, -6.0, 0.5, -0.1]).unwrap();
        for &t in &[0.1, 0.7, 1.3, 2.9] {
            let fd = (p.eval(t + 1e-6) - p.eval(t - 1e-6)) / 2e-6;
            let (f, d) = p.eval_with_deriv(t);
            assert!((d - fd).abs() < 1e-5, "{d} vs {fd}");
            assert_eq!(f, p.eval(t));
        }
    }

    #[test]
    fn table_guess_is_within_1e_13_rad_of_the_root() {
        let p = RadialPoly::new(&[355.0, -29.7, 47.7, -7.95]).unwrap();
        let n = 100_000;
        for i in 1..n {
            let rho = p.rho_max() * i as f64 / n as f64;
            let g = p.table.guess(rho);
            let exact = p.inverse_bracketed(rho, g);
            assert!((g - exact).abs() < 1e-13, "rho {rho}: guess {g}, root {exact}");
        }
    }

    /// Seeded random polynomials (some with a flat end inside (0, π)) and random radii.
    #[test]
    fn inverse_property_random_polynomials() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut flat_ends = 0;
        for _ in 0..200 {
            let n = rng.random_range(1..=MAX_COEFFS);
            let mut k: Vec<f64> =
                (0..n).map(|i| rng.random_range(-1.0..1.0) * 300.0 / (i + 1) as f64).collect();
            k[0] = rng.random_range(50.0..600.0);
            let p = RadialPoly::new(&k).unwrap();
            flat_ends += (p.theta_max() < std::f64::consts::PI) as usize;
            for _ in 0..2000 {
                let rho = rng.random_range(0.0..=p.rho_max());
                let t = p.inverse(rho).unwrap();
                assert!((0.0..=p.theta_max()).contains(&t), "{k:?} rho {rho}");
                let r = (p.eval(t) - rho).abs();
                assert!(r <= 1e-9 * rho || (rho == 0.0 && t == 0.0), "{k:?} rho {rho}: residual {r:e}");
            }
        }
        assert!(flat_ends > 20, "only {flat_ends} polynomials with θ_max < π");
    }
}
