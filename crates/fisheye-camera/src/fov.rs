//! The field of view an image actually covers, measured on its valid pixels
//! (`docs/conventions.md` §2, "Field of view").
//!
//! `2·θ_max` is the range of the *model*; a real fisheye image usually ends well inside it (WoodScape's
//! cameras have `θ_max = π`, so `2·θ_max` says 360°). [`FieldOfView`] measures the image instead.

use crate::Camera;

/// Distance (pixels) between consecutive samples along a measuring line or the image border.
const SAMPLE_STEP: f64 = 0.25;
/// A valid/invalid transition is bisected until its bracket is this short (pixels).
const BOUNDARY_TOL: f64 = 1e-9;

/// The field of view an image covers, from its valid pixels (those [`Camera::unproject`] accepts;
/// `docs/conventions.md` §2: nothing beyond `θ_max` belongs to the image). All values in **degrees**.
///
/// Convention (`docs/conventions.md` §1: integer coordinates are pixel centres): the image is the
/// rectangle spanned by its outermost pixel centres, `[0, W−1] × [0, H−1]`, and only its valid points
/// count. Where the model's valid disc ends inside that rectangle the measurement ends exactly at the
/// disc's edge (located by bisection to 1e-9 px), so a camera whose disc lies inside the image gives
/// `2·θ_max` on every line.
///
/// - `horizontal_deg`, `vertical_deg`, `diagonal_deg`: measured along a straight line through the
///   principal point (the projection of the optical axis): the row `y = cy`, the column `x = cx`, and
///   the two lines parallel to the image diagonals, directions `(W−1, ±(H−1))` (through the corner
///   pixel centres when the principal point is the image centre). `diagonal_deg` is the larger of the
///   two. Along such a line every ray lies in one plane with the optical axis, so each point has a
///   signed angle `φ = ±θ` (θ = angle from the optical axis, the sign telling the side of the
///   principal point), and the field of view is `max φ − min φ` over the line's valid points. When the
///   two ends lie on opposite sides of the principal point that is `θ_left + θ_right` — what "a 190°
///   fisheye" means, and it can exceed 180° (up to 360°); when both lie on the same side it is the
///   plain angle between the two end rays, `atan2(|a×b|, a·b)`.
/// - `max_off_axis_deg`: the largest angle θ from the optical axis of any valid point of the image:
///   the border is sampled every 0.25 px (corners included), and where a border point is invalid the
///   outermost valid point on its segment from the principal point is taken (so a valid disc that ends
///   inside the image gives `θ_max`).
///
/// `None` when no valid point lies on the line (e.g. the principal point's row is outside the image)
/// or, for `max_off_axis_deg`, in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldOfView {
    /// Along the row through the principal point, degrees.
    pub horizontal_deg: Option<f64>,
    /// Along the column through the principal point, degrees.
    pub vertical_deg: Option<f64>,
    /// Along the lines through the principal point parallel to the image diagonals (the larger of
    /// the two), degrees.
    pub diagonal_deg: Option<f64>,
    /// Largest angle from the optical axis of a valid point of the image, degrees.
    pub max_off_axis_deg: Option<f64>,
}

/// Angle of a unit ray from the optical axis, radians.
fn off_axis(r: [f64; 3]) -> f64 {
    r[0].hypot(r[1]).atan2(r[2])
}

fn lerp(a: [f64; 2], b: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
}

/// The ray of the last valid point of the segment `valid → invalid` (bisection to [`BOUNDARY_TOL`]).
fn valid_limit<C: Camera + ?Sized>(cam: &C, valid: [f64; 2], invalid: [f64; 2]) -> [f64; 3] {
    let mut lo_ray = cam.unproject(valid).expect("valid_limit: start point must be valid");
    let len = (invalid[0] - valid[0]).hypot(invalid[1] - valid[1]);
    let (mut lo, mut hi) = (0.0, 1.0);
    while (hi - lo) * len > BOUNDARY_TOL {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        match cam.unproject(lerp(valid, invalid, mid)) {
            Some(r) => (lo, lo_ray) = (mid, r),
            None => hi = mid,
        }
    }
    lo_ray
}

