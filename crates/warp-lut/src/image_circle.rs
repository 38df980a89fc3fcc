//! The image circle of a fisheye frame: the disc the lens actually lights, found in one grey image
//! of the full frame (`docs/formats.md`, "Keypoint masks").
//!
//! A fisheye lens lights a disc that is often smaller than the camera model's range: the corners
//! are black, yet the model can unproject every pixel. [`image_circle`] finds the lit area:
//!
//! 1. **The border's statistics.** `B` is the frame's outermost ring of pixels. Its dark level `d`
//!    is the 10th percentile of `B`, its noise `σ` is 1.4826 × the median absolute deviation of its
//!    dark pixels (those at most `d + 24`). The threshold is `t = d + max(12, 6σ)`: above the dark
//!    level by a margin JPEG noise and ringing do not reach. Percentiles, not the mean, so that
//!    where the lit disc (or a slightly lit vignette edge) reaches the frame's edge, it does not
//!    move the dark level.
//! 2. **A dark border or none.** The frame has a dark border when `d` is at most half the lit level
//!    `L` (the median of the centred rectangle of half the frame's width and height) and each of
//!    the four corners is dark (the median of its 5×5 patch is at most `t`). Without one the lit
//!    area is the full frame, and [`ImageCircle::border`] says so.
//! 3. **Outside.** The pixels connected to the border through dark pixels (`≤ t`, 4-connected,
//!    starting from the dark pixels of the ring) are outside. Everything else is lit: lit regions
//!    of less than 5 % of the largest one (speckle, text in the black corners) are dropped, and holes
//!    are filled, so a dark object inside the disc stays in it; one that touches the rim is
//!    connected to the outside and leaves it (so do the dark parts of the scene at the rim).
//! 4. **The camera.** With a camera, only its valid pixels (`unproject` defined: the model's θ
//!    range) stay lit.
//! 5. **Erosion** by a Euclidean disc of `erode` px ([`Mask::eroded`]; the frame's own edge does not
//!    erode), the protocols' 4 px ([`DEFAULT_EROSION_PX`]) by default.
//!
//! The summary fits a circle to the final mask's boundary — the midpoints between a set pixel and an
//! unset 4-neighbour inside the frame — robustly: circles through three boundary points drawn with a
//! fixed seed, the one with the most points within `max(2, r/100)` px refitted by least squares
//! (algebraic, then geometric) to those points. It is reported when the mask is disc-like: it covers
//! at least 75 % of the circle's disc (inside the frame) and at most 2 % of it lies beyond the
//! circle.

use crate::Mask;
use anyhow::{ensure, Result};
use fisheye_camera::Camera;
use image::GrayImage;
use rayon::prelude::*;

/// The protocols' border (`docs/conventions.md` §6): keypoints stay 4 px away from the image edge,
/// and an automatic mask stays 4 px inside the lit area.
pub const DEFAULT_EROSION_PX: u32 = 4;

/// The least margin of the threshold above the dark level, in grey levels.
const MIN_MARGIN: f64 = 12.0;
/// Border pixels up to this far above the dark level measure its noise.
const DARK_BAND: u8 = 24;
/// Lit regions smaller than this fraction of the largest one are dropped.
const MIN_REGION: f64 = 0.05;
/// A mask is disc-like when it covers at least this fraction of its circle's disc…
const DISC_COVERAGE: f64 = 0.75;
/// … and at most this fraction of it lies beyond the circle (by more than the tolerance).
const DISC_SPILL: f64 = 0.02;
/// Random three-point circles tried by the robust fit.
const RANSAC_DRAWS: usize = 500;

/// The grey levels [`image_circle`] read off the frame (0..=255).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BorderLevels {
    /// `d`: the 10th percentile of the outermost ring of pixels.
    pub dark_level: u8,
    /// `σ`: the noise of the border's dark pixels (robust standard deviation).
    pub noise: f64,
    /// `L`: the median of the centred rectangle of half the frame's sides.
    pub lit_level: u8,
    /// `t`: pixels at most this bright are dark.
    pub threshold: u8,
    /// Whether the frame has a dark border; without one the lit area is the full frame.
    pub dark: bool,
}

