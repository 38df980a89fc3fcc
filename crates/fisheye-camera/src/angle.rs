//! The incidence angle `θ = atan2(χ, z)` of a ray (`χ = √(x² + y²) ≥ 0`), without a libm call.
//!
//! Projection spends most of its time there: building a 2000-warp LUT bank projects 2.6·10⁸ points.
//! This is Cephes' `atan` (Moshier): the ratio `a = min(χ, |z|)/max(χ, |z|) ∈ [0, 1]`, reduced to
//! `|a'| ≤ 0.66` by `a' = (a − 1)/(a + 1)` (adding π/4) when `a > 0.66`, then the rational
//! approximation `atan(a') = a' + a'·s·P(s)/Q(s)` (`s = a'²`, P of degree 4, Q monic of degree 5)
//! and the octant folds `π/2 − ·` and `π − ·`, each constant with its low-order correction. Absolute
//! error ≤ 1e-15 rad against libm (tested); straight-line code the compiler can keep in registers.

// The published coefficients, digit for digit (more than f64 holds).
#[allow(clippy::excessive_precision)]
const P: [f64; 5] = [
    -8.750608600031904122785e-1,
    -1.615753718733365076637e1,
    -7.500855792314704667340e1,
    -1.228866684490136173410e2,
    -6.485021904942025371773e1,
];
#[allow(clippy::excessive_precision)]
const Q: [f64; 5] = [
    2.485846490142306297962e1,
    1.650270098316988542046e2,
    4.328810604912902668951e2,
    4.853903996359136964868e2,
    1.945506571482613964425e2,
];
/// `π/2 − fl(π/2)`: what the f64 constant lacks.
#[allow(clippy::excessive_precision)]
const PIO2_LO: f64 = 6.123233995736765886130e-17;

/// `atan(a)` for `a ∈ [0, 1]`.
#[inline(always)]
fn atan_unit(a: f64) -> f64 {
    let reduce = a > 0.66;
    let x = if reduce { (a - 1.0) / (a + 1.0) } else { a };
    let s = x * x;
    let p = (((P[0] * s + P[1]) * s + P[2]) * s + P[3]) * s + P[4];
    let q = ((((s + Q[0]) * s + Q[1]) * s + Q[2]) * s + Q[3]) * s + Q[4];
    let r = x * (s * p / q) + x;
    if reduce {
        std::f64::consts::FRAC_PI_4 + (r + 0.5 * PIO2_LO)
    } else {
        r
    }
}

/// `atan2(chi, z)` in `[0, π]` for `chi ≥ 0`: 0 on the axis in front (`chi = 0 < z`), π behind it.
/// NaN when both are zero or either is NaN; non-finite input gives no meaningful angle.
#[inline(always)]
pub fn incidence_angle(chi: f64, z: f64) -> f64 {
    debug_assert!(!(chi < 0.0));
    let az = z.abs();
    let steep = chi > az; // θ in (π/4, 3π/4): fold about π/2
    let (num, den) = if steep { (az, chi) } else { (chi, az) };
    let t = atan_unit(num / den);
    let t = if steep { (std::f64::consts::FRAC_PI_2 - t) + PIO2_LO } else { t };
    if z < 0.0 {
        (std::f64::consts::PI - t) + 2.0 * PIO2_LO
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against libm's atan2 over every octant, the folds, tiny and huge ratios.
    #[test]
    fn matches_libm_atan2_within_1e_15() {
        let mut worst = 0f64;
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut check = |chi: f64, z: f64| {
            let e = (incidence_angle(chi, z) - chi.atan2(z)).abs();
            assert!(
                e <= 1e-15,
                "atan2({chi}, {z}): {} vs {} (error {e:e})",
                incidence_angle(chi, z),
                chi.atan2(z)
            );
            worst = worst.max(e);
        };
        for _ in 0..200_000 {
            let (chi, z) = (next() * 3.0, next() * 6.0 - 3.0);
            check(chi, z);
            // scale does not matter; ratios near the fold points and the 0.66 switch
            check(chi * 1e-200, z * 1e-200);
            let theta = next() * std::f64::consts::PI;
            check(theta.sin(), theta.cos());
        }
        for a in [0.0, 0.66, 0.66 + 1e-16, 1.0 - 1e-16, 1.0, 1.0 + 1e-16, 1e-300, 1e300] {
            check(a, 1.0);
            check(1.0, a);
            check(a, -1.0);
            check(1.0, -a);
        }
        check(1.0, 0.0);
        check(1.0, -0.0);
        assert!(worst > 0.0, "a test that compares nothing");
    }
}
