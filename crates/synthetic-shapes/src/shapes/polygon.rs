//! Filled polygons: one ("polygon") or up to 30 non-overlapping textured ones ("multiple
//! polygons"); interest points are the polygon corners.

use super::{levels_at, min_dim, ShapeConfig};
use crate::background::texture;
use crate::canvas::Canvas;
use crate::color::contrasting;
use crate::geometry::{angle_between, dist, dist_point_segment, polygons_overlap, Pt};
use crate::raster::{fill_polygon, fill_polygon_with};
use rand::Rng;
use std::f64::consts::TAU;

/// A polygon given by its corners (pixels), in drawing order.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    pub vertices: Vec<Pt>,
}

impl Polygon {
    /// Fill with `color`; the interest points are the corners.
    pub fn draw(&self, c: &mut Canvas, color: f32) -> Vec<Pt> {
        fill_polygon(c, &self.vertices, color);
        self.vertices.clone()
    }
}

/// Drop corners that are not corners: closer than 1 px to the previous one, or with an angle of at
/// least 120° between their two edges (too flat to be seen). Repeated until stable, since removing
/// a corner changes its neighbours' angles.
fn prune_flat_corners(mut pts: Vec<Pt>) -> Vec<Pt> {
    loop {
        let n = pts.len();
        if n < 3 {
            return pts;
        }
        let keep: Vec<bool> = (0..n)
            .map(|i| {
                let (prev, p, next) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
                dist(prev, p) > 1.0
                    && angle_between([prev[0] - p[0], prev[1] - p[1]], [next[0] - p[0], next[1] - p[1]])
                        < TAU / 3.0
            })
            .collect();
        if keep.iter().all(|&k| k) {
            return pts;
        }
        pts = pts.into_iter().zip(keep).filter_map(|(p, k)| k.then_some(p)).collect();
    }
}

/// The reference recipe: 3–7 corners, one per equal angular slice around a centre, at distance
/// `max(U, 0.4)·rad` with `rad = max(U·m/2, m/10)` (`m` the smaller side), the centre at least
/// `rad` from the border; flat corners pruned. Resampled until at least 3 corners remain.
pub fn sample_polygon_vertices<R: Rng + ?Sized>(rng: &mut R, c: &Canvas) -> (Vec<Pt>, Pt, f64) {
    let m = min_dim(c);
    let (w, h) = (c.width as f64, c.height as f64);
    loop {
        let n = rng.random_range(3..8);
        let rad = (rng.random::<f64>() * m / 2.0).max(m / 10.0);
        let center = [rng.random_range(rad..w - rad), rng.random_range(rad..h - rad)];
        let pts: Vec<Pt> = (0..n)
            .map(|i| {
                let a = (i as f64 + rng.random::<f64>()) * TAU / n as f64;
                let r = rng.random::<f64>().max(0.4) * rad;
                [center[0] + r * a.cos(), center[1] + r * a.sin()]
            })
            .collect();
        let pts = prune_flat_corners(pts);
        if pts.len() >= 3 {
            return (pts, center, rad);
        }
    }
}

pub(super) fn draw_polygon<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, cfg: &ShapeConfig) -> Vec<Pt> {
    let (vertices, _, _) = sample_polygon_vertices(rng, c);
    let color = contrasting(rng, &levels_at(c, &vertices), cfg.min_contrast);
    Polygon { vertices }.draw(c, color)
}

/// Up to 30 polygons as in [`sample_polygon_vertices`], each skipped when it overlaps an earlier one
/// or comes within 2 px of its outline; each filled with a smooth texture whose mean contrasts with
/// the canvas at its corners.
pub(super) fn draw_multiple_polygons<R: Rng + ?Sized>(
    rng: &mut R,
    c: &mut Canvas,
    cfg: &ShapeConfig,
) -> Vec<Pt> {
    let mut placed: Vec<Vec<Pt>> = Vec::new();
    let mut points = Vec::new();
    for _ in 0..30 {
        let (poly, _, _) = sample_polygon_vertices(rng, c);
        let too_close = |a: &[Pt], b: &[Pt]| {
            a.iter().any(|&p| (0..b.len()).any(|j| dist_point_segment(p, b[j], b[(j + 1) % b.len()]) < 2.0))
        };
        if placed.iter().any(|q| polygons_overlap(&poly, q) || too_close(&poly, q) || too_close(q, &poly)) {
            continue;
        }
        let amp = cfg.texture_amplitude;
        let base = contrasting(rng, &levels_at(c, &poly), cfg.min_contrast + amp);
        let tex = texture(rng, c.width, c.height, base, amp);
        fill_polygon_with(c, &poly, |x, y| tex.get(x, y));
        points.extend_from_slice(&poly);
        placed.push(poly);
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pruning_removes_flat_corners_only() {
        // A square with an extra vertex in the middle of its top edge (180°).
        let sq = vec![[0.0, 0.0], [5.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let got = prune_flat_corners(sq);
        assert_eq!(got, vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]);
        // An equilateral-ish triangle keeps its 3 corners (60° each).
        let tri = vec![[0.0, 0.0], [10.0, 0.0], [5.0, 8.66]];
        assert_eq!(prune_flat_corners(tri.clone()), tri);
    }
}
