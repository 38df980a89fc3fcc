//! Vertical stripes on a board larger than the image, distorted like the checkerboard; interest
//! points are the stripe boundaries' ends on the board's top and bottom edges that fall in the image.

use super::{levels_at, map_points, min_dim, random_board_transform, stroke, ShapeConfig};
use crate::canvas::Canvas;
use crate::color::contrasting;
use crate::geometry::Pt;
use crate::raster::{draw_segment, fill_polygon};
use rand::Rng;

/// The reference recipe: a board `(1 + U)·H` by `(1 + U)·W` from the origin, 5–12 stripe boundaries
/// at random columns (those closer than 4 % of the smaller side to the next dropped), distorted by
/// [`super::random_board_transform`] with parameters (0.1, 0.1); each stripe contrasts with the
/// previous one and with the canvas at its corners; then a few strokes along the board's edges and
/// stripe boundaries.
pub(super) fn draw_stripes<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, cfg: &ShapeConfig) -> Vec<Pt> {
    let bh = c.height as f64 * (1.0 + rng.random::<f64>());
    let bw = c.width as f64 * (1.0 + rng.random::<f64>());
    let n = rng.random_range(5..13);
    let mut xs: Vec<f64> = (0..n - 1).map(|_| (bw * rng.random::<f64>()).floor()).collect();
    xs.extend([0.0, bw.floor() - 1.0]);
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let min_width = min_dim(c) * 0.04;
    let cols: Vec<f64> = (0..xs.len())
        .filter(|&i| i + 1 == xs.len() || xs[i + 1] - xs[i] >= min_width)
        .map(|i| xs[i])
        .collect();
    let k = cols.len();
    let mut grid: Vec<Pt> = cols.iter().map(|&x| [x, 0.0]).collect();
    grid.extend(cols.iter().map(|&x| [x, bh.floor() - 1.0]));
    let m = random_board_transform(rng, c, [0.1, 0.1]);
    let pts = map_points(&m, &grid);
    let (top, bottom) = pts.split_at(k);

    let mut prev: Option<f32> = None;
    for i in 0..k.saturating_sub(1) {
        let quad = [top[i], top[i + 1], bottom[i + 1], bottom[i]];
        let mut avoid = levels_at(c, &quad);
        avoid.extend(prev);
        let color = contrasting(rng, &avoid, cfg.min_contrast);
        fill_polygon(c, &quad, color);
        prev = Some(color);
    }

    let thickness = stroke(rng, c, [0.01, 0.015]);
    let mean = c.mean();
    for _ in 0..rng.random_range(2..5) {
        let edge = if rng.random::<bool>() { top } else { bottom };
        let (a, b) = (edge[rng.random_range(0..k)], edge[rng.random_range(0..k)]);
        let color = contrasting(rng, &[mean], cfg.min_contrast);
        if a != b {
            draw_segment(c, a, b, thickness, color);
        }
    }
    for _ in 0..rng.random_range(2..k + 2) {
        let j = rng.random_range(0..k);
        let color = contrasting(rng, &[mean], cfg.min_contrast);
        draw_segment(c, top[j], bottom[j], thickness, color);
    }
    pts
}
