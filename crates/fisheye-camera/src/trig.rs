//! `sin θ` and `cos θ` together for `θ ∈ [0, π]`, inlined: the unprojection's ray needs both, and
//! two calls into the C maths library cost more than the whole root solve.

use std::f64::consts::FRAC_PI_2;

/// π/2 split in two doubles (Cody–Waite): `PIO2_HI + PIO2_LO` is π/2 to ~1e-33.
const PIO2_HI: f64 = FRAC_PI_2;
const PIO2_LO: f64 = 6.123_233_995_736_766e-17;

/// `(sin θ, cos θ)` for `θ ∈ [0, π]` (outside that range: falls back to the standard library).
///
/// Reduces by the nearest multiple of π/2 to `|r| ≤ π/4`, then sums the Taylor series of `sin r`
/// (to `r¹⁷`) and `cos r` (to `r¹⁸`), whose truncation error there is below 1e-19. Absolute error is
/// a few units in the last place.
#[inline]
pub fn sin_cos_0_pi(theta: f64) -> (f64, f64) {
    if !(0.0..=std::f64::consts::PI).contains(&theta) {
        return theta.sin_cos();
    }
    let k = (theta * (1.0 / FRAC_PI_2) + 0.5).floor();
    let r = (theta - k * PIO2_HI) - k * PIO2_LO;
    let r2 = r * r;
    // Horner in r² with the coefficients ±1/n!.
    let s = r
        * (1.0
            + r2 * (-1.0 / 6.0
                + r2 * (1.0 / 120.0
                    + r2 * (-1.0 / 5040.0
                        + r2 * (1.0 / 362_880.0
                            + r2 * (-1.0 / 39_916_800.0
                                + r2 * (1.0 / 6_227_020_800.0
                                    + r2 * (-1.0 / 1_307_674_368_000.0
                                        + r2 * (1.0 / 355_687_428_096_000.0)))))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0
                        + r2 * (-1.0 / 3_628_800.0
                            + r2 * (1.0 / 479_001_600.0
                                + r2 * (-1.0 / 87_178_291_200.0
                                    + r2 * (1.0 / 20_922_789_888_000.0
                                        + r2 * (-1.0 / 6_402_373_705_728_000.0)))))))));
    match k as u8 {
        0 => (s, c),
        1 => (c, -s),
        _ => (-s, -c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_std_on_0_pi() {
        let n = 1_000_000;
        let mut worst: f64 = 0.0;
        for i in 0..=n {
            let t = std::f64::consts::PI * i as f64 / n as f64;
            let (s, c) = sin_cos_0_pi(t);
            worst = worst.max((s - t.sin()).abs()).max((c - t.cos()).abs());
        }
        assert!(worst < 5e-16, "worst abs error {worst:e}");
        // Quadrant boundaries and ends.
        for t in [0.0, FRAC_PI_2, std::f64::consts::FRAC_PI_4, 3.0 * std::f64::consts::FRAC_PI_4] {
            let (s, c) = sin_cos_0_pi(t);
            assert!((s - t.sin()).abs() < 3e-16 && (c - t.cos()).abs() < 3e-16, "{t}");
        }
        assert_eq!(sin_cos_0_pi(-1.0), (-1f64).sin_cos());
    }
}
