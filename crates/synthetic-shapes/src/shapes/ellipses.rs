//! Up to 20 non-overlapping filled ellipses; no interest points (a smooth outline has no corner).

use super::{levels_at, min_dim, ShapeConfig};
use crate::canvas::Canvas;
use crate::color::contrasting;
use crate::geometry::{dist, Pt};
use crate::raster::fill_ellipse;
use rand::Rng;

/// Semi-axes `max(U·d, d/5)` with `d` = a quarter of the smaller side, centres at least one radius
/// from the border, rotation `U[0°, 90°)`; an ellipse whose bounding circle meets an earlier one is
/// skipped.
pub(super) fn draw_ellipses<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, cfg: &ShapeConfig) -> Vec<Pt> {
    let d = min_dim(c) / 4.0;
    let mut placed: Vec<(Pt, f64)> = Vec::new();
    for _ in 0..20 {
        let ax = (rng.random::<f64>() * d).max(d / 5.0);
        let ay = (rng.random::<f64>() * d).max(d / 5.0);
        let r = ax.max(ay);
        let (w, h) = (c.width as f64, c.height as f64);
        if w <= 2.0 * r || h <= 2.0 * r {
            continue;
        }
        let center = [rng.random_range(r..w - r), rng.random_range(r..h - r)];
        let angle = rng.random::<f64>() * std::f64::consts::FRAC_PI_2;
        if placed.iter().any(|&(p, pr)| dist(p, center) < r + pr) {
            continue;
        }
        let probes = [center, [center[0] + r, center[1]], [center[0] - r, center[1]]];
        let color = contrasting(rng, &levels_at(c, &probes), cfg.min_contrast);
        fill_ellipse(c, center, [ax, ay], angle, color);
        placed.push((center, r));
    }
    Vec::new()
}