/// A circle fitted to a mask's boundary, in pixels (`docs/conventions.md` §1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    pub centre: [f64; 2],
    pub radius: f64,
    /// RMS distance from the circle of the boundary points on it (within `max(2, r/100)` px).
    pub rms: f64,
    /// The fraction of the boundary points on the circle (the rest: notches, corners of the frame's
    /// edge).
    pub on_circle: f64,
    /// The fraction of the disc (inside the frame) that the mask covers.
    pub coverage: f64,
}

/// The lit area of a frame and what was measured to find it.
#[derive(Clone, Debug)]
pub struct ImageCircle {
    /// The frame's size; set where keypoints may be.
    pub mask: Mask,
    /// Set pixels of `mask` over all pixels.
    pub lit_fraction: f64,
    /// The circle of `mask`'s boundary, when the area is disc-like (`None` for the full frame too).
    pub circle: Option<Circle>,
    pub border: BorderLevels,
    /// The fraction of the frame the camera model can unproject (`None` without a camera).
    pub camera_valid_fraction: Option<f64>,
    /// The erosion applied, in px.
    pub erosion_px: u32,
}

impl ImageCircle {
    /// One line for the user: lit fraction, circle (or why there is none) and erosion.
    pub fn summary(&self) -> String {
        let [w, h] = self.mask.size();
        let area = if self.border.dark {
            format!("image circle of {w}×{h}: lit fraction {:.3}", self.lit_fraction)
        } else {
            format!(
                "no dark border in {w}×{h} (dark level {} above half the centre's {} or a lit corner): the full frame is lit, lit fraction {:.3}",
                self.border.dark_level, self.border.lit_level, self.lit_fraction
            )
        };
        let circle = match &self.circle {
            Some(c) => format!(
                "circle centre ({:.1}, {:.1}) radius {:.1} px (boundary on it {:.0} %, rms {:.2} px; covers {:.0} % of its disc)",
                c.centre[0],
                c.centre[1],
                c.radius,
                100.0 * c.on_circle,
                c.rms,
                100.0 * c.coverage
            ),
            None if self.lit_fraction >= 1.0 => "no boundary".to_string(),
            None => "not disc-like".to_string(),
        };
        let camera = match self.camera_valid_fraction {
            Some(f) if f < 1.0 => format!(", camera-valid {f:.3}"),
            _ => String::new(),
        };
        format!(
            "{area}{camera}; {circle}; eroded {} px; threshold {} (dark {}, noise {:.1}, lit {})",
            self.erosion_px,
            self.border.threshold,
            self.border.dark_level,
            self.border.noise,
            self.border.lit_level
        )
    }
}

/// The lit area of `grey`, a whole frame: see the module documentation for the rule. With a
/// `camera` (of the frame's size), only its valid pixels stay; then the area is eroded by `erode` px.
pub fn image_circle(grey: &GrayImage, camera: Option<&dyn Camera>, erode: u32) -> Result<ImageCircle> {
    let size = [grey.width(), grey.height()];
    ensure!(size[0] > 0 && size[1] > 0, "an empty image has no image circle");
    if let Some(cam) = camera {
        let cs = cam.size();
        ensure!(
            cs == size,
            "the camera is {}×{}, the image {}×{}: the image circle is found on the camera's full frame",
            cs[0],
            cs[1],
            size[0],
            size[1]
        );
    }
    let border = border_levels(grey);
    let n = size[0] as usize * size[1] as usize;
    let mut lit = if border.dark { lit_area(grey, border.threshold) } else { vec![true; n] };
    let camera_valid_fraction = camera.map(|cam| {
        let valid = valid_pixels(cam);
        let count = valid.iter().filter(|&&v| v).count();
        lit.iter_mut().zip(&valid).for_each(|(l, v)| *l &= *v);
        count as f64 / n as f64
    });
    let mask = Mask::new(size, lit).eroded(erode);
    let lit_fraction = mask.count() as f64 / n as f64;
    let circle = fit_boundary_circle(&mask);
    Ok(ImageCircle { mask, lit_fraction, circle, border, camera_valid_fraction, erosion_px: erode })
}

/// A grey-level histogram.
struct Histogram([u64; 256], u64);

impl Histogram {
    fn of(values: impl IntoIterator<Item = u8>) -> Histogram {
        let mut h = [0u64; 256];
        let mut n = 0;
        for v in values {
            h[v as usize] += 1;
            n += 1;
        }
        Histogram(h, n)
    }

