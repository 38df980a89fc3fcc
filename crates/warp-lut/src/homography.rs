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
        let det = h.determinant();
        ensure!(det.abs() > 1e-12, "homography {h_ab:?} is (nearly) singular: determinant {det:e}");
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

/// The homography sending the four points `from[i]` to `to[i]` exactly (a direct 8×8 linear solve
/// with `h22 = 1`); an error for points in degenerate position (three collinear).
pub fn homography_from_points(from: &[[f64; 2]; 4], to: &[[f64; 2]; 4]) -> Result<Matrix3<f64>> {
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
    let h = a.lu().solve(&b).context("degenerate corner configuration: no homography")?;
    Ok(Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0))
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
