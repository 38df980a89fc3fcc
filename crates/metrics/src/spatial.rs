//! "Is there a point within ε?" queries in `O(1)` per query: points bucketed in a grid of cell ≥ ε.

/// Points (pixels) bucketed in a uniform grid over their bounding box (cell ≥ the query radius,
/// coarser when the points are sparse), stored as one index array sorted by cell.
pub struct PointGrid<'a> {
    points: &'a [[f64; 2]],
    origin: [f64; 2],
    cell: f64,
    cols: usize,
    rows: usize,
    /// `start[c]..start[c + 1]` indexes `order` for cell `c`.
    start: Vec<u32>,
    order: Vec<u32>,
}

impl<'a> PointGrid<'a> {
    /// A grid for within-`radius` queries over `points` (finite coordinates).
    pub fn new(points: &'a [[f64; 2]], radius: f64) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        if points.is_empty() {
            (lo, hi) = ([0.0; 2], [0.0; 2]);
        }
        let mut cell = radius.max(1e-6);
        let budget = (2 * points.len()).max(16) as f64;
        while ((hi[0] - lo[0]) / cell + 1.0) * ((hi[1] - lo[1]) / cell + 1.0) > budget {
            cell *= 2.0;
        }
        let cols = ((hi[0] - lo[0]) / cell) as usize + 1;
        let rows = ((hi[1] - lo[1]) / cell) as usize + 1;
        let mut g = PointGrid {
            points,
            origin: lo,
            cell,
            cols,
            rows,
            start: vec![0; cols * rows + 1],
            order: vec![],
        };
        let cells: Vec<usize> = points.iter().map(|&p| g.cell_index(g.cell_of(p))).collect();
        for &c in &cells {
            g.start[c + 1] += 1;
        }
        for c in 0..cols * rows {
            g.start[c + 1] += g.start[c];
        }
        let mut fill = g.start.clone();
        g.order = vec![0; points.len()];
        for (i, &c) in cells.iter().enumerate() {
            g.order[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        g
    }

    /// Cell coordinates of `p`, possibly outside the grid.
    fn cell_of(&self, p: [f64; 2]) -> (i64, i64) {
        (
            ((p[0] - self.origin[0]) / self.cell).floor() as i64,
            ((p[1] - self.origin[1]) / self.cell).floor() as i64,
        )
    }

    fn cell_index(&self, (cx, cy): (i64, i64)) -> usize {
        cy as usize * self.cols + cx as usize
    }

    /// Whether some point lies at Euclidean distance `≤ radius` from `q` (`radius` ≤ the grid's).
    pub fn any_within(&self, q: [f64; 2], radius: f64) -> bool {
        let (kx, ky) = self.cell_of(q);
        let r2 = radius * radius;
        for cy in (ky - 1).max(0)..=(ky + 1).min(self.rows as i64 - 1) {
            for cx in (kx - 1).max(0)..=(kx + 1).min(self.cols as i64 - 1) {
                let c = self.cell_index((cx, cy));
                for &i in &self.order[self.start[c] as usize..self.start[c + 1] as usize] {
                    let p = self.points[i as usize];
                    let (ex, ey) = (p[0] - q[0], p[1] - q[1]);
                    if ex * ex + ey * ey <= r2 {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// For each of `queries`, whether a point of `points` lies within `radius` (distance `≤ radius`).
pub fn within(queries: &[[f64; 2]], points: &[[f64; 2]], radius: f64) -> Vec<bool> {
    if points.is_empty() {
        return vec![false; queries.len()];
    }
    let grid = PointGrid::new(points, radius);
    queries.iter().map(|&q| grid.any_within(q, radius)).collect()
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
            let want: Vec<bool> = qs
                .iter()
                .map(|q| pts.iter().any(|p| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() <= r))
                .collect();
            assert_eq!(within(&qs, &pts, r), want);
        }
    }

    #[test]
    fn boundary_is_inclusive() {
        assert_eq!(within(&[[0.0, 0.0]], &[[3.0, 0.0]], 3.0), [true]);
        assert_eq!(within(&[[0.0, 0.0]], &[[3.0, 4.0]], 5.0), [true]);
        assert_eq!(within(&[[0.0, 0.0]], &[[3.0000001, 0.0]], 3.0), [false]);
        assert_eq!(within(&[[0.0, 0.0], [1.0, 1.0]], &[], 3.0), [false, false]);
    }
}
