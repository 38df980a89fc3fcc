//! The HPatches-layout sample set: folders `i_sample_<k>` (photometric changes of one picture,
//! identity homographies) and `v_sample_<k>` (views of one picture through homographies), each
//! with `1.ppm … 6.ppm` and `H_1_2 … H_1_6`, exactly as [`crate::hpatches`] reads them.
//!
//! Illumination sequences: image 1 is a window of the picture at 1:1; images 2–6 are image 1 under a
//! photometric change that grows with the index ([`IlluminationChange`]: gamma, gain, a shading
//! field, sensor noise), with identity homographies.
//!
//! Viewpoint sequences, as HPatches': the change from image 1 grows with the image index. Image `n`
//! (n = 2…6, level t = (n − 1)/5) sees the picture's plane through its own view `B_n` (image-n
//! pixels → plane): a perspective tilt, a zoom, an in-plane rotation and a small shift, each of
//! magnitude t × U[0.7, 1] times its maximum ([`ViewpointChange`]) in a random direction. The ground
//! truth is `H_1_n = B_n⁻¹ · B_1`. The picture (a photograph scaled, or a procedural scene) is made
//! large enough to hold the footprint of all six images of the sequence, so every image is filled;
//! all six are rendered with 2 × 2 supersampling, so a zoomed-out view averages rather than aliases.
//! As in HPatches, the images of a sequence differ in size (4 % smaller per index).

use super::sources::{sample_rgb, Pictures};
use crate::hpatches;
use anyhow::{bail, Context, Result};
use image::{Rgb, RgbImage};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::path::Path;

/// The viewpoint change of image 6 of a sequence; image `n` gets `(n − 1)/5` of it, each part
/// drawn between 70 % and 100 % of that.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ViewpointChange {
    /// In-plane rotation, degrees, either sense.
    pub rotation_deg: f64,
    /// Zoom: `[out, in]` factors of image 6 (0.6: the plane at 60 % of image 1's scale; 1.5: at
    /// 150 %), either one.
    pub zoom: [f64; 2],
    /// Out-of-plane tilt, degrees, in a random direction: the plane seen as by a camera of focal
    /// length the image's longer side turned by this angle (a projective term `tan(tilt)/f`).
    pub tilt_deg: f64,
    /// Shift of the view's centre, a fraction of the image size along each axis, either sense.
    pub shift: f64,
}

impl Default for ViewpointChange {
    fn default() -> Self {
        ViewpointChange { rotation_deg: 40.0, zoom: [0.6, 1.5], tilt_deg: 35.0, shift: 0.05 }
    }
}

/// The photometric change of image 6 of an illumination sequence; image `n` gets `(n − 1)/5` of it
/// (each part drawn between 70 % and 100 % of that, except the noise).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IlluminationChange {
    /// Gamma factor: the tone curve `v^γ` with γ up to this or its inverse.
    pub gamma: f64,
    /// Gain factor, up to this or its inverse (clipped at white).
    pub gain: f64,
    /// Shading: a linear ramp across the image of up to ± this (relative), and a soft light or
    /// shadow spot of up to this.
    pub shading: f64,
    /// Sensor noise, grey levels (standard deviation, per channel, Gaussian).
    pub noise: f64,
}

impl Default for IlluminationChange {
    fn default() -> Self {
        IlluminationChange { gamma: 3.0, gain: 2.0, shading: 0.8, noise: 5.0 }
    }
}

/// What to build.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HPatchesSampleConfig {
    /// Number of `i_*` sequences.
    pub illumination: usize,
    /// Number of `v_*` sequences.
    pub viewpoint: usize,
    /// `[width, height]` of image 1 of every sequence (≤ 640 px keeps it small).
    pub size: [u32; 2],
    /// The photometric change of image 6 of an `i_*` sequence.
    pub light: IlluminationChange,
    /// The viewpoint change of image 6 of a `v_*` sequence.
    pub change: ViewpointChange,
}