    /// The smallest value with at least `q·n` values at or below it.
    fn quantile(&self, q: f64) -> u8 {
        let need = ((q * self.1 as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (v, &c) in self.0.iter().enumerate() {
            seen += c;
            if seen >= need {
                return v as u8;
            }
        }
        255
    }
}

/// The outermost ring of pixels, each once.
fn ring(grey: &GrayImage) -> Vec<(u32, u32)> {
    let (w, h) = grey.dimensions();
    let mut out: Vec<(u32, u32)> = (0..w).map(|x| (x, 0)).collect();
    if h > 1 {
        out.extend((0..w).map(|x| (x, h - 1)));
    }
    out.extend((1..h.saturating_sub(1)).map(|y| (0, y)));
    if w > 1 {
        out.extend((1..h.saturating_sub(1)).map(|y| (w - 1, y)));
    }
    out
}

fn border_levels(grey: &GrayImage) -> BorderLevels {
    let (w, h) = grey.dimensions();
    let at = |x: u32, y: u32| grey.get_pixel(x, y)[0];
    let ring_values: Vec<u8> = ring(grey).into_iter().map(|(x, y)| at(x, y)).collect();
    let dark_level = Histogram::of(ring_values.iter().copied()).quantile(0.1);
    // robust σ of the dark part of the ring: 1.4826 × median |v − median|
    let dark: Vec<u8> =
        ring_values.iter().copied().filter(|&v| v <= dark_level.saturating_add(DARK_BAND)).collect();
    let med = Histogram::of(dark.iter().copied()).quantile(0.5);
    let noise = 1.4826 * Histogram::of(dark.iter().map(|&v| v.abs_diff(med))).quantile(0.5) as f64;
    let centre = (w / 4..(w / 4 + w.div_ceil(2)).min(w))
        .flat_map(|x| (h / 4..(h / 4 + h.div_ceil(2)).min(h)).map(move |y| (x, y)));
    let lit_level = Histogram::of(centre.map(|(x, y)| at(x, y))).quantile(0.5);
    let margin = MIN_MARGIN.max(6.0 * noise);
    let threshold = (dark_level as f64 + margin).floor().min(255.0) as u8;
    // each corner's 5×5 patch (clipped to the frame) has a dark median
    let corner_dark = |cx: u32, cy: u32| {
        let xs = if cx == 0 { 0..5.min(w) } else { w.saturating_sub(5)..w };
        let ys = if cy == 0 { 0..5.min(h) } else { h.saturating_sub(5)..h };
        let patch = xs.flat_map(|x| ys.clone().map(move |y| (x, y)));
        Histogram::of(patch.map(|(x, y)| at(x, y))).quantile(0.5) <= threshold
    };
    let corners = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)];
    let dark = 2 * dark_level as u32 <= lit_level as u32 && corners.iter().all(|&(x, y)| corner_dark(x, y));
    BorderLevels { dark_level, noise, lit_level, threshold, dark }
}

