//! Repeatability (`docs/conventions.md` §6; rpautrat/SuperPoint `compute_repeatability`).

use crate::region::{shared_in_a, shared_in_b, to_f64};
use crate::spatial::within;
use keypoints::Detections;
use serde::Serialize;
use warp_lut::ImageMapping;

/// Repeatability of one image pair.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RepeatabilityPair {
    /// First-image points that map inside the second image, after top-k.
    pub n1: usize,
    /// Second-image points that map back inside the first image, after top-k.
    pub n2: usize,
    /// Mapped first-image points with a second-image point within ε.
    pub count1: usize,
    /// Second-image points with a mapped first-image point within ε.
    pub count2: usize,
    /// `(count1 + count2) / (n1 + n2)`; `None` when `n1 + n2 = 0` (the pair is skipped).
    pub repeatability: Option<f64>,
}

/// Repeatability of detections `det_a` (pixels of image A) and `det_b` (pixels of B) under the
/// ground truth `mapping` (A → B): B's points whose inverse falls inside A and A's points whose
/// forward image falls inside B, top `k` of each by score, distances measured in B, a point repeats
/// when its nearest neighbour is at distance `≤ eps` pixels.
pub fn repeatability(
    det_a: &Detections,
    det_b: &Detections,
    mapping: &dyn ImageMapping,
    k: usize,
    eps: f64,
) -> RepeatabilityPair {
    repeated_points(det_a, det_b, mapping, k, eps).summary()
}

/// The points [`repeatability`] counts, each at its position in its own image with whether it
/// repeats: `a` — A's shared points (pixels of A), `b` — B's shared points (pixels of B).
#[derive(Clone, Debug, PartialEq)]
pub struct RepeatedPoints {
    pub a: Vec<([f64; 2], bool)>,
    pub b: Vec<([f64; 2], bool)>,
}

impl RepeatedPoints {
    /// The pair's repeatability from its points.
    pub fn summary(&self) -> RepeatabilityPair {
        let (n1, n2) = (self.a.len(), self.b.len());
        let count1 = self.a.iter().filter(|p| p.1).count();
        let count2 = self.b.iter().filter(|p| p.1).count();
        let repeatability = (n1 + n2 > 0).then(|| (count1 + count2) as f64 / (n1 + n2) as f64);
        RepeatabilityPair { n1, n2, count1, count2, repeatability }
    }
}

/// Every point [`repeatability`] counts, with whether it repeats (same rules: top `k` shared points
/// of each image, distances in B, `≤ eps`).
pub fn repeated_points(
    det_a: &Detections,
    det_b: &Detections,
    mapping: &dyn ImageMapping,
    k: usize,
    eps: f64,
) -> RepeatedPoints {
    let shared_a = shared_in_a(det_a, mapping, k);
    let mapped_a: Vec<[f64; 2]> = shared_a.iter().map(|&(_, q)| q).collect();
    let shared_b = shared_in_b(det_b, mapping, k);
    let pts_b: Vec<[f64; 2]> = shared_b.iter().map(|&(i, _)| to_f64(det_b.points[i])).collect();
    let a_repeats = within(&mapped_a, &pts_b, eps);
    let b_repeats = within(&pts_b, &mapped_a, eps);
    RepeatedPoints {
        a: shared_a.iter().zip(a_repeats).map(|(&(i, _), r)| (to_f64(det_a.points[i]), r)).collect(),
        b: pts_b.into_iter().zip(b_repeats).collect(),
    }
}

/// Repeatability of one pair within zones of the image (e.g. rings of field angle): for each zone,
/// `(repeated, counted)` over both images' points that lie in it, each point zoned by its position
/// in its own image with `zone_of` (`None`: in no zone). The zone's repeatability is their ratio.
pub fn repeatability_by_zone(
    points: &RepeatedPoints,
    zones: usize,
    zone_of: impl Fn([f64; 2]) -> Option<usize>,
) -> Vec<(usize, usize)> {
    let mut out = vec![(0, 0); zones];
    for &(p, repeated) in points.a.iter().chain(&points.b) {
        if let Some(z) = zone_of(p).filter(|&z| z < zones) {
            out[z].1 += 1;
            out[z].0 += repeated as usize;
        }
    }
    out
}