impl Default for HPatchesSampleConfig {
    /// 6 + 6 sequences at 640×480: 30 pairs per subset.
    fn default() -> Self {
        HPatchesSampleConfig {
            illumination: 6,
            viewpoint: 6,
            size: [640, 480],
            light: IlluminationChange::default(),
            change: ViewpointChange::default(),
        }
    }
}

impl HPatchesSampleConfig {
    /// The smallest shorter side of a photograph worth cutting views from: twice image 1's shorter
    /// side (the footprint of a sequence is about two to three times image 1).
    pub fn min_photo_side(&self) -> u32 {
        2 * self.size[0].min(self.size[1])
    }
}

/// Which source picture a sequence shows ([`Pictures::source_index`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SequenceSource {
    pub sequence: String,
    pub picture: usize,
}

/// Build the sequences into `dir` (which must exist); returns which picture each sequence shows.
/// Deterministic in `seed` and the pictures. Sequence `k` shows picture `k` for illumination and
/// `illumination + k` for viewpoint (cycling through the photographs), each at a view of its own,
/// or the next picture whose best window is not nearly flat ([`MIN_STRUCTURE`]).
pub fn build(
    dir: &Path,
    cfg: &HPatchesSampleConfig,
    pictures: &Pictures,
    seed: u64,
) -> Result<Vec<SequenceSource>> {
    if cfg.size[0] < 16 || cfg.size[1] < 16 {
        bail!("HPatches sample size {:?} is too small (at least 16×16)", cfg.size);
    }
    let c = &cfg.change;
    if !(c.zoom[0] > 0.0 && c.zoom[0] <= 1.0 && c.zoom[1] >= 1.0 && c.tilt_deg.abs() < 60.0) {
        bail!("HPatches sample viewpoint change {c:?}: zoom must be [out ≤ 1, in ≥ 1], tilt under 60°");
    }
    let l = &cfg.light;
    if !(l.gamma >= 1.0 && l.gain >= 1.0 && (0.0..1.0).contains(&l.shading) && l.noise >= 0.0) {
        bail!("HPatches sample illumination change {l:?}: gamma and gain ≥ 1, shading in [0, 1), noise ≥ 0");
    }
    let size = cfg.size;
    let mut shown = Vec::new();
    for k in 0..cfg.illumination {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x1000 + k as u64));
        // a window of the picture at 1:1, the picture 1.2–2 times the window: the most structured
        // of a few random windows
        let u = rng.random_range(1.2..2.0);
        let (i, picture, offset) = structured_picture(pictures, k, &mut rng, |i, rng| {
            let picture = pictures.cover(i, scaled(size[0], u), scaled(size[1], u));
            let room = [(picture.width() - size[0]) as f64, (picture.height() - size[1]) as f64];
            let draw =
                |rng: &mut ChaCha8Rng| [rng.random_range(0.0..=room[0]), rng.random_range(0.0..=room[1])];
            let (offset, score) = most_structured(&picture, size, rng, draw, |o| *o);
            (picture, offset, score)
        });
        let a1 = translation(offset[0], offset[1]);
        let base = render_view(&picture, &a1, size);
        let name = format!("i_sample_{k}");
        let seq = dir.join(&name);
        write_ppm(&seq.join("1.ppm"), &base)?;
        for n in 2..=6 {
            let t = (n - 1) as f64 / 5.0;
            write_ppm(&seq.join(format!("{n}.ppm")), &photometric_change(&base, l, t, &mut rng))?;
            hpatches::write_homography(&seq.join(format!("H_1_{n}")), &Matrix3::identity())?;
        }
        shown.push(SequenceSource { sequence: name, picture: pictures.source_index(i) });
    }
    for k in 0..cfg.viewpoint {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x2000 + k as u64));
        let (views, sizes) = sequence_views(size, c, &mut rng)?;
        let (lo, hi) = footprint(&views, &sizes);
        let need = needed_picture(lo, hi);
        let u = rng.random_range(1.0..1.2);
        let (i, picture, g) = structured_picture(pictures, cfg.illumination + k, &mut rng, |i, rng| {
            let picture = pictures.cover(i, scaled_f(need[0], u), scaled_f(need[1], u));
            // the placement whose image 1 (a window of the picture at 1:1) has the most structure
            let draw = |rng: &mut ChaCha8Rng| placement(lo, hi, [picture.width(), picture.height()], rng);
            let (g, score) =
                most_structured(&picture, size, rng, draw, |g| apply(&(g * views[0]), [0.0, 0.0]));
            (picture, g, score)
        });
        let name = format!("v_sample_{k}");
        let seq = dir.join(&name);
        write_ppm(&seq.join("1.ppm"), &render_view(&picture, &(g * views[0]), sizes[0]))?;
        for n in 2..=6 {
            let b_n = &views[n - 1];
            write_ppm(&seq.join(format!("{n}.ppm")), &render_view(&picture, &(g * b_n), sizes[n - 1]))?;
            let h = b_n.try_inverse().context("sample view is singular")? * views[0];
            hpatches::write_homography(&seq.join(format!("H_1_{n}")), &(h / h[(2, 2)]))?;
        }
        shown.push(SequenceSource { sequence: name, picture: pictures.source_index(i) });
    }
    Ok(shown)
}