/// Indices reachable from `seeds` through pixels where `pass` holds, 4-connected.
fn flood(size: [u32; 2], seeds: impl IntoIterator<Item = usize>, pass: impl Fn(usize) -> bool) -> Vec<bool> {
    let (w, h) = (size[0] as usize, size[1] as usize);
    let mut reached = vec![false; w * h];
    let mut stack: Vec<usize> = Vec::new();
    for s in seeds {
        if !reached[s] && pass(s) {
            reached[s] = true;
            stack.push(s);
        }
    }
    while let Some(i) = stack.pop() {
        let (x, y) = (i % w, i / w);
        let mut visit = |j: usize| {
            if !reached[j] && pass(j) {
                reached[j] = true;
                stack.push(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < w {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - w);
        }
        if y + 1 < h {
            visit(i + w);
        }
    }
    reached
}

/// The lit area of a frame with a dark border: not connected to the border through pixels `≤ t`,
/// small regions dropped, holes filled.
fn lit_area(grey: &GrayImage, t: u8) -> Vec<bool> {
    let size = [grey.width(), grey.height()];
    let w = size[0] as usize;
    let raw = grey.as_raw();
    let ring_idx: Vec<usize> = ring(grey).into_iter().map(|(x, y)| y as usize * w + x as usize).collect();
    let outside = flood(size, ring_idx.iter().copied(), |i| raw[i] <= t);
    // the lit regions (4-connected components of the rest), the small ones dropped
    let n = raw.len();
    let mut label = vec![u32::MAX; n];
    let mut areas: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    for s in 0..n {
        if outside[s] || label[s] != u32::MAX {
            continue;
        }
        let id = areas.len() as u32;
        let mut area = 0;
        label[s] = id;
        stack.push(s);
        while let Some(i) = stack.pop() {
            area += 1;
            let (x, y) = (i % w, i / w);
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (i + w < n).then_some(i + w),
            ];
            for j in neighbours.into_iter().flatten() {
                if !outside[j] && label[j] == u32::MAX {
                    label[j] = id;
                    stack.push(j);
                }
            }
        }
        areas.push(area);
    }
    let largest = areas.iter().copied().max().unwrap_or(0);
    let keep: Vec<bool> = areas.iter().map(|&a| a as f64 >= MIN_REGION * largest as f64).collect();
    let kept = |i: usize| label[i] != u32::MAX && keep[label[i] as usize];
    // holes filled: lit is everything not connected to the border through unkept pixels
    let outer = flood(size, ring_idx, |i| !kept(i));
    outer.into_iter().map(|o| !o).collect()
}

/// Where the camera can unproject the pixel centre.
fn valid_pixels(cam: &dyn Camera) -> Vec<bool> {
    let [w, h] = cam.size();
    let mut out = vec![false; w as usize * h as usize];
    out.par_chunks_mut(w as usize).enumerate().for_each(|(y, row)| {
        for (x, v) in row.iter_mut().enumerate() {
            *v = cam.unproject([x as f64, y as f64]).is_some();
        }
    });
    out
}

/// The circle of `mask`'s boundary inside the frame, when it is disc-like.
fn fit_boundary_circle(mask: &Mask) -> Option<Circle> {
    let [w, h] = mask.size();
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if !mask.get(x, y) {
                continue;
            }
            let (xf, yf) = (x as f64, y as f64);
            if x > 0 && !mask.get(x - 1, y) {
                pts.push([xf - 0.5, yf]);
            }
            if x + 1 < w && !mask.get(x + 1, y) {
                pts.push([xf + 0.5, yf]);
            }
            if y > 0 && !mask.get(x, y - 1) {
                pts.push([xf, yf - 0.5]);
            }
            if y + 1 < h && !mask.get(x, y + 1) {
                pts.push([xf, yf + 0.5]);
            }
        }
    }
    if pts.len() < 8 {
        return None;
    }
    let c = ransac_circle(&pts, mask.size())?;
    let on: Vec<f64> =
        pts.iter().map(|p| residual(&c, p)).filter(|d| d.abs() <= tolerance(c.radius)).collect();
    if on.is_empty() {
        return None;
    }
    let rms = (on.iter().map(|d| d * d).sum::<f64>() / on.len() as f64).sqrt();
    let on_circle = on.len() as f64 / pts.len() as f64;
    // the areas: of the disc (inside the frame), of the mask, of the mask inside the disc, and of
    // the mask beyond the disc's tolerance
    let (mut disc, mut set, mut set_in_disc, mut set_beyond) = (0usize, 0usize, 0usize, 0usize);
    let beyond = c.radius + tolerance(c.radius);
    for y in 0..h {
        for x in 0..w {
            let d = (x as f64 - c.centre[0]).hypot(y as f64 - c.centre[1]);
            let m = mask.get(x, y);
            disc += (d <= c.radius) as usize;
            set += m as usize;
            set_in_disc += (m && d <= c.radius) as usize;
            set_beyond += (m && d > beyond) as usize;
        }
    }
    let coverage = set_in_disc as f64 / disc.max(1) as f64;
    let disc_like = coverage >= DISC_COVERAGE && (set_beyond as f64) <= DISC_SPILL * set as f64;
    disc_like.then_some(Circle { centre: c.centre, radius: c.radius, rms, on_circle, coverage })
}

