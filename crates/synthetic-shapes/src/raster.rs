//! Anti-aliased rasterisation on a [`Canvas`]: filled polygons, thick line segments, filled ellipses
//! and discs. Each primitive is a signed distance `d` (pixels, negative inside) evaluated at pixel
//! centres; the pixel's coverage is `clamp(0.5 − d, 0, 1)`, the area of a unit pixel on the inner side
//! of a straight edge through it (exact along edges; a pixel at a convex corner gets slightly more
//! than its true share, e.g. 1/2 instead of 1/4 for a right angle through its centre). All coordinates are pixels (`docs/conventions.md` §1).

use crate::canvas::Canvas;
use crate::geometry::{dist_point_segment, point_in_polygon, Pt};

#[inline]
fn coverage_from_distance(d: f64) -> f32 {
    (0.5 - d).clamp(0.0, 1.0) as f32
}

/// Signed distance from `p` to the boundary of the polygon `poly` (even–odd rule; negative inside).
pub fn polygon_signed_distance(poly: &[Pt], p: Pt) -> f64 {
    let n = poly.len();
    let d = (0..n).map(|i| dist_point_segment(p, poly[i], poly[(i + 1) % n])).fold(f64::INFINITY, f64::min);
    if point_in_polygon(poly, p) {
        -d
    } else {
        d
    }
}

fn bbox(points: &[Pt]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Fill the polygon `poly` (any simple or self-touching vertex list) with `color`.
pub fn fill_polygon(c: &mut Canvas, poly: &[Pt], color: f32) {
    fill_polygon_with(c, poly, |_, _| color);
}

/// Fill the polygon `poly` with a per-pixel colour `color(x, y)` (e.g. a texture).
pub fn fill_polygon_with(c: &mut Canvas, poly: &[Pt], color: impl Fn(usize, usize) -> f32) {
    if poly.len() < 3 {
        return;
    }
    let (lo, hi) = bbox(poly);
    if let Some(rect) = c.rect_around(lo, hi, 1.0) {
        c.paint_with(rect, |x, y| coverage_from_distance(polygon_signed_distance(poly, [x, y])), color);
    }
}

/// Draw the segment `a`–`b` of width `thickness` px with round caps (the set of points within
/// `thickness / 2` of the segment).
pub fn draw_segment(c: &mut Canvas, a: Pt, b: Pt, thickness: f64, color: f32) {
    let half = 0.5 * thickness;
    let (lo, hi) = bbox(&[a, b]);
    if let Some(rect) = c.rect_around(lo, hi, half + 1.0) {
        c.paint(rect, color, |x, y| coverage_from_distance(dist_point_segment([x, y], a, b) - half));
    }
}

/// Fill the ellipse of centre `center`, semi-axes `axes = [a, b]` (px) and rotation `angle` (radians,
/// the `a` axis turned from +x towards +y).
pub fn fill_ellipse(c: &mut Canvas, center: Pt, axes: [f64; 2], angle: f64, color: f32) {
    let (s, co) = angle.sin_cos();
    let r = axes[0].max(axes[1]);
    let coverage = |x: f64, y: f64| {
        let (dx, dy) = (x - center[0], y - center[1]);
        let u = co * dx + s * dy;
        let v = -s * dx + co * dy;
        let (a2, b2) = (axes[0] * axes[0], axes[1] * axes[1]);
        let f = u * u / a2 + v * v / b2 - 1.0;
        let g = 2.0 * ((u / a2).powi(2) + (v / b2).powi(2)).sqrt();
        // First-order distance to the level set f = 0; deep inside, the gradient vanishes.
        let d = if g > 1e-12 { f / g } else { -r };
        coverage_from_distance(d)
    };
    if let Some(rect) = c.rect_around([center[0] - r, center[1] - r], [center[0] + r, center[1] + r], 1.0) {
        c.paint(rect, color, coverage);
    }
}

/// Fill the disc of centre `center` and radius `r` px.
pub fn fill_disc(c: &mut Canvas, center: Pt, r: f64, color: f32) {
    if let Some(rect) = c.rect_around([center[0] - r, center[1] - r], [center[0] + r, center[1] + r], 1.0) {
        c.paint(rect, color, |x, y| {
            coverage_from_distance(((x - center[0]).powi(2) + (y - center[1]).powi(2)).sqrt() - r)
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sum(c: &Canvas) -> f64 {
        c.data.iter().map(|&v| v as f64).sum()
    }

    #[test]
    fn axis_aligned_square_has_exact_area_and_half_covered_edges() {
        // Square [2.0, 7.0] × [3.0, 6.0]: edges through pixel centres, so edge pixels are half covered.
        // The distance rule gives the four corner pixels 1/2 instead of their true 1/4: area 15 + 1.
        let mut c = Canvas::filled(10, 10, 0.0);
        fill_polygon(&mut c, &[[2.0, 3.0], [7.0, 3.0], [7.0, 6.0], [2.0, 6.0]], 1.0);
        assert!((sum(&c) - 16.0).abs() < 1e-4, "area {}", sum(&c));
        assert!((c.get(4, 4) - 1.0).abs() < 1e-6);
        assert!((c.get(4, 3) - 0.5).abs() < 1e-6);
        assert_eq!(c.get(0, 0), 0.0);
    }

    #[test]
    fn triangle_area_matches_shoelace() {
        let tri: [[f64; 2]; 3] = [[3.2, 4.1], [40.7, 9.3], [17.9, 33.6]];
        let area = 0.5
            * ((tri[1][0] - tri[0][0]) * (tri[2][1] - tri[0][1])
                - (tri[2][0] - tri[0][0]) * (tri[1][1] - tri[0][1]))
                .abs();
        let mut c = Canvas::filled(48, 40, 0.0);
        fill_polygon(&mut c, &tri, 1.0);
        assert!((sum(&c) - area).abs() / area < 0.01, "{} vs {area}", sum(&c));
    }

    #[test]
    fn disc_and_ellipse_areas() {
        let mut c = Canvas::filled(40, 40, 0.0);
        fill_disc(&mut c, [20.3, 19.6], 8.0, 1.0);
        let want = std::f64::consts::PI * 64.0;
        assert!((sum(&c) - want).abs() / want < 0.01);
        let mut e = Canvas::filled(60, 60, 0.0);
        fill_ellipse(&mut e, [30.0, 30.0], [20.0, 7.0], 0.6, 1.0);
        let want = std::f64::consts::PI * 140.0;
        assert!((sum(&e) - want).abs() / want < 0.02, "{} vs {want}", sum(&e));
    }

    #[test]
    fn segment_area_is_length_times_width_plus_caps() {
        let mut c = Canvas::filled(60, 30, 0.0);
        draw_segment(&mut c, [10.0, 10.0], [50.0, 20.0], 3.0, 1.0);
        let len = (40.0f64 * 40.0 + 100.0).sqrt();
        let want = len * 3.0 + std::f64::consts::PI * 1.5 * 1.5;
        assert!((sum(&c) - want).abs() / want < 0.02, "{} vs {want}", sum(&c));
    }
}
