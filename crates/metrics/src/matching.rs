//! Descriptor matching: nearest neighbours by L2 (float descriptors) or Hamming distance (binary),
//! one-directional or mutual (cross-checked, as OpenCV's `BFMatcher(crossCheck=true)`).
//! Ties go to the lowest index. Rows are processed in parallel (rayon).

use anyhow::{bail, Result};
use keypoints::Descriptors;
use nalgebra::{DMatrix, DMatrixView};
use rayon::prelude::*;

/// Rows of one descriptor set, borrowed, with their distance.
#[derive(Clone, Copy)]
enum Rows<'a> {
    Float { dim: usize, data: &'a [f32] },
    Binary { bytes: usize, data: &'a [u8] },
}

impl<'a> Rows<'a> {
    fn n(&self) -> usize {
        match *self {
            Rows::Float { dim, data } => data.len().checked_div(dim).unwrap_or(0),
            Rows::Binary { bytes, data } => data.len().checked_div(bytes).unwrap_or(0),
        }
    }
}

/// Squared L2 distance, eight independent accumulators so the loop vectorises.
#[inline]
fn l2_sq(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            let d = x[j] - y[j];
            acc[j] += d * d;
        }
    }
    let mut s: f32 = acc.iter().sum();
    for (x, y) in ra.iter().zip(rb) {
        s += (x - y) * (x - y);
    }
    s
}

/// Number of differing bits.
#[inline]
fn hamming(a: &[u8], b: &[u8]) -> u32 {
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut s: u32 = ca
        .zip(cb)
        .map(|(x, y)| {
            (u64::from_le_bytes(x.try_into().unwrap()) ^ u64::from_le_bytes(y.try_into().unwrap()))
                .count_ones()
        })
        .sum();
    for (x, y) in ra.iter().zip(rb) {
        s += (x ^ y).count_ones();
    }
    s
}

fn rows<'a>(a: &'a Descriptors, b: &'a Descriptors) -> Result<(Rows<'a>, Rows<'a>)> {
    Ok(match (a, b) {
        (Descriptors::Float { dim: da, data: xa }, Descriptors::Float { dim: db, data: xb }) => {
            if da != db {
                bail!("descriptor dimensions differ: {da} vs {db}");
            }
            (Rows::Float { dim: *da, data: xa }, Rows::Float { dim: *db, data: xb })
        }
        (Descriptors::Binary { bytes: da, data: xa }, Descriptors::Binary { bytes: db, data: xb }) => {
            if da != db {
                bail!("binary descriptor lengths differ: {da} vs {db} bytes");
            }
            (Rows::Binary { bytes: *da, data: xa }, Rows::Binary { bytes: *db, data: xb })
        }
        _ => bail!("cannot match float descriptors against binary ones"),
    })
}

/// Distance of row `i` of `a` to row `j` of `b`: L2 distance for floats, Hamming bits for binary.
fn distance(a: Rows, i: usize, b: Rows, j: usize) -> f32 {
    match (a, b) {
        (Rows::Float { dim, data: x }, Rows::Float { data: y, .. }) => {
            l2_sq(&x[i * dim..(i + 1) * dim], &y[j * dim..(j + 1) * dim]).sqrt()
        }
        (Rows::Binary { bytes, data: x }, Rows::Binary { data: y, .. }) => {
            hamming(&x[i * bytes..(i + 1) * bytes], &y[j * bytes..(j + 1) * bytes]) as f32
        }
        _ => unreachable!("checked by rows()"),
    }
}