/// Below this structure ([`most_structured`]: mean absolute difference of neighbouring grey
/// levels) a window is nearly flat — a misty lake, a clear sky — and no method finds a homography
/// on it, so its sequence would measure nothing.
pub const MIN_STRUCTURE: f64 = 2.0;

/// From picture `first` on (cycling through the photographs), the first whose best window (`make`:
/// the picture, the choice of window and its structure) is not nearly flat, else the most
/// structured of them all: (picture number, picture, choice).
fn structured_picture<T>(
    pictures: &Pictures,
    first: usize,
    rng: &mut ChaCha8Rng,
    mut make: impl FnMut(usize, &mut ChaCha8Rng) -> (RgbImage, T, f64),
) -> (usize, RgbImage, T) {
    let (picture, choice, score) = make(first, rng);
    let mut best = (first, picture, choice, score);
    for i in first + 1..first + pictures.photo_count().max(1) {
        if best.3 >= MIN_STRUCTURE {
            break;
        }
        let (picture, choice, score) = make(i, rng);
        if score > best.3 {
            best = (i, picture, choice, score);
        }
    }
    (best.0, best.1, best.2)
}

/// The views of a viewpoint sequence (image pixels → plane, image 1's first) and its images' sizes.
type SequenceViews = (Vec<Matrix3<f64>>, Vec<[u32; 2]>);

/// The views of a viewpoint sequence (image 1's, the centring, first) and its images' sizes.
fn sequence_views(size: [u32; 2], c: &ViewpointChange, rng: &mut ChaCha8Rng) -> Result<SequenceViews> {
    let sizes: Vec<[u32; 2]> = (1..=6).map(|n| image_size(size, n)).collect();
    let mut views = vec![translation(-centre(size)[0], -centre(size)[1])];
    for n in 2..=6 {
        views.push(view(sizes[n - 1], c, (n - 1) as f64 / 5.0, rng)?);
    }
    Ok((views, sizes))
}

/// The picture size (pixels, fractional) that holds the footprint `lo…hi` with a pixel of margin on
/// every side, where bilinear sampling reads a neighbour.
fn needed_picture(lo: [f64; 2], hi: [f64; 2]) -> [f64; 2] {
    [hi[0] - lo[0] + 2.0, hi[1] - lo[1] + 2.0]
}

/// Plane → picture pixels for a `picture` at least [`needed_picture`]: a shift that puts the
/// footprint `lo…hi` anywhere inside it, a pixel clear of its edges.
fn placement(lo: [f64; 2], hi: [f64; 2], picture: [u32; 2], rng: &mut ChaCha8Rng) -> Matrix3<f64> {
    let need = needed_picture(lo, hi);
    let room = [picture[0] as f64 - need[0], picture[1] as f64 - need[1]];
    translation(
        1.0 - lo[0] + rng.random_range(0.0..=room[0].max(0.0)),
        1.0 - lo[1] + rng.random_range(0.0..=room[1].max(0.0)),
    )
}

