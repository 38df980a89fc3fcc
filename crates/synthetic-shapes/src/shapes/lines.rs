//! Random non-touching line segments; interest points are the segment ends.

use super::{levels_at, stroke, ShapeConfig};
use crate::canvas::Canvas;
use crate::color::contrasting;
use crate::geometry::{dist, dist_point_segment, segments_intersect, Pt};
use crate::raster::draw_segment;
use rand::Rng;

/// Distance between two closed segments.
pub(super) fn segment_distance(a: Pt, b: Pt, c: Pt, d: Pt) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    dist_point_segment(a, c, d)
        .min(dist_point_segment(b, c, d))
        .min(dist_point_segment(c, a, b))
        .min(dist_point_segment(d, a, b))
}

/// Up to 9 segments with ends uniform in the image, width 1–2 % of the smaller side; a segment that
/// would touch (within its width plus 2 px) an earlier one, or is shorter than three widths, is skipped.
pub(super) fn draw_lines<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, cfg: &ShapeConfig) -> Vec<Pt> {
    let n = rng.random_range(1..10);
    let (w, h) = ((c.width - 1) as f64, (c.height - 1) as f64);
    let mut segments: Vec<(Pt, Pt, f64)> = Vec::new();
    let mut points = Vec::new();
    for _ in 0..n {
        let a = [rng.random_range(0.0..=w), rng.random_range(0.0..=h)];
        let b = [rng.random_range(0.0..=w), rng.random_range(0.0..=h)];
        let thickness = stroke(rng, c, [0.01, 0.02]);
        if dist(a, b) < 3.0 * thickness {
            continue;
        }
        if segments.iter().any(|&(p, q, t)| segment_distance(a, b, p, q) < 0.5 * (t + thickness) + 2.0) {
            continue;
        }
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let color = contrasting(rng, &levels_at(c, &[a, b, mid]), cfg.min_contrast);
        draw_segment(c, a, b, thickness, color);
        segments.push((a, b, thickness));
        points.extend([a, b]);
    }
    points
}