/// The parameter range `[t0, t1]` of `p + t·d` inside the rectangle `[0, max[0]] × [0, max[1]]`.
fn clip_line(p: [f64; 2], d: [f64; 2], max: [f64; 2]) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..2 {
        if d[k] == 0.0 {
            if !(0.0..=max[k]).contains(&p[k]) {
                return None;
            }
        } else {
            let (a, b) = ((0.0 - p[k]) / d[k], (max[k] - p[k]) / d[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// Field of view (radians) along the line `pp + t·d` clipped to the pixel-centre rectangle:
/// `max φ − min φ` of the signed angles `φ = sign(t)·θ` of its valid points.
fn line_fov<C: Camera + ?Sized>(cam: &C, pp: [f64; 2], d: [f64; 2], max: [f64; 2]) -> Option<f64> {
    let dlen = d[0].hypot(d[1]);
    if !(dlen > 0.0) {
        return None;
    }
    let (t0, t1) = clip_line(pp, d, max)?;
    let n = (((t1 - t0) * dlen / SAMPLE_STEP).ceil() as usize).max(1);
    let at = |i: usize| if i == n { t1 } else { t0 + (t1 - t0) * i as f64 / n as f64 };
    let point = |t: f64| [pp[0] + t * d[0], pp[1] + t * d[1]];
    let signed = |t: f64, r: [f64; 3]| if t < 0.0 { -off_axis(r) } else { off_axis(r) };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut add = |phi: f64| {
        lo = lo.min(phi);
        hi = hi.max(phi);
    };
    let mut prev: Option<(f64, Option<[f64; 3]>)> = None;
    for i in 0..=n {
        let t = at(i);
        let ray = cam.unproject(point(t));
        if let Some(r) = ray {
            add(signed(t, r));
        }
        if let Some((tp, rp)) = prev {
            // A validity transition between two samples: the exact edge of the valid part.
            match (rp.is_some(), ray.is_some()) {
                (true, false) => add(signed(tp, valid_limit(cam, point(tp), point(t)))),
                (false, true) => add(signed(t, valid_limit(cam, point(t), point(tp)))),
                _ => {}
            }
        }
        prev = Some((t, ray));
    }
    (hi >= lo).then_some(hi - lo)
}

/// Points every ≤ [`SAMPLE_STEP`] px around the border of `[0, max[0]] × [0, max[1]]`, corners
/// included, in order around it (the last one is followed by the first).
fn border_samples(max: [f64; 2]) -> Vec<[f64; 2]> {
    let corners = [[0.0, 0.0], [max[0], 0.0], [max[0], max[1]], [0.0, max[1]], [0.0, 0.0]];
    let mut out = Vec::new();
    for w in corners.windows(2) {
        let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        let n = (len / SAMPLE_STEP).ceil() as usize;
        out.extend((0..n).map(|i| lerp(w[0], w[1], i as f64 / n as f64)));
    }
    if out.is_empty() {
        out.push([0.0, 0.0]); // a 1×1 image
    }
    out
}

/// Largest angle (radians) from the optical axis of a valid point of the pixel-centre rectangle.
fn max_off_axis<C: Camera + ?Sized>(cam: &C, pp: Option<[f64; 2]>, max: [f64; 2]) -> Option<f64> {
    let border = border_samples(max);
    let rays: Vec<Option<[f64; 3]>> = border.iter().map(|&p| cam.unproject(p)).collect();
    // The principal point, when it is a valid point of the image, reaches every invalid border point.
    let centre = pp.filter(|p| {
        (0.0..=max[0]).contains(&p[0]) && (0.0..=max[1]).contains(&p[1]) && cam.unproject(*p).is_some()
    });
    let mut best: Option<f64> = None;
    let mut add = |r: [f64; 3]| best = Some(best.map_or(off_axis(r), |b: f64| b.max(off_axis(r))));
    for i in 0..border.len() {
        let j = (i + 1) % border.len();
        match (rays[i], rays[j]) {
            (Some(a), None) => {
                add(a);
                add(valid_limit(cam, border[i], border[j]));
            }
            (None, Some(_)) => add(valid_limit(cam, border[j], border[i])),
            (Some(a), Some(_)) => add(a),
            (None, None) => {}
        }
        if let (None, Some(c)) = (rays[i], centre) {
            add(valid_limit(cam, c, border[i]));
        }
    }
    best
}

/// [`FieldOfView`] of `cam` (the body of [`Camera::field_of_view`]).
pub(crate) fn field_of_view<C: Camera + ?Sized>(cam: &C) -> FieldOfView {
    let [w, h] = cam.size();
    let max = [w as f64 - 1.0, h as f64 - 1.0];
    let pp = cam.project([0.0, 0.0, 1.0]);
    let deg = |v: Option<f64>| v.map(f64::to_degrees);
    let along = |d: [f64; 2]| pp.and_then(|p| line_fov(cam, p, d, max));
    let diagonal = match (along([max[0], max[1]]), along([max[0], -max[1]])) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    FieldOfView {
        horizontal_deg: deg(along([1.0, 0.0])),
        vertical_deg: deg(along([0.0, 1.0])),
        diagonal_deg: deg(diagonal),
        max_off_axis_deg: deg(max_off_axis(cam, pp, max)),
    }
}
