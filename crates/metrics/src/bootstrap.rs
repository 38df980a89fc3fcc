//! Paired bootstrap intervals for the difference between two methods evaluated on the same pairs:
//! the mean over pairs of `a − b` (pairs where either value is undefined left out) and its
//! percentile interval (Efron's percentile bootstrap, a seeded ChaCha8 stream, so the same inputs
//! give the same interval), resampling either the pairs ([`paired_difference`]) or what the pairs
//! were made from — the source photographs, the sequences ([`clustered_difference`]).
//!
//! Pairs made from the same photograph are not independent: a bootstrap over pairs then treats 300
//! pairs from 11 photographs as 300 independent draws, and its interval is too narrow for a claim
//! about other photographs. The clustered bootstrap resamples the clusters instead.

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
    /// What was resampled: `pairs`, `clusters` (each pair in one cluster: whole clusters drawn
    /// with replacement) or `clusters and pairs` (pairs in several clusters: both drawn, see
    /// [`clustered_difference`]).
    pub resampled: &'static str,
    /// Clusters among the pairs both methods define (the pairs themselves for `pairs`).
    pub clusters: usize,
}

impl DifferenceInterval {
    /// The interval lies entirely above zero (`a` better where higher is better), from at least
    /// two clusters (one cluster's resamples all repeat it: no interval at all).
    pub fn above_zero(&self) -> bool {
        self.clusters >= 2 && self.low > 0.0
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
    let means: Vec<f64> =
        (0..resamples).map(|_| (0..n).map(|_| d[rng.random_range(0..n)]).sum::<f64>() / n as f64).collect();
    let (low, high) = percentile_interval(means, level);
    Some(DifferenceInterval { mean, low, high, level, pairs: n, resamples, resampled: "pairs", clusters: n })
}

/// The `level` percentile interval of the bootstrap means.
fn percentile_interval(mut means: Vec<f64>, level: f64) -> (f64, f64) {
    let r = means.len();
    means.sort_by(f64::total_cmp);
    let tail = (1.0 - level) / 2.0;
    let at = |q: f64| means[((q * r as f64).floor() as usize).min(r - 1)];
    (at(tail), at(1.0 - tail))
}

/// Percentile bootstrap of the mean of `a[i] − b[i]` that resamples the pairs' clusters — the
/// source photographs a pair was made from, an HPatches sequence — rather than the pairs.
/// `clusters[i]` names the clusters of pair `i` (an empty list: the pair is its own cluster).
///
/// - When every pair is in exactly one cluster (a partition), each resample draws as many clusters
///   as there are, with replacement, and keeps all the pairs of each drawn cluster: the cluster
///   bootstrap. Pairs that agree within a cluster then give exactly the interval of the
///   cluster-level values (weighted by cluster size).
/// - When a pair is in several clusters (a rendered scene textured with several photographs),
///   clusters and pairs are crossed, and each resample draws both, as the pigeonhole bootstrap
///   does for crossed designs (Owen 2007): multiplicities `m_c` for the clusters and `n_i` for the
///   pairs, each by drawing as many as there are with replacement; pair `i` weighs
///   `n_i · mean_{c ∈ clusters[i]} m_c`. It is mildly conservative (wider than the truth), never
///   narrower than the pair bootstrap's spread from the pairs alone.
///
/// `None` when no pair has both values. `level` ∈ (0, 1), `resamples` ≥ 1.
pub fn clustered_difference(
    a: &[Option<f64>],
    b: &[Option<f64>],
    clusters: &[Vec<String>],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Option<DifferenceInterval> {
    assert!(a.len() == b.len() && a.len() == clusters.len(), "one value and one cluster list per pair");
    assert!(level > 0.0 && level < 1.0 && resamples >= 1);
    let (d, names): (Vec<f64>, Vec<Vec<String>>) = (0..a.len())
        .filter_map(|i| {
            let v = a[i]? - b[i]?;
            let own = || vec![format!("pair {i}")];
            Some((v, if clusters[i].is_empty() { own() } else { clusters[i].clone() }))
        })
        .unzip();
    let n = d.len();
    if n == 0 {
        return None;
    }
    let mut ids: Vec<&str> = names.iter().flatten().map(String::as_str).collect();
    ids.sort_unstable();
    ids.dedup();
    let index = |c: &str| ids.binary_search(&c).expect("listed");
    let member: Vec<Vec<usize>> = names.iter().map(|cs| cs.iter().map(|c| index(c)).collect()).collect();
    let k = ids.len();
    let mean = d.iter().sum::<f64>() / n as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let partition = member.iter().all(|m| m.len() == 1);
    let mut m = vec![0.0f64; k];
    let mut w = vec![0.0f64; n];
    let means: Vec<f64> = (0..resamples)
        .map(|_| {
            m.iter_mut().for_each(|x| *x = 0.0);
            (0..k).for_each(|_| m[rng.random_range(0..k)] += 1.0);
            if partition {
                w.iter_mut().zip(&member).for_each(|(w, c)| *w = m[c[0]]);
            } else {
                w.iter_mut().for_each(|x| *x = 0.0);
                (0..n).for_each(|_| w[rng.random_range(0..n)] += 1.0);
                for (w, c) in w.iter_mut().zip(&member) {
                    *w *= c.iter().map(|&j| m[j]).sum::<f64>() / c.len() as f64;
                }
            }
            let total: f64 = w.iter().sum();
            // a resample whose drawn clusters hold no pair (possible only when crossed) keeps the mean
            if total > 0.0 {
                w.iter().zip(&d).map(|(w, d)| w * d).sum::<f64>() / total
            } else {
                mean
            }
        })
        .collect();
    let (low, high) = percentile_interval(means, level);
    let resampled = if partition { "clusters" } else { "clusters and pairs" };
    Some(DifferenceInterval { mean, low, high, level, pairs: n, resamples, resampled, clusters: k })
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

    fn named(ids: &[&[&str]]) -> Vec<Vec<String>> {
        ids.iter().map(|c| c.iter().map(|s| s.to_string()).collect()).collect()
    }

    #[test]
    fn pairs_identical_within_their_cluster_give_the_cluster_level_interval() {
        // 5 clusters of 20 identical pairs each: resampling clusters must be exactly resampling the
        // five cluster values (equal sizes, so the plain mean of the drawn values), with the same draws.
        let values = [0.10, -0.02, 0.05, 0.20, 0.01];
        let (mut d, mut cl) = (Vec::new(), Vec::new());
        for (c, v) in values.iter().enumerate() {
            for _ in 0..20 {
                d.push(Some(*v));
                cl.push(vec![format!("photo {c}")]);
            }
        }
        let zeros = vec![Some(0.0); d.len()];
        let got = clustered_difference(&d, &zeros, &cl, 5000, 0.95, 5).unwrap();
        assert_eq!((got.resampled, got.clusters, got.pairs), ("clusters", 5, 100));
        // the cluster-level bootstrap by hand, with the same stream of draws
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let by_hand: Vec<f64> =
            (0..5000).map(|_| (0..5).map(|_| values[rng.random_range(0..5)]).sum::<f64>() / 5.0).collect();
        let (lo, hi) = percentile_interval(by_hand, 0.95);
        assert!((got.low - lo).abs() < 1e-12 && (got.high - hi).abs() < 1e-12, "{got:?} vs [{lo}, {hi}]");
        // ... and far wider than the pair bootstrap, which takes the 100 pairs as independent
        let pairs = paired_difference(&d, &zeros, 5000, 0.95, 5).unwrap();
        assert!(got.high - got.low > 2.0 * (pairs.high - pairs.low), "{got:?} vs {pairs:?}");
    }

    #[test]
    fn crossed_clusters_are_at_least_as_wide_as_the_pairs_and_one_cluster_gives_no_spread() {
        // pairs in several photographs: resampled both ways
        let d: Vec<Option<f64>> =
            (0..60).map(|i| Some((i % 7) as f64 * 0.01 + (i % 3) as f64 * 0.03)).collect();
        let cl: Vec<Vec<String>> =
            (0..60).map(|i| vec![format!("p{}", i % 4), format!("p{}", (i / 4) % 5)]).collect();
        let zeros = vec![Some(0.0); 60];
        let crossed = clustered_difference(&d, &zeros, &cl, 4000, 0.95, 9).unwrap();
        let pairs = paired_difference(&d, &zeros, 4000, 0.95, 9).unwrap();
        assert_eq!((crossed.resampled, crossed.clusters), ("clusters and pairs", 5));
        assert!(crossed.high - crossed.low >= 0.95 * (pairs.high - pairs.low), "{crossed:?} vs {pairs:?}");
        assert!((crossed.mean - pairs.mean).abs() < 1e-12);
        // every pair from one photograph: the photographs say nothing beyond that one
        let one = named(&vec![&["only"][..]; 60]);
        let single = clustered_difference(&d, &zeros, &one, 500, 0.95, 9).unwrap();
        assert_eq!(single.clusters, 1);
        assert!((single.low - single.mean).abs() < 1e-12 && (single.high - single.mean).abs() < 1e-12);
        // no cluster named: each pair its own, i.e. the pair bootstrap's draws
        let none = clustered_difference(&d, &zeros, &vec![vec![]; 60], 4000, 0.95, 9).unwrap();
        assert_eq!((none.resampled, none.clusters), ("clusters", 60));
        assert!(clustered_difference(&[None], &[Some(1.0)], &[vec![]], 10, 0.95, 0).is_none());
    }
}
