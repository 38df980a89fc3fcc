//! Sub-pixel refinement of keypoints on a dense score map (`docs/conventions.md` §5).
//!
//! NMS keeps points on integer pixels, whose centres are the integers (`docs/conventions.md` §1). The
//! refinement fits a 2-D quadratic to the logarithm of the 3×3 neighbourhood of each kept point (its
//! second-order Taylor expansion by central differences: a Gaussian peak fit, exact for a sampled
//! Gaussian) and moves the point to the quadratic's maximum, at most [`MAX_OFFSET`] px along each
//! axis: a refined point stays in the pixel it was selected at, so the NMS, border and mask decisions
//! taken on the integer point still hold for it. On the validation data the fit on the logarithm
//! localised the networks' matches better than the same fit on the scores themselves and than a
//! soft-argmax over the window (`docs/protocol.md`).

use crate::Detections;

/// The largest move along each axis, pixels: half a pixel, the edge of the point's own pixel.
pub const MAX_OFFSET: f32 = 0.5;

/// The sub-pixel offset `[dx, dy]` (pixels, each within ±[`MAX_OFFSET`]) of the maximum at pixel
/// `(x, y)` of a `width × height` row-major score map.
///
/// The values fitted are `ln s` of the neighbourhood's scores `s` when all of them are positive (a
/// probability map), else the scores themselves (a map with zeros or negative values). The fit is
/// the quadratic through the 3×3 neighbourhood's central differences: gradient `g`, Hessian `H`,
/// offset `−H⁻¹g` when `H` is negative definite (a true maximum). Otherwise each axis is fitted alone
/// (the parabola through its three values, where it curves down). An axis on the image edge (no
/// neighbour on one side), a flat or rising axis, and non-finite values give no move along that
/// axis, so the offset is never NaN.
pub fn refine_offset(map: &[f32], width: usize, height: usize, x: usize, y: usize) -> [f32; 2] {
    assert_eq!(map.len(), width * height, "refine_offset: map is not width × height");
    assert!(x < width && y < height, "refine_offset: ({x}, {y}) outside the {width}×{height} map");
    let (xs, ys) =
        (x.saturating_sub(1)..=(x + 1).min(width - 1), y.saturating_sub(1)..=(y + 1).min(height - 1));
    let positive = ys.clone().all(|yy| xs.clone().all(|xx| map[yy * width + xx] > 0.0));
    let f = |xx: usize, yy: usize| -> f64 {
        let v = map[yy * width + xx] as f64;
        if positive {
            v.ln()
        } else {
            v
        }
    };
    let c = f(x, y);
    let interior_x = x > 0 && x + 1 < width;
    let interior_y = y > 0 && y + 1 < height;
    // Per-axis central differences: (gradient, second derivative), `None` on an edge.
    let axis_x = interior_x.then(|| {
        let (l, r) = (f(x - 1, y), f(x + 1, y));
        ((r - l) / 2.0, r - 2.0 * c + l)
    });
    let axis_y = interior_y.then(|| {
        let (u, d) = (f(x, y - 1), f(x, y + 1));
        ((d - u) / 2.0, d - 2.0 * c + u)
    });
    let parabola = |a: Option<(f64, f64)>| match a {
        Some((g, h)) if h < 0.0 && g.is_finite() => -g / h,
        _ => 0.0,
    };
    let mut offset = [parabola(axis_x), parabola(axis_y)];
    if let (Some((gx, hxx)), Some((gy, hyy))) = (axis_x, axis_y) {
        let hxy = (f(x + 1, y + 1) - f(x + 1, y - 1) - f(x - 1, y + 1) + f(x - 1, y - 1)) / 4.0;
        let det = hxx * hyy - hxy * hxy;
        if hxx < 0.0 && det > 0.0 {
            let full = [-(hyy * gx - hxy * gy) / det, -(hxx * gy - hxy * gx) / det];
            if full.iter().all(|v| v.is_finite()) {
                offset = full;
            }
        }
    }
    let clamp = |v: f64| if v.is_finite() { (v as f32).clamp(-MAX_OFFSET, MAX_OFFSET) } else { 0.0 };
    [clamp(offset[0]), clamp(offset[1])]
}