/// Squared L2 distances of float rows, `n_a × n_b` row-major, by `|a|² + |b|² − 2·a·b` with the
/// dot products as a matrix product (blocks of rows of `a` in parallel), clamped at 0.
fn float_sq_distances(dim: usize, x: &[f32], y: &[f32]) -> Vec<f32> {
    let (na, nb) = (x.len() / dim, y.len() / dim);
    let a = DMatrixView::from_slice(x, dim, na);
    let bt = DMatrixView::from_slice(y, dim, nb).transpose();
    let sq =
        |v: &[f32]| v.chunks_exact(dim).map(|r| r.iter().map(|t| t * t).sum::<f32>()).collect::<Vec<f32>>();
    let (na2, nb2) = (sq(x), sq(y));
    const BLOCK: usize = 64;
    let mut d = vec![0f32; na * nb];
    d.par_chunks_mut(BLOCK * nb).enumerate().for_each(|(blk, out)| {
        let i0 = blk * BLOCK;
        let rows = out.len() / nb;
        // (nb × dim)·(dim × rows), column-major: entry (j, i) lands at i·nb + j, i.e. row-major d.
        let g: DMatrix<f32> = &bt * a.columns(i0, rows);
        for (k, (o, &gv)) in out.iter_mut().zip(g.as_slice()).enumerate() {
            let (i, j) = (i0 + k / nb, k % nb);
            let v = na2[i] + nb2[j] - 2.0 * gv;
            // Clamp rounding below zero, but keep NaN (f32::max would turn it into 0).
            *o = if v < 0.0 { 0.0 } else { v };
        }
    });
    d
}

/// Full distance matrix `n_a × n_b`, row-major: squared L2 for floats (enough for ranking), Hamming
/// bits for binary.
fn distance_matrix(a: Rows, b: Rows) -> Vec<f32> {
    let (na, nb) = (a.n(), b.n());
    if let (Rows::Float { dim, data: x }, Rows::Float { data: y, .. }) = (a, b) {
        return float_sq_distances(dim, x, y);
    }
    let mut d = vec![0f32; na * nb];
    if nb == 0 {
        return d;
    }
    d.par_chunks_mut(nb).enumerate().for_each(|(i, row)| {
        for (j, v) in row.iter_mut().enumerate() {
            *v = distance(a, i, b, j);
        }
    });
    d
}

/// Index of the smallest value (first on ties; NaN never wins; `None` if all are NaN or empty).
fn argmin(v: impl Iterator<Item = f32>) -> Option<(usize, f32)> {
    v.enumerate().fold(None, |best, (j, x)| match best {
        _ if x.is_nan() => best,
        Some((_, bx)) if bx <= x => best,
        _ => Some((j, x)),
    })
}

/// For each column of the row-major `n × nb` matrix `d`, the row of its smallest value (first on
/// ties; `usize::MAX` if none compares smaller than infinity). Reads `d` contiguously, blocks of
/// rows in parallel.
fn column_argmin(d: &[f32], nb: usize) -> Vec<usize> {
    const BLOCK: usize = 64;
    let none = || vec![(f32::INFINITY, usize::MAX); nb];
    d.par_chunks(BLOCK * nb)
        .enumerate()
        .map(|(blk, chunk)| {
            let mut best = none();
            for (r, row) in chunk.chunks_exact(nb).enumerate() {
                for (b, &v) in best.iter_mut().zip(row) {
                    if v < b.0 {
                        *b = (v, blk * BLOCK + r);
                    }
                }
            }
            best
        })
        .reduce(none, |a, b| {
            a.into_iter()
                .zip(b)
                .map(|(x, y)| if y.0 < x.0 || (y.0 == x.0 && y.1 < x.1) { y } else { x })
                .collect()
        })
        .into_iter()
        .map(|b| b.1)
        .collect()
}

/// A descriptor match: row `a` of the first set, row `b` of the second, descriptor `distance`
/// (L2 for floats, bits for binary).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Match {
    pub a: usize,
    pub b: usize,
    pub distance: f32,
}

/// For every row of `a`, its nearest row of `b` (none when `b` is empty; rows whose distances are
/// all NaN get none).
pub fn nearest_neighbours(a: &Descriptors, b: &Descriptors) -> Result<Vec<Match>> {
    let (ra, rb) = rows(a, b)?;
    Ok((0..ra.n())
        .into_par_iter()
        .filter_map(|i| {
            let (j, distance) = argmin((0..rb.n()).map(|j| distance(ra, i, rb, j)))?;
            Some(Match { a: i, b: j, distance })
        })
        .collect())
}