/// The circle most boundary points lie on: circles through three points drawn at random (a fixed
/// seed), scored by the points within [`tolerance`], the best refitted by least squares on its
/// points — so the notches of objects at the rim, and a lit sliver beyond it, do not pull it.
fn ransac_circle(pts: &[[f64; 2]], size: [u32; 2]) -> Option<Circle> {
    let max_r = 4.0 * size[0].max(size[1]) as f64;
    let on = |c: &Circle| pts.iter().filter(|p| residual(c, p).abs() <= tolerance(c.radius)).count();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut draw = || {
        // SplitMix64
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) % pts.len() as u64) as usize
    };
    let mut best: Option<(usize, Circle)> = None;
    for _ in 0..RANSAC_DRAWS {
        let Some(c) = circumcircle(pts[draw()], pts[draw()], pts[draw()]) else { continue };
        if c.radius < 4.0 || c.radius > max_r {
            continue;
        }
        let score = on(&c);
        if best.as_ref().is_none_or(|(s, _)| score > *s) {
            best = Some((score, c));
        }
    }
    let mut c = best.map(|(_, c)| c).or_else(|| fit_circle(pts))?;
    // least squares on the points of the best draw (its count is the draw's score only)
    for _ in 0..5 {
        let near: Vec<[f64; 2]> =
            pts.iter().copied().filter(|p| residual(&c, p).abs() <= tolerance(c.radius)).collect();
        match (near.len() >= 8).then(|| fit_circle(&near)).flatten() {
            Some(next) => c = next,
            None => break,
        }
    }
    Some(c)
}