/// Mean repeatability over the pairs that were not skipped; `None` when all were.
pub fn mean_repeatability(pairs: &[RepeatabilityPair]) -> Option<f64> {
    crate::mean(pairs.iter().filter_map(|p| p.repeatability))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_mapping::Affine;

    fn det(points: Vec<[f32; 2]>) -> Detections {
        let n = points.len();
        Detections { points, scores: (0..n).map(|i| 1.0 - i as f32 / 100.0).collect(), descriptors: None }
    }

    #[test]
    fn seven_of_ten_repeat() {
        // Shift (5, 2). Points 0..7 reappear within 3 px (offsets up to exactly 3 px), 7..10 are 4+ px off.
        let m = Affine::translation([5.0, 2.0], [100, 100], [100, 100]);
        let a: Vec<[f32; 2]> = (0..10).map(|i| [10.0 + 8.0 * i as f32, 20.0 + 7.0 * i as f32]).collect();
        let offsets = [
            [0.0, 0.0],
            [1.0, 1.0],
            [3.0, 0.0],
            [0.0, -3.0],
            [1.5, 2.0],
            [-2.0, 0.5],
            [0.1, 0.1],
            [4.0, 0.0],
            [3.0, 3.0],
            [0.0, -3.5],
        ];
        let b: Vec<[f32; 2]> =
            a.iter().zip(offsets).map(|(p, o)| [p[0] + 5.0 + o[0], p[1] + 2.0 + o[1]]).collect();
        let r = repeatability(&det(a), &det(b), &m, 300, 3.0);
        assert_eq!((r.n1, r.n2, r.count1, r.count2), (10, 10, 7, 7));
        assert!((r.repeatability.unwrap() - 0.7).abs() < 1e-12);
    }

    #[test]
    fn zones_split_the_same_counts_by_each_point_s_position_in_its_own_image() {
        // the pair of `seven_of_ten_repeat`, zoned by x < 50 (0) or not (1) in the point's own image
        let m = Affine::translation([5.0, 2.0], [100, 100], [100, 100]);
        let a: Vec<[f32; 2]> = (0..10).map(|i| [10.0 + 8.0 * i as f32, 20.0 + 7.0 * i as f32]).collect();
        let off = [[0.0, 0.0], [1.0, 1.0], [3.0, 0.0], [0.0, -3.0], [1.5, 2.0], [-2.0, 0.5], [0.1, 0.1]];
        let b: Vec<[f32; 2]> = a
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let o = off.get(i).copied().unwrap_or([4.0 + i as f32, 0.0]);
                [p[0] + 5.0 + o[0], p[1] + 2.0 + o[1]]
            })
            .collect();
        let (da, db) = (det(a), det(b));
        let points = repeated_points(&da, &db, &m, 300, 3.0);
        assert_eq!(points.a.len(), 10);
        assert_eq!(points.a[4], ([42.0, 48.0], true));
        assert_eq!(points.b[5].0, [53.0, 57.5], "in B's own pixels");
        // A: x = 10…42 (all repeat) | 50…82 (5, 6 repeat); B: x = 15…48.5 (all repeat) | 53… (5, 6 repeat)
        let zones = repeatability_by_zone(&points, 2, |p| Some((p[0] >= 50.0) as usize));
        assert_eq!(zones, vec![(10, 10), (4, 10)]);
        let whole = repeatability(&da, &db, &m, 300, 3.0);
        assert_eq!(zones.iter().map(|z| z.0).sum::<usize>(), whole.count1 + whole.count2);
        assert_eq!(zones.iter().map(|z| z.1).sum::<usize>(), whole.n1 + whole.n2);
        // points in no zone, or beyond the last, are not counted
        assert_eq!(repeatability_by_zone(&points, 1, |p| (p[0] < 30.0).then_some(0)), vec![(5, 5)]);
        assert_eq!(repeatability_by_zone(&points, 1, |_| Some(3)), vec![(0, 0)]);
    }

    #[test]
    fn eps_boundary_inclusive_and_outside_points_dropped() {
        // A 20×20 → B 20×20, shift +10 in x: A points with x ≥ 9.5 and B points with x < 9.5 leave.
        let m = Affine::translation([10.0, 0.0], [20, 20], [20, 20]);
        let a = det(vec![[0.0, 5.0], [15.0, 5.0]]); // second leaves B
        let b = det(vec![[13.0, 5.0], [2.0, 5.0]]); // 3 px from the mapped (10, 5); second leaves A
        let r = repeatability(&a, &b, &m, 300, 3.0);
        assert_eq!((r.n1, r.n2, r.count1, r.count2), (1, 1, 1, 1));
        assert_eq!(r.repeatability, Some(1.0));
        let r = repeatability(&a, &b, &m, 300, 2.999);
        assert_eq!(r.repeatability, Some(0.0));
    }

    #[test]
    fn top_k_by_score_and_empty_pairs_skipped() {
        let m = Affine::translation([0.0, 0.0], [50, 50], [50, 50]);
        // A: best point at (10,10) matches; worse one at (30,30) does not. B: (10,10) only.
        let a = Detections {
            points: vec![[30.0, 30.0], [10.0, 10.0]],
            scores: vec![0.2, 0.9],
            descriptors: None,
        };
        let b = det(vec![[10.0, 10.0]]);
        let r = repeatability(&a, &b, &m, 1, 3.0);
        assert_eq!((r.n1, r.n2, r.count1, r.count2), (1, 1, 1, 1));
        let r = repeatability(&a, &b, &m, 2, 3.0);
        assert!((r.repeatability.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        let empty = repeatability(&det(vec![]), &det(vec![]), &m, 300, 3.0);
        assert_eq!(empty.repeatability, None);
        // One side empty: rep 0, not skipped.
        assert_eq!(repeatability(&a, &det(vec![]), &m, 300, 3.0).repeatability, Some(0.0));
        let pairs = [empty.clone(), r.clone(), empty];
        assert_eq!(mean_repeatability(&pairs), r.repeatability);
    }

    /// The definition, literally: O(n²) nearest neighbours, no grid.
    fn brute_force(
        a: &Detections,
        b: &Detections,
        m: &Affine,
        k: usize,
        eps: f64,
    ) -> (usize, usize, usize, usize) {
        let inside = |p: [f64; 2], s: [u32; 2]| {
            p[0] >= -0.5 && p[1] >= -0.5 && p[0] < s[0] as f64 - 0.5 && p[1] < s[1] as f64 - 0.5
        };
        let best = |pts: Vec<([f64; 2], f32)>| {
            let mut pts = pts;
            pts.sort_by(|x, y| y.1.total_cmp(&x.1));
            pts.truncate(k);
            pts.into_iter().map(|x| x.0).collect::<Vec<_>>()
        };
        let ma = best(
            a.points
                .iter()
                .zip(&a.scores)
                .map(|(p, &s)| (m.forward([p[0] as f64, p[1] as f64]).unwrap(), s))
                .filter(|(q, _)| inside(*q, m.size_b))
                .collect(),
        );
        let pb = best(
            b.points
                .iter()
                .zip(&b.scores)
                .filter(|(p, _)| inside(m.inverse([p[0] as f64, p[1] as f64]).unwrap(), m.size_a))
                .map(|(p, &s)| ([p[0] as f64, p[1] as f64], s))
                .collect(),
        );
        let nearest = |q: [f64; 2], set: &[[f64; 2]]| {
            set.iter()
                .map(|p| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min)
        };
        let c1 = ma.iter().filter(|&&q| nearest(q, &pb) <= eps).count();
        let c2 = pb.iter().filter(|&&q| nearest(q, &ma) <= eps).count();
        (ma.len(), pb.len(), c1, c2)
    }

    #[test]
    fn random_pairs_match_the_definition() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        for _ in 0..40 {
            let m = Affine {
                m: [
                    [rng.random_range(0.8..1.2), rng.random_range(-0.2..0.2)],
                    [rng.random_range(-0.2..0.2), 1.0],
                ],
                t: [rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)],
                size_a: [120, 90],
                size_b: [110, 100],
            };
            let mut gen = |n: usize| Detections {
                points: (0..n)
                    .map(|_| [rng.random_range(-5.0..125.0), rng.random_range(-5.0..105.0)])
                    .collect(),
                scores: (0..n).map(|_| rng.random_range(0..50) as f32).collect(),
                descriptors: None,
            };
            let (a, b) = (gen(150), gen(150));
            let (k, eps) = (100, 3.0);
            let r = repeatability(&a, &b, &m, k, eps);
            let (n1, n2, c1, c2) = brute_force(&a, &b, &m, k, eps);
            assert_eq!((r.n1, r.n2, r.count1, r.count2), (n1, n2, c1, c2));
        }
    }
}
