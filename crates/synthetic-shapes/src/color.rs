//! Grey levels (in `[0, 1]`) that contrast with their surroundings. A shape whose colour is close to
//! the local background has invisible corners, so every colour the generator draws is at least
//! `min_contrast` away from the grey levels it must stand out against.

use rand::Rng;

/// A grey level uniform over `[0, 1]` minus the open intervals `(a − min_dist, a + min_dist)` around
/// every `a` in `avoid`. When nothing is left, the level farthest from all of `avoid` (deterministic).
pub fn contrasting<R: Rng + ?Sized>(rng: &mut R, avoid: &[f32], min_dist: f32) -> f32 {
    // Excluded intervals, merged.
    let mut ex: Vec<(f32, f32)> =
        avoid.iter().filter(|a| a.is_finite()).map(|&a| (a - min_dist, a + min_dist)).collect();
    ex.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged: Vec<(f32, f32)> = Vec::new();
    for (lo, hi) in ex {
        match merged.last_mut() {
            Some(last) if lo <= last.1 => last.1 = last.1.max(hi),
            _ => merged.push((lo, hi)),
        }
    }
    // Allowed gaps in [0, 1].
    let mut gaps = Vec::new();
    let mut start = 0.0f32;
    for &(lo, hi) in &merged {
        if lo > start {
            gaps.push((start, lo.min(1.0)));
        }
        start = start.max(hi);
    }
    if start < 1.0 {
        gaps.push((start, 1.0));
    }
    gaps.retain(|g| g.1 > g.0);
    let total: f32 = gaps.iter().map(|g| g.1 - g.0).sum();
    if total > 1e-6 {
        let mut u = rng.random::<f32>() * total;
        for &(lo, hi) in &gaps {
            if u <= hi - lo {
                return (lo + u).min(hi);
            }
            u -= hi - lo;
        }
        return gaps.last().map(|g| g.1).unwrap_or(0.0);
    }
    farthest_from(avoid)
}

/// The grey level in `[0, 1]` that maximises the distance to the nearest of `avoid`.
pub fn farthest_from(avoid: &[f32]) -> f32 {
    let mut s: Vec<f32> =
        avoid.iter().copied().filter(|a| a.is_finite()).map(|a| a.clamp(0.0, 1.0)).collect();
    if s.is_empty() {
        return 0.5;
    }
    s.sort_by(f32::total_cmp);
    let mut best = (s[0], 0.0f32);
    if s[0] > best.1 {
        best = (0.0, s[0]);
    }
    for w in s.windows(2) {
        let half = 0.5 * (w[1] - w[0]);
        if half > best.1 {
            best = (w[0] + half, half);
        }
    }
    let last = *s.last().unwrap();
    if 1.0 - last > best.1 {
        best = (1.0, 1.0 - last);
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn respects_min_distance_when_possible() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for k in 0..2000 {
            let avoid = [(k % 97) as f32 / 96.0, ((k * 31) % 89) as f32 / 88.0];
            let c = contrasting(&mut rng, &avoid, 0.2);
            assert!((0.0..=1.0).contains(&c));
            assert!(avoid.iter().all(|a| (c - a).abs() >= 0.2 - 1e-6), "{c} vs {avoid:?}");
        }
    }

    #[test]
    fn covers_the_allowed_set_uniformly() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        // Allowed: [0, 0.3] and [0.7, 1] — equal lengths, so about half the draws in each.
        let n = 4000;
        let low = (0..n).filter(|_| contrasting(&mut rng, &[0.5], 0.2) < 0.5).count();
        assert!((low as f64 / n as f64 - 0.5).abs() < 0.05);
    }

    #[test]
    fn falls_back_to_farthest_level() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let c = contrasting(&mut rng, &[0.1, 0.5, 0.9], 0.3);
        assert!((c - 0.3).abs() < 1e-6 || (c - 0.7).abs() < 1e-6, "{c}");
        assert_eq!(farthest_from(&[0.8]), 0.0);
        assert_eq!(farthest_from(&[0.2]), 1.0);
    }
}