/// The circle through three points (`None` when they are (nearly) collinear).
fn circumcircle(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Option<Circle> {
    let (bx, by, cx, cy) = (b[0] - a[0], b[1] - a[1], c[0] - a[0], c[1] - a[1]);
    let d = 2.0 * (bx * cy - by * cx);
    if d.abs() < 1e-9 {
        return None;
    }
    let (b2, c2) = (bx * bx + by * by, cx * cx + cy * cy);
    let ux = (cy * b2 - by * c2) / d;
    let uy = (bx * c2 - cx * b2) / d;
    Some(Circle {
        centre: [a[0] + ux, a[1] + uy],
        radius: ux.hypot(uy),
        rms: 0.0,
        on_circle: 0.0,
        coverage: 0.0,
    })
}

/// How far from its circle a boundary point may lie and still be on it.
fn tolerance(radius: f64) -> f64 {
    (radius / 100.0).max(2.0)
}

fn residual(c: &Circle, p: &[f64; 2]) -> f64 {
    (p[0] - c.centre[0]).hypot(p[1] - c.centre[1]) - c.radius
}

/// Least-squares circle through `pts`: the algebraic (Kåsa) fit, refined by Gauss–Newton on the
/// geometric distances. `None` when the points do not determine one.
pub(crate) fn fit_circle(pts: &[[f64; 2]]) -> Option<Circle> {
    // Kåsa, centred for conditioning: x² + y² + D x + E y + F = 0
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p[0]).sum::<f64>() / n, pts.iter().map(|p| p[1]).sum::<f64>() / n);
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for p in pts {
        let (x, y) = (p[0] - mx, p[1] - my);
        let row = nalgebra::Vector3::new(x, y, 1.0);
        a += row * row.transpose();
        b -= row * (x * x + y * y);
    }
    let s = a.lu().solve(&b)?;
    let (cx, cy) = (-s[0] / 2.0, -s[1] / 2.0);
    let r2 = cx * cx + cy * cy - s[2];
    if !(r2 > 0.0) || !r2.is_finite() {
        return None;
    }
    let (mut cx, mut cy, mut r) = (cx + mx, cy + my, r2.sqrt());
    // geometric refinement: minimise Σ (|p − c| − r)²
    for _ in 0..20 {
        let mut jtj = nalgebra::Matrix3::<f64>::zeros();
        let mut jtr = nalgebra::Vector3::<f64>::zeros();
        for p in pts {
            let (dx, dy) = (p[0] - cx, p[1] - cy);
            let d = dx.hypot(dy);
            if d < 1e-12 {
                continue;
            }
            let j = nalgebra::Vector3::new(-dx / d, -dy / d, -1.0);
            let res = d - r;
            jtj += j * j.transpose();
            jtr += j * res;
        }
        let Some(step) = jtj.lu().solve(&(-jtr)) else { break };
        cx += step[0];
        cy += step[1];
        r += step[2];
        if step.norm() < 1e-9 {
            break;
        }
    }
    (r.is_finite() && r > 0.0).then_some(Circle {
        centre: [cx, cy],
        radius: r,
        rms: 0.0,
        on_circle: 0.0,
        coverage: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    /// A deterministic noise source in `−1..1`.
    struct Noise(u64);
    impl Noise {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    /// A `w×h` frame: a textured lit disc of radius `r` at `c` on black, with noise of ±`amp`
    /// everywhere and a soft rim (a 1.5 px ramp) like a real lens's.
    fn lit_disc(w: u32, h: u32, c: [f64; 2], r: f64, amp: f64, seed: u64) -> GrayImage {
        let mut noise = Noise(seed);
        GrayImage::from_fn(w, h, |x, y| {
            let d = (x as f64 - c[0]).hypot(y as f64 - c[1]);
            let inside = ((r - d) / 1.5 + 0.5).clamp(0.0, 1.0);
            let texture = 110.0 + 50.0 * ((x as f64 * 0.21).sin() * (y as f64 * 0.13).cos());
            let v = inside * texture + 3.0 + amp * noise.next();
            Luma([v.round().clamp(0.0, 255.0) as u8])
        })
    }

    #[test]
    fn a_noisy_lit_disc_on_black_gives_its_radius_within_a_pixel() {
        let (c, r) = ([161.3, 118.7], 97.4);
        let img = lit_disc(320, 240, c, r, 4.0, 1);
        let found = image_circle(&img, None, 0).unwrap();
        assert!(found.border.dark, "{:?}", found.border);
        let circle = found.circle.expect("a disc");
        assert!((circle.radius - r).abs() < 1.0, "radius {} for {r}: {}", circle.radius, found.summary());
        assert!((circle.centre[0] - c[0]).abs() < 1.0 && (circle.centre[1] - c[1]).abs() < 1.0, "{circle:?}");
        let want = std::f64::consts::PI * r * r / (320.0 * 240.0);
        assert!((found.lit_fraction - want).abs() < 0.01, "{} vs {want}", found.lit_fraction);
        for (x, y) in [(0, 0), (319, 0), (0, 239), (319, 239), (161, 10)] {
            assert!(!found.mask.get(x, y), "({x}, {y}) is outside the disc");
        }
    }

    #[test]
    fn a_frame_without_a_dark_border_is_the_full_frame() {
        let mut noise = Noise(3);
        let img = GrayImage::from_fn(120, 90, |x, y| {
            Luma([
                (90.0 + 60.0 * ((x as f64 * 0.3).sin() + (y as f64 * 0.2).cos()) / 2.0 + 4.0 * noise.next())
                    as u8,
            ])
        });
        let found = image_circle(&img, None, DEFAULT_EROSION_PX).unwrap();
        assert!(!found.border.dark);
        assert_eq!(found.lit_fraction, 1.0);
        assert_eq!(found.circle, None);
        assert!(found.summary().contains("no dark border"), "{}", found.summary());
        // a dark stripe along one edge only is no image circle: the lit corners say so
        let striped =
            GrayImage::from_fn(120, 90, |x, y| Luma([if y > 80 { 2 } else { img.get_pixel(x, y)[0] }]));
        assert_eq!(image_circle(&striped, None, 0).unwrap().lit_fraction, 1.0);
    }

    #[test]
    fn a_dark_object_inside_the_disc_stays_but_speckle_outside_goes() {
        let (c, r) = ([100.0, 100.0], 80.0);
        let mut img = lit_disc(200, 200, c, r, 3.0, 7);
        // a black blob inside the disc, away from its rim
        for y in 80..120 {
            for x in 70..110 {
                img.put_pixel(x, y, Luma([0]));
            }
        }
        // bright speckle and a short line of text in the black corners
        for (x, y) in [(5, 5), (190, 7), (3, 195), (197, 196)] {
            img.put_pixel(x, y, Luma([250]));
        }
        for x in 4..20 {
            img.put_pixel(x, 190, Luma([200]));
        }
        let found = image_circle(&img, None, 0).unwrap();
        assert!((80..120).all(|y| (70..110).all(|x| found.mask.get(x, y))), "the dark object was removed");
        assert!(!found.mask.get(5, 5) && !found.mask.get(10, 190), "speckle kept");
        let circle = found.circle.expect("a disc");
        assert!((circle.radius - r).abs() < 1.0, "{circle:?}");
    }

    #[test]
    fn erosion_by_four_pixels_shrinks_the_radius_by_four() {
        let (c, r) = ([150.5, 140.2], 110.0);
        let img = lit_disc(300, 280, c, r, 4.0, 11);
        let r0 = image_circle(&img, None, 0).unwrap().circle.unwrap().radius;
        let eroded = image_circle(&img, None, DEFAULT_EROSION_PX).unwrap();
        let r4 = eroded.circle.unwrap().radius;
        assert!((r0 - r4 - 4.0).abs() <= 0.5, "{r0} → {r4}");
        assert_eq!(eroded.erosion_px, 4);
        assert!(eroded.summary().contains("eroded 4 px"), "{}", eroded.summary());
    }

    #[test]
    fn jpeg_noise_a_vignette_and_a_faintly_lit_edge_do_not_move_the_rim() {
        // the disc darkens towards its rim (to a third of the centre), a ring of +6 grey levels
        // lies beyond the rim, and the whole frame goes through JPEG at quality 75
        let (c, r) = ([120.0, 100.0], 70.0);
        let base = lit_disc(240, 200, c, r, 2.0, 5);
        let img = GrayImage::from_fn(240, 200, |x, y| {
            let d = (x as f64 - c[0]).hypot(y as f64 - c[1]);
            let v = base.get_pixel(x, y)[0] as f64;
            let v = if d < r { v * (1.0 - 0.66 * (d / r).powi(4)) } else { v };
            let v = if d > r + 1.0 && d < r + 7.0 { v + 6.0 } else { v };
            Luma([v.round() as u8])
        });
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 75).encode_image(&img).unwrap();
        let img = image::load_from_memory(&bytes).unwrap().to_luma8();
        let found = image_circle(&img, None, 0).unwrap();
        let circle = found.circle.expect("a disc");
        assert!((circle.radius - r).abs() < 1.0, "{}", found.summary());
        assert!((circle.centre[0] - c[0]).abs() < 1.0 && (circle.centre[1] - c[1]).abs() < 1.0, "{circle:?}");
    }

    #[test]
    fn an_object_at_the_rim_leaves_a_notch_and_the_circle_stays() {
        let (c, r) = ([100.0, 100.0], 80.0);
        let mut img = lit_disc(200, 200, c, r, 3.0, 13);
        // a black bumper across the bottom of the disc, touching its rim
        for y in 150..200 {
            for x in 40..160 {
                img.put_pixel(x, y, Luma([1]));
            }
        }
        let found = image_circle(&img, None, 0).unwrap();
        assert!(!found.mask.get(100, 160), "the bumper is outside");
        let circle = found.circle.expect("still disc-like");
        assert!(
            (circle.radius - r).abs() < 1.0 && (circle.centre[1] - c[1]).abs() < 1.0,
            "{}",
            found.summary()
        );
        assert!(circle.coverage < 0.95, "{circle:?}");
    }

    #[test]
    fn the_camera_keeps_only_its_valid_pixels() {
        // p(θ) = 60θ − 20θ² stops increasing at θ_max = 1.5, where ρ = 45 px
        let cam =
            fisheye_camera::FisheyeCamera::new(&[60.0, -20.0], [100.0, 100.0], 1.0, [200, 200]).unwrap();
        // the lit disc (r 90) is larger than the camera's valid disc
        let img = lit_disc(200, 200, [100.0, 100.0], 90.0, 3.0, 9);
        let found = image_circle(&img, Some(&cam), 0).unwrap();
        let valid = found.camera_valid_fraction.unwrap();
        assert!(valid < 0.3, "{valid}");
        assert!((found.lit_fraction - valid).abs() < 1e-9, "the camera's disc is inside the lit one");
        let circle = found.circle.unwrap();
        assert!((circle.radius - 45.0).abs() < 1.0, "{circle:?}");
        let wrong = fisheye_camera::FisheyeCamera::new(&[60.0], [50.0, 50.0], 1.0, [100, 100]).unwrap();
        assert!(image_circle(&img, Some(&wrong), 0).unwrap_err().to_string().contains("100×100"));
    }

    #[test]
    fn circles_are_fitted_to_arcs_too() {
        let pts: Vec<[f64; 2]> = (0..50)
            .map(|i| i as f64 * 0.03)
            .map(|a: f64| [10.0 + 40.0 * a.cos(), -3.0 + 40.0 * a.sin()])
            .collect();
        let c = fit_circle(&pts).unwrap();
        assert!((c.radius - 40.0).abs() < 1e-6 && (c.centre[0] - 10.0).abs() < 1e-6, "{c:?}");
        assert!(fit_circle(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_none(), "collinear");
    }
}