/// Mutual nearest neighbours: `(i, j)` with `j` the nearest of `i` in `b` and `i` the nearest of `j`
/// in `a`. Ordered by `a`.
pub fn mutual_matches(a: &Descriptors, b: &Descriptors) -> Result<Vec<Match>> {
    let (ra, rb) = rows(a, b)?;
    let (na, nb) = (ra.n(), rb.n());
    if na == 0 || nb == 0 {
        return Ok(Vec::new());
    }
    let d = distance_matrix(ra, rb);
    let row_best: Vec<Option<usize>> = (0..na)
        .into_par_iter()
        .map(|i| argmin(d[i * nb..(i + 1) * nb].iter().copied()).map(|b| b.0))
        .collect();
    let col_best = column_argmin(&d, nb);
    Ok((0..na)
        .filter_map(|i| row_best[i].filter(|&j| col_best[j] == i).map(|j| (i, j)))
        .map(|(i, j)| Match { a: i, b: j, distance: distance(ra, i, rb, j) })
        .collect())
}

/// Which nearest-neighbour matches to keep (`match`'s `--mutual` and `--ratio`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatchRule {
    /// Keep `(i, j)` only when `i` is also the nearest of `j` (cross-check).
    pub mutual: bool,
    /// Lowe's ratio test: keep `(i, j)` only when its distance is below `ratio` times the distance
    /// to `i`'s second-nearest row of `b` (`None`: no test; a single row of `b` always passes).
    pub ratio: Option<f32>,
}

impl Default for MatchRule {
    fn default() -> Self {
        MatchRule { mutual: true, ratio: None }
    }
}

