//! Planar homographies as an [`ImageMapping`], and their random sampling as in SuperPoint's
//! homographic adaptation (rpautrat/SuperPoint `sample_homography`).

use crate::ImageMapping;
use anyhow::{bail, ensure, Context, Result};
use nalgebra::{Matrix3, SMatrix, SVector};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// A homography from image A to image B, pixels (`docs/conventions.md` §1). A point maps through
/// `[x', y', w] = H·[x, y, 1]`; points with `w ≤ 0` (at or behind the line at infinity) are invalid.
///
/// `H` is scaled so that the centre of A has `w > 0`; the stored inverse is the exact inverse with a
/// positive scale, so `inverse(forward(x)) = x` wherever `forward(x)` is valid.
#[derive(Clone, Debug, PartialEq)]
pub struct Homography {
    h: Matrix3<f64>,
    h_inv: Matrix3<f64>,
    size_a: [u32; 2],
    size_b: [u32; 2],
}

impl Homography {
    /// `h_ab` maps pixels of A (size `size_a`) to pixels of B (size `size_b`), row-major.
    /// Errors when it has a non-finite entry, is singular, or sends the centre of A to infinity.
    pub fn new(h_ab: [[f64; 3]; 3], size_a: [u32; 2], size_b: [u32; 2]) -> Result<Self> {
        let mut h = Matrix3::from_fn(|i, j| h_ab[i][j]);
        ensure!(h.iter().all(|v| v.is_finite()), "homography {h_ab:?} has a non-finite entry");
        let scale = h.abs().max();
        ensure!(scale > 0.0, "homography is zero");
        h /= scale;
        let centre = [(size_a[0] as f64 - 1.0) / 2.0, (size_a[1] as f64 - 1.0) / 2.0];
        let w = h[(2, 0)] * centre[0] + h[(2, 1)] * centre[1] + h[(2, 2)];
        if w == 0.0 {
            bail!("homography {h_ab:?} sends the centre of image A to infinity");
        }
        if w < 0.0 {
            h = -h;
        }
        let h_inv = h.try_inverse().filter(|m| m.iter().all(|v| v.is_finite()));
        let Some(h_inv) = h_inv else { bail!("homography {h_ab:?} is singular") };
        // singular up to rounding: |det| against the product of the column lengths (Hadamard's
        // bound), which a large translation — one column far longer than the others — cannot make
        // small the way the largest entry does
        let det = h.determinant();
        let columns: f64 = (0..3).map(|c| h.column(c).norm()).product();
        ensure!(
            det.abs() > 1e-12 * columns,
            "homography {h_ab:?} is (nearly) singular: determinant {det:e} against column lengths {:.3e}, \
             {:.3e}, {:.3e}",
            h.column(0).norm(),
            h.column(1).norm(),
            h.column(2).norm()
        );
        Ok(Homography { h, h_inv, size_a, size_b })
    }

    /// The matrix A → B (normalised: largest entry magnitude 1, centre of A at `w > 0`), row-major.
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| self.h[(i, j)]))
    }

    /// The mapping B → A.
    pub fn inverted(&self) -> Homography {
        Homography { h: self.h_inv, h_inv: self.h, size_a: self.size_b, size_b: self.size_a }
    }

    /// The square crop-and-zoom of a `side × side` image: the square of side `side / zoom` whose
    /// top-left pixel centre is `origin` (pixels, `docs/conventions.md` §1) scaled up to `side × side`,
    /// as the mapping from the whole image to the zoomed one: `x' = (x + 0.5 − origin)·zoom − 0.5`.
    pub fn crop_zoom(side: u32, zoom: f64, origin: [f64; 2]) -> Result<Homography> {
        ensure!(zoom.is_finite() && zoom >= 1.0, "zoom {zoom} must be at least 1");
        let t = |o: f64| zoom * (0.5 - o) - 0.5;
        Homography::new(
            [[zoom, 0.0, t(origin[0])], [0.0, zoom, t(origin[1])], [0.0, 0.0, 1.0]],
            [side, side],
            [side, side],
        )
    }

    /// The matrix B → A, row-major.
    pub fn inverse_matrix(&self) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| self.h_inv[(i, j)]))
    }
}

