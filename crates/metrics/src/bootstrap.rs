//! Paired bootstrap intervals for the difference between two methods evaluated on the same pairs:
//! the mean over pairs of `a − b` (pairs where either value is undefined left out) and its
//! percentile interval from resampling the pairs with replacement (Efron's percentile bootstrap,
//! a seeded ChaCha8 stream, so the same inputs give the same interval).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// The mean difference `a − b` over the pairs both define, and its bootstrap interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DifferenceInterval {
    /// Mean of the per-pair differences.
    pub mean: f64,
    /// Lower and upper ends of the `level` percentile interval.
    pub low: f64,
    pub high: f64,
    /// Confidence level, e.g. 0.95.
    pub level: f64,
    /// Pairs both methods define.
    pub pairs: usize,
    pub resamples: usize,
}

impl DifferenceInterval {
    /// The interval lies entirely above zero (`a` better where higher is better).
    pub fn above_zero(&self) -> bool {
        self.low > 0.0
    }
}

/// Percentile bootstrap of the mean of `a[i] − b[i]` over the `i` where both are `Some`;
/// `None` when no pair has both. `level` ∈ (0, 1), `resamples` ≥ 1.
pub fn paired_difference(
    a: &[Option<f64>],
    b: &[Option<f64>],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Option<DifferenceInterval> {
    assert_eq!(a.len(), b.len(), "paired values need one value per pair on each side");
    assert!(level > 0.0 && level < 1.0 && resamples >= 1);
    let d: Vec<f64> = a.iter().zip(b).filter_map(|(x, y)| Some((*x)? - (*y)?)).collect();
    let n = d.len();
    if n == 0 {
        return None;
    }
    let mean = d.iter().sum::<f64>() / n as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means: Vec<f64> =
        (0..resamples).map(|_| (0..n).map(|_| d[rng.random_range(0..n)]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    let tail = (1.0 - level) / 2.0;
    let at = |q: f64| means[((q * resamples as f64).floor() as usize).min(resamples - 1)];
    Some(DifferenceInterval { mean, low: at(tail), high: at(1.0 - tail), level, pairs: n, resamples })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn some(v: &[f64]) -> Vec<Option<f64>> {
        v.iter().copied().map(Some).collect()
    }

    #[test]
    fn a_constant_difference_has_a_zero_width_interval() {
        let a = some(&[0.5, 0.7, 0.9, 0.2]);
        let b = some(&[0.4, 0.6, 0.8, 0.1]);
        let d = paired_difference(&a, &b, 500, 0.95, 1).unwrap();
        assert!((d.mean - 0.1).abs() < 1e-12 && (d.low - 0.1).abs() < 1e-12 && (d.high - 0.1).abs() < 1e-12);
        assert_eq!((d.pairs, d.resamples), (4, 500));
    }

    #[test]
    fn undefined_pairs_are_left_out_and_order_flips_the_sign() {
        let a = vec![Some(1.0), None, Some(3.0), Some(0.0)];
        let b = vec![Some(0.0), Some(5.0), None, Some(2.0)];
        let d = paired_difference(&a, &b, 200, 0.9, 3).unwrap();
        assert_eq!(d.pairs, 2);
        assert!((d.mean - (-0.5)).abs() < 1e-12, "(1 − 0 + 0 − 2) / 2");
        let r = paired_difference(&b, &a, 200, 0.9, 3).unwrap();
        assert!((r.mean + d.mean).abs() < 1e-12);
        assert!((r.low + d.high).abs() < 1e-12 && (r.high + d.low).abs() < 1e-12, "same resamples");
        assert!(paired_difference(&[None], &[Some(1.0)], 10, 0.95, 0).is_none());
    }

    #[test]
    fn the_interval_matches_the_normal_approximation_for_many_pairs() {
        // differences uniform on a symmetric grid around 0.05: σ of the grid known in closed form
        let n = 400usize;
        let d: Vec<f64> = (0..n).map(|i| 0.05 + (i as f64 / (n - 1) as f64 - 0.5)).collect();
        let mean = d.iter().sum::<f64>() / n as f64;
        let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let half = 1.959_964 * (var / n as f64).sqrt();
        let zeros = vec![Some(0.0); n];
        let got = paired_difference(&some(&d), &zeros, 4000, 0.95, 11).unwrap();
        assert!((got.mean - 0.05).abs() < 1e-12);
        let (lo, hi) = (got.mean - got.low, got.high - got.mean);
        for side in [lo, hi] {
            assert!((side - half).abs() < 0.12 * half, "half-width {side} vs normal {half}");
        }
        assert!(got.above_zero() == (got.low > 0.0));
        // deterministic for a seed
        assert_eq!(got, paired_difference(&some(&d), &zeros, 4000, 0.95, 11).unwrap());
    }
}