/// Random choices [`most_structured`] compares.
const CANDIDATES: usize = 8;

/// Of [`CANDIDATES`] random choices (`draw`), the one whose `size` window of `picture`, top left at
/// `corner(choice)`, has the most structure — the mean absolute difference between neighbouring
/// grey levels (on every other pixel), so that a sequence does not show a blank sky or bokeh —
/// and that structure.
fn most_structured<T>(
    picture: &RgbImage,
    size: [u32; 2],
    rng: &mut ChaCha8Rng,
    mut draw: impl FnMut(&mut ChaCha8Rng) -> T,
    corner: impl Fn(&T) -> [f64; 2],
) -> (T, f64) {
    let grey = |x: u32, y: u32| {
        let p = picture.get_pixel(x.min(picture.width() - 1), y.min(picture.height() - 1)).0;
        (p[0] as i32 * 77 + p[1] as i32 * 150 + p[2] as i32 * 29) >> 8
    };
    let structure = |c: [f64; 2]| {
        let (x0, y0) = (c[0].max(0.0) as u32, c[1].max(0.0) as u32);
        let (mut sum, mut n) = (0i64, 0i64);
        for y in (y0..y0 + size[1]).step_by(2) {
            for x in (x0..x0 + size[0]).step_by(2) {
                let g = grey(x, y);
                sum += ((g - grey(x + 1, y)).abs() + (g - grey(x, y + 1)).abs()) as i64;
                n += 1;
            }
        }
        sum as f64 / n.max(1) as f64
    };
    let first = draw(rng);
    let mut best = (structure(corner(&first)), first);
    for _ in 1..CANDIDATES {
        let choice = draw(rng);
        let score = structure(corner(&choice));
        if score > best.0 {
            best = (score, choice);
        }
    }
    (best.1, best.0)
}

/// `s × u` pixels, rounded up.
fn scaled(s: u32, u: f64) -> u32 {
    scaled_f(s as f64, u)
}

fn scaled_f(s: f64, u: f64) -> u32 {
    (s * u).ceil() as u32
}

/// Image `n`'s size: 4 % smaller per index after the first, as HPatches' images differ in size.
fn image_size(size: [u32; 2], n: usize) -> [u32; 2] {
    let shrink = 1.0 - 0.04 * (n - 1) as f64;
    size.map(|s| ((s as f64 * shrink).round() as u32).max(8))
}

/// The centre of a `size` image in pixel coordinates (`docs/conventions.md` §1).
fn centre(size: [u32; 2]) -> [f64; 2] {
    [(size[0] as f64 - 1.0) / 2.0, (size[1] as f64 - 1.0) / 2.0]
}

fn translation(x: f64, y: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, x, 0.0, 1.0, y, 0.0, 0.0, 1.0)
}

/// A view at level `t` (0…1): image pixels (of a `size` image) → plane coordinates (image 1's pixels,
/// origin at image 1's centre): centre the image, tilt, zoom, rotate, shift.
fn view(size: [u32; 2], c: &ViewpointChange, t: f64, rng: &mut ChaCha8Rng) -> Result<Matrix3<f64>> {
    let mut part = |max: f64| max * t * rng.random_range(0.7..=1.0);
    let theta = part(c.rotation_deg).to_radians();
    let zoom_in = part(c.zoom[1].ln()).exp();
    let zoom_out = part(c.zoom[0].ln()).exp();
    let tilt = part(c.tilt_deg).to_radians();
    let shift = [part(c.shift) * size[0] as f64, part(c.shift) * size[1] as f64];
    let sign = |rng: &mut ChaCha8Rng| if rng.random::<bool>() { 1.0 } else { -1.0 };
    let theta = theta * sign(rng);
    let zoom = if rng.random::<bool>() { zoom_in } else { zoom_out };
    let psi = rng.random_range(0.0..std::f64::consts::TAU);
    let shift = [shift[0] * sign(rng), shift[1] * sign(rng)];
    let f = size[0].max(size[1]) as f64;
    let (a, b) = (tilt.tan() * psi.cos() / f, tilt.tan() * psi.sin() / f);
    let tilt_m = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, a, b, 1.0);
    let (cs, sn) = (theta.cos(), theta.sin());
    let rotate_zoom =
        Matrix3::new(cs / zoom, -sn / zoom, shift[0], sn / zoom, cs / zoom, shift[1], 0.0, 0.0, 1.0);
    let [cx, cy] = centre(size);
    let m = rotate_zoom * tilt_m * translation(-cx, -cy);
    // the tilt's denominator stays positive over the image (no point at infinity)
    for [x, y] in image_corners(size) {
        if (tilt_m * Vector3::new(x - cx, y - cy, 1.0))[2] <= 0.1 {
            bail!("HPatches sample: a tilt of {:.1}° folds the view", tilt.to_degrees());
        }
    }
    Ok(m)
}