/// The nearest-neighbour matches of every row of `a` in `b` that `rule` keeps, ordered by `a`.
pub fn match_descriptors(a: &Descriptors, b: &Descriptors, rule: &MatchRule) -> Result<Vec<Match>> {
    let (ra, rb) = rows(a, b)?;
    let (na, nb) = (ra.n(), rb.n());
    if na == 0 || nb == 0 {
        return Ok(Vec::new());
    }
    let d = distance_matrix(ra, rb);
    let col_best = column_argmin(&d, nb);
    Ok((0..na)
        .into_par_iter()
        .filter_map(|i| {
            let row = &d[i * nb..(i + 1) * nb];
            let (j, _) = argmin(row.iter().copied())?;
            if rule.mutual && col_best[j] != i {
                return None;
            }
            let best = distance(ra, i, rb, j);
            if let Some(r) = rule.ratio {
                // the runner-up is ranked on the matrix row, its distance computed exactly
                let runner_up =
                    argmin(row.iter().enumerate().map(|(k, &v)| if k == j { f32::NAN } else { v }));
                let second = runner_up.map_or(f32::INFINITY, |(k, _)| distance(ra, i, rb, k));
                if second.is_finite() && best >= r * second {
                    return None;
                }
            }
            Some(Match { a: i, b: j, distance: best })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn float(dim: usize, data: Vec<f32>) -> Descriptors {
        Descriptors::Float { dim, data }
    }

    #[test]
    fn match_rules_cross_check_and_ratio_test() {
        let a = float(2, vec![0.0, 0.0, 10.0, 0.0, 10.0, 1.0]);
        let b = float(2, vec![10.0, 0.5, 0.0, 1.0]);
        let pairs = |rule: MatchRule| {
            match_descriptors(&a, &b, &rule).unwrap().iter().map(|m| (m.a, m.b)).collect::<Vec<_>>()
        };
        // mutual: the same as mutual_matches
        let mm: Vec<_> = mutual_matches(&a, &b).unwrap().iter().map(|m| (m.a, m.b)).collect();
        assert_eq!(pairs(MatchRule::default()), mm);
        // one-directional: every row of a
        assert_eq!(pairs(MatchRule { mutual: false, ratio: None }), vec![(0, 1), (1, 0), (2, 0)]);
        // best / second: a0 1/√100.25 = 0.0999, a1 0.5/√101 = 0.0498, a2 0.5/10 = 0.05
        assert_eq!(pairs(MatchRule { mutual: false, ratio: Some(0.5) }).len(), 3);
        assert_eq!(pairs(MatchRule { mutual: false, ratio: Some(0.06) }), vec![(1, 0), (2, 0)]);
        assert!(pairs(MatchRule { mutual: false, ratio: Some(0.04) }).is_empty());
    }

    #[test]
    fn hand_made_float_matches() {
        let a = float(2, vec![0.0, 0.0, 10.0, 0.0, 10.0, 1.0]);
        let b = float(2, vec![10.0, 0.5, 0.0, 1.0]);
        let nn = nearest_neighbours(&a, &b).unwrap();
        assert_eq!(nn.iter().map(|m| m.b).collect::<Vec<_>>(), vec![1, 0, 0]);
        assert!((nn[0].distance - 1.0).abs() < 1e-6);
        // b0's nearest is a1 (tie 0.5 with a2: lowest index), so a2 → b0 is not mutual.
        let mm = mutual_matches(&a, &b).unwrap();
        assert_eq!(mm.iter().map(|m| (m.a, m.b)).collect::<Vec<_>>(), vec![(0, 1), (1, 0)]);
    }

    #[test]
    fn hamming_counts_bits() {
        assert_eq!(hamming(&[0xff; 9], &[0x00; 9]), 72);
        assert_eq!(
            hamming(&[0b1010_0001, 0, 0, 0, 0, 0, 0, 0, 1], &[0b0010_0000, 0, 0, 0, 0, 0, 0, 0, 0]),
            3
        );
        let a = Descriptors::Binary { bytes: 1, data: vec![0b1111_0000, 0b0000_0001] };
        let b = Descriptors::Binary { bytes: 1, data: vec![0b0000_0011, 0b1110_0000] };
        let mm = mutual_matches(&a, &b).unwrap();
        assert_eq!(
            mm.iter().map(|m| (m.a, m.b, m.distance)).collect::<Vec<_>>(),
            vec![(0, 1, 1.0), (1, 0, 1.0)]
        );
    }

    #[test]
    fn mutual_equals_brute_force_on_random_sets() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let (na, nb, dim) = (rng.random_range(1..60), rng.random_range(1..60), rng.random_range(1..20));
            let a: Vec<f32> = (0..na * dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            let b: Vec<f32> = (0..nb * dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            let d = |i: usize, j: usize| -> f64 {
                (0..dim).map(|t| (a[i * dim + t] as f64 - b[j * dim + t] as f64).powi(2)).sum()
            };
            let best_b = |i: usize| (0..nb).min_by(|&x, &y| d(i, x).total_cmp(&d(i, y))).unwrap();
            let best_a = |j: usize| (0..na).min_by(|&x, &y| d(x, j).total_cmp(&d(y, j))).unwrap();
            let want: Vec<(usize, usize)> =
                (0..na).filter(|&i| best_a(best_b(i)) == i).map(|i| (i, best_b(i))).collect();
            let got = mutual_matches(&float(dim, a.clone()), &float(dim, b.clone())).unwrap();
            assert_eq!(got.iter().map(|m| (m.a, m.b)).collect::<Vec<_>>(), want);
        }
    }

    #[test]
    fn nan_rows_never_match() {
        let a = float(1, vec![f32::NAN, 1.0]);
        let b = float(1, vec![1.0, f32::NAN]);
        assert_eq!(nearest_neighbours(&a, &b).unwrap(), vec![Match { a: 1, b: 0, distance: 0.0 }]);
        assert_eq!(mutual_matches(&a, &b).unwrap(), vec![Match { a: 1, b: 0, distance: 0.0 }]);
    }

    #[test]
    fn mismatched_kinds_are_errors() {
        let a = float(2, vec![0.0, 0.0]);
        let b = Descriptors::Binary { bytes: 2, data: vec![0, 0] };
        assert!(mutual_matches(&a, &b).is_err());
        assert!(nearest_neighbours(&a, &float(3, vec![0.0; 3])).is_err());
    }
}