/// Refine every point of `det` (integer pixels of the map, as [`crate::select_from_score_map`]
/// gives them) by [`refine_offset`] on `map`; scores and order are kept. Descriptors are not
/// touched: a detector that samples them at the points samples after this.
pub fn refine_on_score_map(det: &mut Detections, map: &[f32], width: usize, height: usize) {
    for p in &mut det.points {
        debug_assert!(
            p[0].fract() == 0.0 && p[1].fract() == 0.0,
            "refine_on_score_map: {p:?} is not a pixel"
        );
        let (x, y) = (p[0].round() as usize, p[1].round() as usize);
        let d = refine_offset(map, width, height, x, y);
        *p = [x as f32 + d[0], y as f32 + d[1]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w × h` map of a sampled 2-D Gaussian of peak 0.8 centred at `c` (pixels), standard
    /// deviations `s` along x and y.
    fn gaussian(w: usize, h: usize, c: [f64; 2], s: [f64; 2]) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (dx, dy) = ((i % w) as f64 - c[0], (i / w) as f64 - c[1]);
                (0.8 * (-0.5 * (dx * dx / (s[0] * s[0]) + dy * dy / (s[1] * s[1]))).exp()) as f32
            })
            .collect()
    }

    fn argmax(map: &[f32], w: usize) -> (usize, usize) {
        let i = (0..map.len()).max_by(|&a, &b| map[a].total_cmp(&map[b])).unwrap();
        (i % w, i / w)
    }

    #[test]
    fn a_sampled_gaussian_peak_is_found_within_tolerance_and_better_than_its_pixel() {
        let (w, h) = (21, 17);
        let (mut refined_sum, mut integer_sum, mut n) = (0.0, 0.0, 0.0);
        for (k, s) in [[1.0, 1.0], [1.5, 1.2], [0.8, 1.3]].iter().enumerate() {
            for i in 0..9 {
                for j in 0..9 {
                    // true centres on a grid of offsets in (−0.5, 0.5) around pixel (10, 8)
                    let c = [10.0 + (i as f64 - 4.0) / 9.0 + 0.01 * k as f64, 8.0 + (j as f64 - 4.0) / 9.0];
                    let map = gaussian(w, h, c, *s);
                    let (x, y) = argmax(&map, w);
                    let d = refine_offset(&map, w, h, x, y);
                    let got = [x as f64 + d[0] as f64, y as f64 + d[1] as f64];
                    let err = (got[0] - c[0]).hypot(got[1] - c[1]);
                    let int_err = (x as f64 - c[0]).hypot(y as f64 - c[1]);
                    assert!(err < TOLERANCE_PX, "centre {c:?}, σ {s:?}: refined {got:?}, error {err:.4} px");
                    assert!(
                        err <= int_err + 1e-6,
                        "centre {c:?}: refined {err:.4} px, pixel {int_err:.4} px"
                    );
                    refined_sum += err;
                    integer_sum += int_err;
                    n += 1.0;
                }
            }
        }
        let (refined, integer) = (refined_sum / n, integer_sum / n);
        assert!(refined < integer / 100.0, "mean error refined {refined:.4} px vs pixel {integer:.4} px");
    }

    #[test]
    fn a_neighbourhood_with_non_positive_scores_is_fitted_on_the_scores_themselves() {
        // a quadratic peak at (4.3, 2.8) that goes negative at the window's corners: no logarithm,
        // and the quadratic fit on the scores is exact for it
        let (w, h, c) = (9usize, 6usize, [4.3, 2.8]);
        let map: Vec<f32> = (0..w * h)
            .map(|i| {
                let (dx, dy) = ((i % w) as f64 - c[0], (i / w) as f64 - c[1]);
                (0.5 - 0.2 * (dx * dx + 2.0 * dy * dy) + 0.05 * dx * dy) as f32
            })
            .collect();
        assert!(map[w + 3] < 0.0 && map[3 * w + 5] > 0.0, "a negative corner in the window");
        let d = refine_offset(&map, w, h, 4, 3);
        // the maximum of 0.5 − 0.2(u² + 2v²) + 0.05uv is at u = v = 0
        assert!((4.0 + d[0] as f64 - c[0]).abs() < 1e-4 && (3.0 + d[1] as f64 - c[1]).abs() < 1e-4, "{d:?}");
    }

    /// The largest error on sampled Gaussians (σ from 0.8 to 1.5 px): the fit on their logarithm
    /// is exact up to the rounding of the `f32` map.
    const TOLERANCE_PX: f64 = 1e-3;

    #[test]
    fn a_peak_on_the_border_moves_only_along_the_border() {
        // peak on the left edge (x = 0), true centre at (−0.3, 4.2): no x neighbour on the left,
        // so x stays; y is refined
        let (w, h) = (8, 9);
        let map = gaussian(w, h, [-0.3, 4.2], [1.0, 1.0]);
        assert_eq!(argmax(&map, w), (0, 4));
        let d = refine_offset(&map, w, h, 0, 4);
        assert_eq!(d[0], 0.0);
        assert!((d[1] - 0.2).abs() < TOLERANCE_PX as f32, "{d:?}");
        // a corner: no move at all; a 1 × 1 map too
        let map = gaussian(w, h, [7.2, 8.4], [1.0, 1.0]);
        assert_eq!(refine_offset(&map, w, h, 7, 8), [0.0, 0.0]);
        assert_eq!(refine_offset(&[0.5], 1, 1, 0, 0), [0.0, 0.0]);
    }

    #[test]
    fn flat_maps_plateaus_and_non_finite_values_never_move_a_point_to_nan() {
        let flat = vec![0.25f32; 25];
        assert_eq!(refine_offset(&flat, 5, 5, 2, 2), [0.0, 0.0]);
        let zero = vec![0f32; 25];
        assert_eq!(refine_offset(&zero, 5, 5, 2, 2), [0.0, 0.0]);
        // a plateau along x (a ridge): no curvature along x, none along y → no move
        let mut ridge = vec![0f32; 25];
        for x in 0..5 {
            ridge[2 * 5 + x] = 0.7;
        }
        let d = refine_offset(&ridge, 5, 5, 2, 2);
        assert_eq!(d[0], 0.0);
        assert!(d[1].abs() < 1e-6, "{d:?}");
        // NaN and infinite neighbours: finite, within the clamp
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut m = gaussian(5, 5, [2.2, 1.9], [1.0, 1.0]);
            m[2 * 5 + 3] = bad;
            m[5 + 1] = bad;
            let d = refine_offset(&m, 5, 5, 2, 2);
            assert!(d.iter().all(|v| v.is_finite() && v.abs() <= MAX_OFFSET), "{bad}: {d:?}");
        }
    }

    #[test]
    fn the_offset_is_clamped_to_half_a_pixel() {
        // (2, 2) is not the maximum: the peak lies 0.9 px to its right (NMS with a small box can
        // keep such a point when a larger neighbour was itself suppressed)
        let map = gaussian(7, 5, [2.9, 2.0], [1.0, 1.0]);
        let d = refine_offset(&map, 7, 5, 2, 2);
        assert_eq!(d[0], MAX_OFFSET);
        assert!(d[1].abs() < 1e-6, "{d:?}");
        let map = gaussian(7, 5, [1.1, 1.2], [1.0, 1.0]);
        assert_eq!(refine_offset(&map, 7, 5, 2, 2), [-MAX_OFFSET, -MAX_OFFSET]);
    }

    #[test]
    fn refining_detections_keeps_order_scores_and_pixels() {
        let (w, h) = (24, 16);
        let mut map = gaussian(w, h, [5.3, 4.6], [1.0, 1.0]);
        for (m, g) in map.iter_mut().zip(gaussian(w, h, [17.8, 11.1], [1.2, 1.0])) {
            *m = m.max(g * 0.6);
        }
        let mut det = crate::select_from_score_map(&map, w, h, 4, 2, 0);
        assert_eq!(det.points, vec![[5.0, 5.0], [18.0, 11.0]]);
        let scores = det.scores.clone();
        refine_on_score_map(&mut det, &map, w, h);
        assert_eq!(det.scores, scores);
        for (p, c) in det.points.iter().zip([[5.3, 4.6], [17.8, 11.1]]) {
            let err = (p[0] as f64 - c[0]).hypot(p[1] as f64 - c[1]);
            assert!(err < TOLERANCE_PX, "{p:?} vs {c:?}");
        }
    }
}
