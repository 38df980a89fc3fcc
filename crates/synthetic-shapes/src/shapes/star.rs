//! A star: 3–5 segments from a common centre; interest points are the centre and the tips.

use super::{levels_at, min_dim, stroke, ShapeConfig};
use crate::canvas::Canvas;
use crate::color::contrasting;
use crate::geometry::Pt;
use crate::raster::draw_segment;
use rand::Rng;
use std::f64::consts::TAU;

/// Radius `max(U·m/2, m/5)` (`m` the smaller side), one branch per equal angular slice at a random
/// angle within it, tip distance `max(U, 0.3)·radius`, width 1–2 % of `m`, each branch its own
/// colour contrasting with the canvas at its ends.
pub(super) fn draw_star<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, cfg: &ShapeConfig) -> Vec<Pt> {
    let n = rng.random_range(3..6);
    let m = min_dim(c);
    let thickness = stroke(rng, c, [0.01, 0.02]);
    let rad = (rng.random::<f64>() * m / 2.0).max(m / 5.0);
    let (w, h) = (c.width as f64, c.height as f64);
    let center = [rng.random_range(rad..w - rad), rng.random_range(rad..h - rad)];
    let mut points = vec![center];
    for i in 0..n {
        let a = (i as f64 + rng.random::<f64>()) * TAU / n as f64;
        let r = rng.random::<f64>().max(0.3) * rad;
        points.push([center[0] + r * a.cos(), center[1] + r * a.sin()]);
    }
    for &tip in &points[1..] {
        let color = contrasting(rng, &levels_at(c, &[center, tip]), cfg.min_contrast);
        draw_segment(c, center, tip, thickness, color);
    }
    points
}