#[inline]
fn apply(h: &Matrix3<f64>, p: [f64; 2]) -> Option<[f64; 2]> {
    let w = h[(2, 0)] * p[0] + h[(2, 1)] * p[1] + h[(2, 2)];
    if w.is_nan() || w <= 0.0 {
        return None;
    }
    let x = (h[(0, 0)] * p[0] + h[(0, 1)] * p[1] + h[(0, 2)]) / w;
    let y = (h[(1, 0)] * p[0] + h[(1, 1)] * p[1] + h[(1, 2)]) / w;
    (x.is_finite() && y.is_finite()).then_some([x, y])
}

impl ImageMapping for Homography {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        apply(&self.h, a)
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        apply(&self.h_inv, b)
    }
    fn size_a(&self) -> [u32; 2] {
        self.size_a
    }
    fn size_b(&self) -> [u32; 2] {
        self.size_b
    }
}

/// Random homography parameters; field names and defaults are those of rpautrat/SuperPoint's
/// `sample_homography` (its function defaults). Amplitudes are fractions of the image size;
/// `max_angle` is in radians.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HomographyConfig {
    pub perspective: bool,
    pub scaling: bool,
    pub rotation: bool,
    pub translation: bool,
    /// Number of random scales tried (besides scale 1).
    pub n_scales: usize,
    /// Number of evenly spaced angles in `[−max_angle, max_angle]` tried (besides angle 0).
    pub n_angles: usize,
    /// Scales ~ truncated normal(1, scaling_amplitude/2), cut at 2 σ.
    pub scaling_amplitude: f64,
    pub perspective_amplitude_x: f64,
    pub perspective_amplitude_y: f64,
    /// Side of the sampled source patch as a fraction of the image side.
    pub patch_ratio: f64,
    /// Radians.
    pub max_angle: f64,
    /// When false, the patch stays inside the source image (no black borders in the warped image).
    pub allow_artifacts: bool,
    /// Extra translation range (fraction of the image size) when artefacts are allowed.
    pub translation_overflow: f64,
}

impl Default for HomographyConfig {
    fn default() -> Self {
        HomographyConfig {
            perspective: true,
            scaling: true,
            rotation: true,
            translation: true,
            n_scales: 5,
            n_angles: 25,
            scaling_amplitude: 0.1,
            perspective_amplitude_x: 0.1,
            perspective_amplitude_y: 0.1,
            patch_ratio: 0.5,
            max_angle: std::f64::consts::FRAC_PI_2,
            allow_artifacts: false,
            translation_overflow: 0.0,
        }
    }
}

impl HomographyConfig {
    pub fn validate(&self) -> Result<()> {
        let finite = [
            ("scaling_amplitude", self.scaling_amplitude),
            ("perspective_amplitude_x", self.perspective_amplitude_x),
            ("perspective_amplitude_y", self.perspective_amplitude_y),
            ("patch_ratio", self.patch_ratio),
            ("max_angle", self.max_angle),
            ("translation_overflow", self.translation_overflow),
        ];
        for (name, v) in finite {
            ensure!(v.is_finite() && v >= 0.0, "homography config: {name} = {v} must be finite and ≥ 0");
        }
        ensure!(
            self.patch_ratio > 0.0 && self.patch_ratio <= 1.0,
            "homography config: patch_ratio = {} must be in (0, 1]",
            self.patch_ratio
        );
        Ok(())
    }
}

/// `tf.truncated_normal`: normal(mean, std), redrawn while more than 2 σ from the mean.
fn truncated_normal<R: Rng>(rng: &mut R, mean: f64, std: f64) -> f64 {
    if std == 0.0 {
        return mean;
    }
    let n = Normal::new(mean, std).expect("finite, positive std");
    loop {
        let v = n.sample(rng);
        if (v - mean).abs() <= 2.0 * std {
            return v;
        }
    }
}