/// Corners of the area of a `size` image: `(-0.5, -0.5) … (W − 0.5, H − 0.5)`, clockwise from top left.
fn image_corners(size: [u32; 2]) -> [[f64; 2]; 4] {
    let (w, h) = (size[0] as f64 - 0.5, size[1] as f64 - 0.5);
    [[-0.5, -0.5], [w, -0.5], [w, h], [-0.5, h]]
}

/// `p` through the homography `m`.
fn apply(m: &Matrix3<f64>, p: [f64; 2]) -> [f64; 2] {
    let q = m * Vector3::new(p[0], p[1], 1.0);
    [q[0] / q[2], q[1] / q[2]]
}

/// The bounding box (low, high corners) of every image's area mapped by its view. A homography
/// without a point at infinity on a rectangle maps it to a convex quadrilateral, so its corners
/// bound it.
fn footprint(views: &[Matrix3<f64>], sizes: &[[u32; 2]]) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (m, &s) in views.iter().zip(sizes) {
        for p in image_corners(s).map(|c| apply(m, c)) {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
    }
    (lo, hi)
}

/// Sample the picture through `a` (image pixels → picture pixels): the mean of 2 × 2 bilinear
/// samples at ±¼ px around each pixel centre.
fn render_view(photo: &RgbImage, a: &Matrix3<f64>, size: [u32; 2]) -> RgbImage {
    const OFFSETS: [[f64; 2]; 4] = [[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]];
    RgbImage::from_fn(size[0], size[1], |x, y| {
        let mut acc = [0f32; 3];
        for o in OFFSETS {
            let c = sample_rgb(photo, apply(a, [x as f64 + o[0], y as f64 + o[1]]));
            for k in 0..3 {
                acc[k] += c[k] / 4.0;
            }
        }
        Rgb(acc.map(|v| (v + 0.5).floor().clamp(0.0, 255.0) as u8))
    })
}

