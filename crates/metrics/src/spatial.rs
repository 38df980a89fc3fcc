//! "Is there a point within ε?" queries in `O(1)` per query: points bucketed in a grid of cell ε.

use std::collections::HashMap;

/// Points (pixels) bucketed by `floor(p / cell)`.
pub struct PointGrid<'a> {
    points: &'a [[f64; 2]],
    cell: f64,
    buckets: HashMap<(i64, i64), Vec<u32>>,
}

impl<'a> PointGrid<'a> {
    /// A grid for within-`radius` queries over `points`.
    pub fn new(points: &'a [[f64; 2]], radius: f64) -> Self {
        let cell = radius.max(1e-6);
        let mut buckets: HashMap<(i64, i64), Vec<u32>> = HashMap::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            buckets.entry(Self::key(cell, *p)).or_default().push(i as u32);
        }
        PointGrid { points, cell, buckets }
    }

    fn key(cell: f64, p: [f64; 2]) -> (i64, i64) {
        ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64)
    }

    /// Whether some point lies at Euclidean distance `≤ radius` from `q` (`radius` ≤ the grid's).
    pub fn any_within(&self, q: [f64; 2], radius: f64) -> bool {
        let (kx, ky) = Self::key(self.cell, q);
        let r2 = radius * radius;
        for dy in -1..=1 {
            for dx in -1..=1 {
                if let Some(b) = self.buckets.get(&(kx + dx, ky + dy)) {
                    for &i in b {
                        let p = self.points[i as usize];
                        let (ex, ey) = (p[0] - q[0], p[1] - q[1]);
                        if ex * ex + ey * ey <= r2 {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

/// How many of `queries` have a point of `points` within `radius` (distance `≤ radius`).
pub fn count_within(queries: &[[f64; 2]], points: &[[f64; 2]], radius: f64) -> usize {
    if points.is_empty() {
        return 0;
    }
    let grid = PointGrid::new(points, radius);
    queries.iter().filter(|&&q| grid.any_within(q, radius)).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn matches_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..30 {
            let r = rng.random_range(0.5..6.0);
            let pts: Vec<[f64; 2]> =
                (0..200).map(|_| [rng.random_range(-20.0..100.0), rng.random_range(-20.0..100.0)]).collect();
            let qs: Vec<[f64; 2]> =
                (0..200).map(|_| [rng.random_range(-20.0..100.0), rng.random_range(-20.0..100.0)]).collect();
            let want = qs
                .iter()
                .filter(|q| pts.iter().any(|p| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() <= r))
                .count();
            assert_eq!(count_within(&qs, &pts, r), want);
        }
    }

    #[test]
    fn boundary_is_inclusive() {
        assert_eq!(count_within(&[[0.0, 0.0]], &[[3.0, 0.0]], 3.0), 1);
        assert_eq!(count_within(&[[0.0, 0.0]], &[[3.0, 4.0]], 5.0), 1);
        assert_eq!(count_within(&[[0.0, 0.0]], &[[3.0000001, 0.0]], 3.0), 0);
    }
}