/// `tf.random_uniform((), lo, hi)`: `lo + (hi − lo)·u`, `u ∈ [0, 1)` (no error when `hi ≤ lo`).
fn uniform<R: Rng>(rng: &mut R, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

fn all_inside(pts: &[[f64; 2]; 4]) -> bool {
    pts.iter().flatten().all(|v| (0.0..1.0).contains(v))
}

fn centred_map(pts: &[[f64; 2]; 4], f: impl Fn([f64; 2]) -> [f64; 2]) -> [[f64; 2]; 4] {
    let c = [pts.iter().map(|p| p[0]).sum::<f64>() / 4.0, pts.iter().map(|p| p[1]).sum::<f64>() / 4.0];
    pts.map(|p| {
        let q = f([p[0] - c[0], p[1] - c[1]]);
        [q[0] + c[0], q[1] + c[1]]
    })
}

/// The homography sending the four points `from[i]` to `to[i]` exactly, by [`homography_dlt`]; an
/// error for points in degenerate position (three collinear in either set).
pub fn homography_from_points(from: &[[f64; 2]; 4], to: &[[f64; 2]; 4]) -> Result<Matrix3<f64>> {
    ensure!(
        !has_collinear_triple(from) && !has_collinear_triple(to),
        "degenerate corner configuration (three points on a line): no homography"
    );
    let h = homography_dlt(from, to).context("degenerate corner configuration: no homography")?;
    Ok(Matrix3::from_fn(|i, j| h[i][j]))
}

/// Whether three of the four points lie on one line (relative to their spread).
fn has_collinear_triple(p: &[[f64; 2]; 4]) -> bool {
    let scale = p.iter().flat_map(|q| p.iter().map(move |r| (q[0] - r[0]).abs() + (q[1] - r[1]).abs()));
    let scale = scale.fold(0.0, f64::max);
    const TRIPLES: [[usize; 3]; 4] = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
    TRIPLES.iter().any(|&[i, j, k]| {
        let area = (p[j][0] - p[i][0]) * (p[k][1] - p[i][1]) - (p[j][1] - p[i][1]) * (p[k][0] - p[i][0]);
        area.abs() <= 1e-12 * scale * scale
    })
}

/// The one homography solver of the project, the direct linear transform on `src[i] → dst[i]`
/// (pixels, any count ≥ 4), scaled to `h[2][2] = 1`, row-major like [`Homography::new`] and
/// [`Homography::matrix`]:
///
/// - four points: the exact solution of the 8×8 system with `h[2][2] = 1` (LU; the four points map
///   exactly, to ~1e-12 px), or, when that system is singular, the general case below;
/// - more: least squares as OpenCV's homography kernel — both point sets shifted to their centroid
///   and scaled to a mean L1 distance of 1, the smallest eigenvector of `LᵀL` over the two
///   equations per correspondence, the normalisation undone.
///
/// `None` for degenerate input (fewer than four points, all points of a set coinciding, or a
/// non-finite solution); points in degenerate position (three collinear) give a singular or
/// meaningless matrix — callers that may see them check first, as [`homography_from_points`] does.
pub fn homography_dlt(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<[[f64; 3]; 3]> {
    if src.len() < 4 || src.len() != dst.len() {
        return None;
    }
    if src.len() == 4 {
        if let Some(h) = four_point_exact(src, dst) {
            return Some(h);
        }
    }
    let n = src.len() as f64;
    let centroid = |p: &[[f64; 2]]| {
        let s = p.iter().fold([0.0, 0.0], |a, q| [a[0] + q[0], a[1] + q[1]]);
        [s[0] / n, s[1] / n]
    };
    let (c_s, c_d) = (centroid(src), centroid(dst));
    let l1 = |p: &[[f64; 2]], c: [f64; 2]| {
        p.iter().map(|q| (q[0] - c[0]).abs() + (q[1] - c[1]).abs()).sum::<f64>()
    };
    let (l_s, l_d) = (l1(src, c_s), l1(dst, c_d));
    if l_s.abs() < f64::EPSILON || l_d.abs() < f64::EPSILON {
        return None;
    }
    let (s_s, s_d) = (n / l_s, n / l_d);
    let pairs = src.iter().zip(dst).map(|(p, q)| {
        (
            [(p[0] - c_s[0]) * s_s, (p[1] - c_s[1]) * s_s, 1.0],
            [(q[0] - c_d[0]) * s_d, (q[1] - c_d[1]) * s_d, 1.0],
        )
    });
    let h0 = dlt_kernel(pairs, false)?;
    let inv_norm_d = Matrix3::new(1.0 / s_d, 0.0, c_d[0], 0.0, 1.0 / s_d, c_d[1], 0.0, 0.0, 1.0);
    let norm_s = Matrix3::new(s_s, 0.0, -c_s[0] * s_s, 0.0, s_s, -c_s[1] * s_s, 0.0, 0.0, 1.0);
    let h = inv_norm_d * h0 * norm_s;
    let h = h / h[(2, 2)];
    h.iter().all(|x| x.is_finite()).then(|| std::array::from_fn(|i| std::array::from_fn(|j| h[(i, j)])))
}

/// Four correspondences: the 8×8 system of the DLT with `h22 = 1`, solved exactly (LU).
fn four_point_exact(from: &[[f64; 2]], to: &[[f64; 2]]) -> Option<[[f64; 3]; 3]> {
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for i in 0..4 {
        let ([x, y], [u, v]) = (from[i], to[i]);
        let rx = [x, y, 1.0, 0.0, 0.0, 0.0, -x * u, -y * u];
        let ry = [0.0, 0.0, 0.0, x, y, 1.0, -x * v, -y * v];
        for j in 0..8 {
            a[(2 * i, j)] = rx[j];
            a[(2 * i + 1, j)] = ry[j];
        }
        b[2 * i] = u;
        b[2 * i + 1] = v;
    }
    let h = a.lu().solve(&b)?;
    let h = [[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], 1.0]];
    h.iter().flatten().all(|x| x.is_finite()).then_some(h)
}

/// [`homography_dlt`]'s kernel on homogeneous points (rays): `b[i] ∝ H·a[i]` for any directions,
/// e.g. unit bearing vectors of two cameras (a rotation or a plane seen from two centres), with no
/// normalisation (unit vectors are already well conditioned). Every row of `b × (H·a) = 0` is used,
/// so no coordinate is privileged. Scaled to a unit Frobenius norm (the sign is arbitrary); `None`
/// with fewer than four rays or a non-finite solution.
pub fn homography_dlt_rays(a: &[[f64; 3]], b: &[[f64; 3]]) -> Option<Matrix3<f64>> {
    if a.len() < 4 || a.len() != b.len() {
        return None;
    }
    let h = dlt_kernel(a.iter().copied().zip(b.iter().copied()), true)?;
    let norm = h.norm();
    (norm.is_finite() && norm > 0.0).then(|| h / norm)
}

/// The smallest eigenvector of `LᵀL`, `L` holding for each pair `(a, b)` the rows of
/// `b × (H·a) = 0` — the two of OpenCV's kernel (exact for `b = (x, y, 1)`), and with `all_rows`
/// the third as well. Row-major 3×3, unscaled.
fn dlt_kernel(pairs: impl Iterator<Item = ([f64; 3], [f64; 3])>, all_rows: bool) -> Option<Matrix3<f64>> {
    let mut ltl = SMatrix::<f64, 9, 9>::zeros();
    for (a, b) in pairs {
        // b2·(h1·a) − b0·(h3·a) and b2·(h2·a) − b1·(h3·a): with b2 = 1 these are OpenCV's rows
        let lx = SVector::<f64, 9>::from([
            b[2] * a[0],
            b[2] * a[1],
            b[2] * a[2],
            0.0,
            0.0,
            0.0,
            -b[0] * a[0],
            -b[0] * a[1],
            -b[0] * a[2],
        ]);
        let ly = SVector::<f64, 9>::from([
            0.0,
            0.0,
            0.0,
            b[2] * a[0],
            b[2] * a[1],
            b[2] * a[2],
            -b[1] * a[0],
            -b[1] * a[1],
            -b[1] * a[2],
        ]);
        ltl += lx * lx.transpose() + ly * ly.transpose();
        if all_rows {
            // b1·(h1·a) − b0·(h2·a)
            let lz = SVector::<f64, 9>::from([
                b[1] * a[0],
                b[1] * a[1],
                b[1] * a[2],
                -b[0] * a[0],
                -b[0] * a[1],
                -b[0] * a[2],
                0.0,
                0.0,
                0.0,
            ]);
            ltl += lz * lz.transpose();
        }
    }
    let eig = ltl.symmetric_eigen();
    let imin = eig.eigenvalues.imin();
    let v = eig.eigenvectors.column(imin);
    let h = Matrix3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
    h.iter().all(|x| x.is_finite()).then_some(h)
}

/// Sample a random homography for images of `size = [width, height]` as rpautrat's
/// `sample_homography`: the corners of the warped image B come from a random patch of the original
/// image A (patch ratio, perspective, scaling, translation, rotation, in that order; without
/// artefacts every candidate must keep the patch inside A). Returns the mapping A → B.
pub fn sample_homography<R: Rng>(
    config: &HomographyConfig,
    size: [u32; 2],
    rng: &mut R,
) -> Result<Homography> {
    config.validate()?;
    let margin = (1.0 - config.patch_ratio) / 2.0;
    let pr = config.patch_ratio;
    let corners: [[f64; 2]; 4] = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
    let mut pts = corners.map(|[x, y]| [margin + pr * x, margin + pr * y]);

    if config.perspective {
        let (mut ax, mut ay) = (config.perspective_amplitude_x, config.perspective_amplitude_y);
        if !config.allow_artifacts {
            ax = ax.min(margin);
            ay = ay.min(margin);
        }
        let dy = truncated_normal(rng, 0.0, ay / 2.0);
        let dl = truncated_normal(rng, 0.0, ax / 2.0);
        let dr = truncated_normal(rng, 0.0, ax / 2.0);
        let shift = [[dl, dy], [dl, -dy], [dr, dy], [dr, -dy]];
        for (p, s) in pts.iter_mut().zip(shift) {
            p[0] += s[0];
            p[1] += s[1];
        }
    }

    if config.scaling {
        let mut candidates = vec![centred_map(&pts, |q| q)];
        for _ in 0..config.n_scales {
            let s = truncated_normal(rng, 1.0, config.scaling_amplitude / 2.0);
            candidates.push(centred_map(&pts, |q| [q[0] * s, q[1] * s]));
        }
        // As the reference: with artefacts the first n_scales candidates (scale 1 included) are valid.
        let valid: Vec<usize> = if config.allow_artifacts {
            (0..config.n_scales.max(1)).collect()
        } else {
            (0..candidates.len()).filter(|&i| all_inside(&candidates[i])).collect()
        };
        if let Some(&i) = pick(rng, &valid) {
            pts = candidates[i];
        }
    }

    if config.translation {
        let min_over = |f: &dyn Fn(&[f64; 2]) -> f64| pts.iter().map(f).fold(f64::INFINITY, f64::min);
        let mut t_min = [min_over(&|p| p[0]), min_over(&|p| p[1])];
        let mut t_max = [min_over(&|p| 1.0 - p[0]), min_over(&|p| 1.0 - p[1])];
        if config.allow_artifacts {
            for v in t_min.iter_mut().chain(t_max.iter_mut()) {
                *v += config.translation_overflow;
            }
        }
        let tx = uniform(rng, -t_min[0], t_max[0]);
        let ty = uniform(rng, -t_min[1], t_max[1]);
        for p in pts.iter_mut() {
            p[0] += tx;
            p[1] += ty;
        }
    }

    if config.rotation {
        let n = config.n_angles;
        let mut angles = vec![0.0];
        angles.extend((0..n).map(|i| {
            if n == 1 {
                -config.max_angle
            } else {
                -config.max_angle + 2.0 * config.max_angle * i as f64 / (n - 1) as f64
            }
        }));
        // Row vector times [[cos, −sin], [sin, cos]], as the reference.
        let candidates: Vec<_> = angles
            .iter()
            .map(|a| {
                let (s, c) = a.sin_cos();
                centred_map(&pts, |q| [q[0] * c + q[1] * s, -q[0] * s + q[1] * c])
            })
            .collect();
        let valid: Vec<usize> = if config.allow_artifacts {
            (0..n.max(1)).collect()
        } else {
            (0..candidates.len()).filter(|&i| all_inside(&candidates[i])).collect()
        };
        if let Some(&i) = pick(rng, &valid) {
            pts = candidates[i];
        }
    }

    let [w, h] = size.map(f64::from);
    let from = corners.map(|p| [p[0] * w, p[1] * h]);
    let to = pts.map(|p| [p[0] * w, p[1] * h]);
    // The sampled matrix maps B's corners to the patch of A: it is B → A.
    let h_ba = homography_from_points(&from, &to)?;
    let h_ab = h_ba.try_inverse().context("sampled homography is singular")?;
    Homography::new(std::array::from_fn(|i| std::array::from_fn(|j| h_ab[(i, j)])), size, size)
}

fn pick<'a, R: Rng, T>(rng: &mut R, items: &'a [T]) -> Option<&'a T> {
    if items.is_empty() {
        None
    } else {
        Some(&items[rng.random_range(0..items.len())])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn map(h: &[[f64; 3]; 3], p: [f64; 2]) -> [f64; 2] {
        let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
        [(h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w, (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w]
    }

    #[test]
    fn dlt_is_exact_for_four_points_and_least_squares_beyond() {
        let h = [[0.9, 0.1, 12.0], [-0.05, 1.1, -7.0], [2e-4, -1e-4, 1.0]];
        let close = |a: &[[f64; 3]; 3], tol: f64| {
            (0..3).all(|i| (0..3).all(|j| (a[i][j] - h[i][j]).abs() <= tol * (1.0 + h[i][j].abs())))
        };
        let four = [[3.0, 4.0], [300.0, 5.0], [10.0, 200.0], [250.0, 220.0]];
        let dst: Vec<_> = four.iter().map(|&p| map(&h, p)).collect();
        assert!(close(&homography_dlt(&four, &dst).unwrap(), 1e-12));
        let many: Vec<[f64; 2]> = (0..50).map(|i| [(i * 37 % 311) as f64, (i * 53 % 229) as f64]).collect();
        let dst: Vec<_> = many.iter().map(|&p| map(&h, p)).collect();
        assert!(close(&homography_dlt(&many, &dst).unwrap(), 1e-9));
        assert!(homography_dlt(&many[..3], &dst[..3]).is_none());
        assert!(homography_dlt(&[[1.0, 1.0]; 6], &dst[..6]).is_none(), "all points coincide");
        // between rays, the homography a plane induces, R + t·nᵀ/d, for directions on the whole sphere
        let r = *nalgebra::Rotation3::from_euler_angles(0.2, -0.4, 0.7).matrix();
        let hm = r + nalgebra::Vector3::new(0.3, -0.1, 0.2) * nalgebra::RowVector3::new(0.1, 0.2, 0.9);
        let rays: Vec<[f64; 3]> = (0..12)
            .map(|i| {
                let (t, p) = (0.3 + 0.25 * i as f64, 1.7 * i as f64);
                [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]
            })
            .collect();
        let imaged: Vec<[f64; 3]> = rays
            .iter()
            .map(|r| {
                let v = hm * nalgebra::Vector3::from(*r);
                (v / v.norm()).into()
            })
            .collect();
        for n in [4, 12] {
            let est = homography_dlt_rays(&rays[..n], &imaged[..n]).unwrap();
            let est = est * (hm[(2, 2)] / est[(2, 2)]);
            assert!((est - hm).abs().max() < 1e-9, "{n} rays: {est}");
        }
    }

    #[test]
    fn round_trip_is_exact_wherever_valid() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let cfg = HomographyConfig { allow_artifacts: true, patch_ratio: 0.85, ..Default::default() };
        for _ in 0..50 {
            let h = sample_homography(&cfg, [320, 240], &mut rng).unwrap();
            for _ in 0..200 {
                let p = [rng.random_range(-50.0..370.0), rng.random_range(-50.0..290.0)];
                if let Some(q) = h.forward(p) {
                    let b = h.inverse(q).unwrap();
                    assert!((b[0] - p[0]).hypot(b[1] - p[1]) <= 1e-6);
                }
                if let Some(q) = h.inverse(p) {
                    let b = h.forward(q).unwrap();
                    assert!((b[0] - p[0]).hypot(b[1] - p[1]) <= 1e-6);
                }
            }
        }
    }

    #[test]
    fn points_at_or_behind_infinity_are_invalid() {
        // w = 1 − x/100: the line x = 100 goes to infinity.
        let h = Homography::new([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-0.01, 0.0, 1.0]], [64, 64], [64, 64])
            .unwrap();
        assert!(h.forward([99.0, 5.0]).is_some());
        assert!(h.forward([100.0, 5.0]).is_none());
        assert!(h.forward([150.0, 5.0]).is_none());
        // A negated matrix is the same homography.
        let neg =
            Homography::new([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.01, 0.0, -1.0]], [64, 64], [64, 64])
                .unwrap();
        assert_eq!(neg.forward([10.0, 5.0]), h.forward([10.0, 5.0]));
    }

    #[test]
    fn crop_zoom_maps_the_crop_onto_the_whole_image() {
        // the 64-pixel square at pixel (10, 20) of a 128² image, zoomed 2×
        let z = Homography::crop_zoom(128, 2.0, [10.0, 20.0]).unwrap();
        let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12;
        assert!(close(z.forward([9.5, 19.5]).unwrap(), [-0.5, -0.5]));
        assert!(close(z.forward([9.5 + 64.0, 19.5 + 64.0]).unwrap(), [127.5, 127.5]));
        let inv = z.inverted();
        assert!(close(inv.forward([127.5, -0.5]).unwrap(), [73.5, 19.5]));
        assert!(close(inv.inverse([73.5, 19.5]).unwrap(), [127.5, -0.5]));
        assert!(Homography::crop_zoom(128, 0.5, [0.0, 0.0]).is_err());
        assert!(Homography::crop_zoom(128, f64::NAN, [0.0, 0.0]).is_err());
    }

    #[test]
    fn singular_or_nan_matrix_is_an_error() {
        let e = Homography::new([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]], [8, 8], [8, 8]);
        assert!(e.unwrap_err().to_string().contains("singular"));
        assert!(Homography::new([[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [8, 8], [8, 8])
            .is_err());
        // a large translation is no reason to call a homography singular
        let far =
            Homography::new([[1.0, 0.0, 1e4], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [8, 8], [8, 8]).unwrap();
        assert!((far.forward([1.0, 2.0]).unwrap()[0] - 10001.0).abs() < 1e-9);
    }

    /// Without artefacts, every pixel of B comes from inside A (the patch never leaves the image).
    #[test]
    fn no_artifacts_keeps_warped_image_inside_source() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let cfg = HomographyConfig::default();
        for _ in 0..100 {
            let h = sample_homography(&cfg, [160, 120], &mut rng).unwrap();
            for c in [[0.0, 0.0], [160.0, 0.0], [0.0, 120.0], [160.0, 120.0], [80.0, 60.0]] {
                let a = h.inverse(c).unwrap();
                assert!(
                    a[0] >= -1e-9 && a[0] <= 160.0 + 1e-9 && a[1] >= -1e-9 && a[1] <= 120.0 + 1e-9,
                    "{a:?}"
                );
            }
        }
    }

    /// With every perturbation off, the sample is the central patch zoom: B's corners come from
    /// A's patch corners `margin·size`, hand-computed.
    #[test]
    fn disabled_perturbations_give_the_central_patch() {
        let cfg = HomographyConfig {
            perspective: false,
            scaling: false,
            rotation: false,
            translation: false,
            ..Default::default()
        };
        let h = sample_homography(&cfg, [200, 100], &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
        let a = h.inverse([0.0, 0.0]).unwrap();
        assert!((a[0] - 50.0).abs() < 1e-9 && (a[1] - 25.0).abs() < 1e-9);
        let a = h.inverse([200.0, 100.0]).unwrap();
        assert!((a[0] - 150.0).abs() < 1e-9 && (a[1] - 75.0).abs() < 1e-9);
    }

    #[test]
    fn same_seed_same_homography() {
        let cfg = HomographyConfig::default();
        let a = sample_homography(&cfg, [64, 64], &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
        let b = sample_homography(&cfg, [64, 64], &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
        let c = sample_homography(&cfg, [64, 64], &mut ChaCha8Rng::seed_from_u64(6)).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn config_reads_partial_json_with_reference_defaults() {
        let c: HomographyConfig = serde_json::from_str(r#"{"patch_ratio": 0.85}"#).unwrap();
        assert_eq!(c.patch_ratio, 0.85);
        assert_eq!(c.n_angles, 25);
        assert!(!c.allow_artifacts);
        assert!(serde_json::from_str::<HomographyConfig>(r#"{"patch_ration": 0.85}"#).is_err());
    }
}