/// A random photometric change at level `t` (0…1) of `l`: gamma, gain, a shading field (a linear
/// ramp and one soft light or shadow spot) and Gaussian sensor noise — what the HPatches
/// illumination sequences vary, more the later the image.
fn photometric_change(img: &RgbImage, l: &IlluminationChange, t: f64, rng: &mut ChaCha8Rng) -> RgbImage {
    let mut part = |max: f64| (max * t * rng.random_range(0.7..=1.0)) as f32;
    let (log_gamma, log_gain) = (part(l.gamma.ln()), part(l.gain.ln()));
    let (ramp_x, ramp_y, spot) = (part(l.shading), part(l.shading), part(l.shading));
    let sign = |rng: &mut ChaCha8Rng| if rng.random::<bool>() { 1.0f32 } else { -1.0 };
    let gamma = (sign(rng) * log_gamma).exp();
    let gain = (sign(rng) * log_gain).exp();
    let ramp = [ramp_x * sign(rng), ramp_y * sign(rng)];
    let spot_gain = spot * sign(rng);
    let (w, h) = (img.width() as f32, img.height() as f32);
    let spot_at = [rng.random_range(0.0..w), rng.random_range(0.0..h)];
    let spot_r2 = (rng.random_range(0.2..0.5f32) * w.max(h)).powi(2);
    let sigma = (l.noise * t) as f32;
    let mut noise_rng = ChaCha8Rng::seed_from_u64(rng.random());
    RgbImage::from_fn(img.width(), img.height(), |x, y| {
        let (fx, fy) = (x as f32 / w - 0.5, y as f32 / h - 0.5);
        let d2 = (x as f32 - spot_at[0]).powi(2) + (y as f32 - spot_at[1]).powi(2);
        let shade = (1.0 + ramp[0] * fx + ramp[1] * fy + spot_gain * (-d2 / spot_r2).exp()).max(0.05);
        Rgb(img.get_pixel(x, y).0.map(|v| {
            let out =
                255.0 * gain * shade * (v as f32 / 255.0).powf(gamma) + sigma * gaussian(&mut noise_rng);
            (out + 0.5).floor().clamp(0.0, 255.0) as u8
        }))
    })
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Write a binary PPM (P6), atomically.
fn write_ppm(path: &Path, img: &RgbImage) -> Result<()> {
    use image::codecs::pnm::{PnmEncoder, PnmSubtype, SampleEncoding};
    use image::ImageEncoder;
    let mut buf = Vec::new();
    PnmEncoder::new(&mut buf)
        .with_subtype(PnmSubtype::Pixmap(SampleEncoding::Binary))
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .with_context(|| format!("encoding {}", path.display()))?;
    atomic_file::write_bytes(path, &buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rotation angle (degrees) and the mean scale of the linear part of `h` at image 1's centre.
    fn rotation_and_scale(h: &Matrix3<f64>, at: [f64; 2]) -> (f64, f64) {
        let d = 1e-3;
        let p = apply(h, at);
        let px = apply(h, [at[0] + d, at[1]]);
        let py = apply(h, [at[0], at[1] + d]);
        let (ax, ay) = ([(px[0] - p[0]) / d, (px[1] - p[1]) / d], [(py[0] - p[0]) / d, (py[1] - p[1]) / d]);
        let angle = ax[1].atan2(ax[0]).to_degrees();
        let scale = ((ax[0] * ay[1] - ax[1] * ay[0]).abs()).sqrt();
        (angle, scale)
    }

    #[test]
    fn photometric_changes_grow_with_the_index_and_vanish_at_level_zero() {
        let img = super::super::sources::procedural_scene(64, 48, 5);
        let l = IlluminationChange::default();
        let change = |t: f64, seed: u64| {
            let out = photometric_change(&img, &l, t, &mut ChaCha8Rng::seed_from_u64(seed));
            let d: i64 =
                out.as_raw().iter().zip(img.as_raw()).map(|(&a, &b)| (a as i64 - b as i64).abs()).sum();
            d as f64 / img.as_raw().len() as f64
        };
        assert_eq!(change(0.0, 1), 0.0, "level 0 is the image itself");
        let mean = |t: f64| (0..20).map(|s| change(t, s)).sum::<f64>() / 20.0;
        let (small, large) = (mean(0.2), mean(1.0));
        assert!(small > 0.5 && large > 2.0 * small, "mean change {small} at level 0.2, {large} at 1");
    }

    #[test]
    fn views_grow_with_the_index_within_their_bounds() {
        let c = ViewpointChange { tilt_deg: 0.0, shift: 0.0, ..Default::default() };
        let size = [640, 480];
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let b1 = translation(-centre(size)[0], -centre(size)[1]);
            for n in 2..=6 {
                let t = (n - 1) as f64 / 5.0;
                let s = image_size(size, n);
                let b = view(s, &c, t, &mut rng).unwrap();
                // image 1's centre goes to image n's centre (no shift), turned and zoomed by the level
                let h = b.try_inverse().unwrap() * b1;
                let centre_n = apply(&h, centre(size));
                assert!(
                    (centre_n[0] - centre(s)[0]).abs() < 1e-6 && (centre_n[1] - centre(s)[1]).abs() < 1e-6
                );
                let (angle, scale) = rotation_and_scale(&h, centre(size));
                // H = (R Z)⁻¹: image 1 → image n turns by −θ and scales by the zoom
                let theta = angle.abs();
                assert!(theta >= 0.7 * 40.0 * t - 1e-9 && theta <= 40.0 * t + 1e-9, "level {t}: {theta}°");
                let (lo, hi) = (1.5f64.powf(0.7 * t), 1.5f64.powf(t));
                let (lo_out, hi_out) = (0.6f64.powf(t), 0.6f64.powf(0.7 * t));
                assert!(
                    (scale >= lo - 1e-9 && scale <= hi + 1e-9)
                        || (scale >= lo_out - 1e-9 && scale <= hi_out + 1e-9),
                    "level {t}: scale {scale}"
                );
            }
        }
    }

    #[test]
    fn every_image_of_a_sequence_lies_inside_its_picture() {
        for seed in 0..50 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let size = [640, 480];
            let (views, sizes) = sequence_views(size, &ViewpointChange::default(), &mut rng).unwrap();
            let (lo, hi) = footprint(&views, &sizes);
            let need = needed_picture(lo, hi);
            // the smallest picture `cover` may give, and a larger one
            for u in [1.0, 1.3] {
                let picture = [scaled_f(need[0], u), scaled_f(need[1], u)];
                let g = placement(lo, hi, picture, &mut rng);
                for (m, &s) in views.iter().zip(&sizes) {
                    for c in image_corners(s) {
                        let p = apply(&(g * m), c);
                        // where bilinear sampling reads the picture without clamping to its edge
                        let inside = |v: f64, n: u32| v >= 0.0 && v <= n as f64 - 1.0 + 1e-9;
                        assert!(
                            inside(p[0], picture[0]) && inside(p[1], picture[1]),
                            "seed {seed}: {p:?} in {picture:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn viewpoint_sequences_change_the_view_and_shrink_the_images() {
        let dir = tempfile::tempdir().unwrap();
        let cfg =
            HPatchesSampleConfig { illumination: 0, viewpoint: 3, size: [64, 48], ..Default::default() };
        build(dir.path(), &cfg, &Pictures::procedural(3), 3).unwrap();
        let seqs = hpatches::load_sequences(dir.path()).unwrap();
        for s in &seqs {
            let img1 = crate::image_file::open(&s.image_path(1)).unwrap().to_rgb8();
            for (i, h) in s.homographies.iter().enumerate() {
                let n = i + 2;
                let img = crate::image_file::open(&s.image_path(n)).unwrap().to_rgb8();
                assert_eq!(img.dimensions(), (image_size(cfg.size, n)[0], image_size(cfg.size, n)[1]));
                // the view really changes: image 1's corners move by more than a few pixels
                let moved = image_corners(cfg.size)
                    .iter()
                    .map(|&p| {
                        let q = apply(h, p);
                        (q[0] - p[0]).hypot(q[1] - p[1])
                    })
                    .fold(0.0, f64::max);
                assert!(moved > 2.0, "{} image {n}: corners moved {moved} px", s.name);
            }
            assert!(img1.pixels().any(|p| p.0 != img1.get_pixel(0, 0).0), "image 1 is not blank");
        }
    }

    #[test]
    fn a_sequences_footprint_bounds_all_its_images() {
        let size = [64, 48];
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let sizes: Vec<[u32; 2]> = (1..=6).map(|n| image_size(size, n)).collect();
        let mut views = vec![translation(-centre(size)[0], -centre(size)[1])];
        for n in 2..=6 {
            views.push(
                view(sizes[n - 1], &ViewpointChange::default(), (n - 1) as f64 / 5.0, &mut rng).unwrap(),
            );
        }
        let (lo, hi) = footprint(&views, &sizes);
        for (m, s) in views.iter().zip(&sizes) {
            for y in 0..s[1] {
                for x in 0..s[0] {
                    let p = apply(m, [x as f64, y as f64]);
                    assert!(p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1]);
                }
            }
        }
        // bigger than image 1: the later views turn, tilt and zoom out of it
        assert!(hi[0] - lo[0] > size[0] as f64 && hi[1] - lo[1] > size[1] as f64);
    }
}
