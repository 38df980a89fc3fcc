//! HPatches, `hpatches-sequences-release` layout (`docs/conventions.md` §6): one folder per sequence, `i_*` for
//! illumination and `v_*` for viewpoint changes, each holding `1.ppm … 6.ppm` and `H_1_2 … H_1_6`
//! (3×3, whitespace separated) mapping pixels of image 1 to pixels of image n. Pairs are (1, n).
//!
//! Benchmarks bring both images of a pair to one target size (320×240 for repeatability, 640×480
//! for H_c), each image on its own ([`ResizeMode`]): by default as the SuperPoint evaluation does
//! (one scale factor so that the image covers the target, then a centred crop), or stretched with
//! separate x and y factors. The homography is adjusted for both images with the
//! `docs/conventions.md` §1 convention `x' = (x + 0.5)·s − 0.5`: `H' = T_n · H · T_1⁻¹`, `T` the
//! image's resize (and crop) ([`resized_homography`], [`resize_transform`]).

use crate::Subset;
use anyhow::{bail, Context, Result};
use image::GrayImage;
use nalgebra::Matrix3;
use std::path::{Path, PathBuf};
use warp_lut::{preprocess, GrayF32, PixelMapBuf};

/// `[width, height]` of the repeatability protocol (the paper's 240×320, H×W).
pub const REPEATABILITY_SIZE: [u32; 2] = [320, 240];
/// `[width, height]` of the homography-estimation (H_c) protocol (480×640, H×W).
pub const HOMOGRAPHY_SIZE: [u32; 2] = [640, 480];

/// Number of images per sequence.
pub const IMAGES_PER_SEQUENCE: usize = 6;

/// One HPatches sequence, checked on load: its six images exist and its five homographies parse.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// Folder name, e.g. `i_ajuntament`.
    pub name: String,
    pub subset: Subset,
    pub dir: PathBuf,
    /// `homographies[n - 2]` = `H_1_n` (image 1 → image n, pixels), n = 2..=6.
    pub homographies: [Matrix3<f64>; IMAGES_PER_SEQUENCE - 1],
}

impl Sequence {
    /// Path of image `n` (1-based, 1..=6).
    pub fn image_path(&self, n: usize) -> PathBuf {
        self.dir.join(format!("{n}.ppm"))
    }

    /// `H_1_n` for n = 2..=6.
    pub fn homography(&self, n: usize) -> Result<Matrix3<f64>> {
        if !(2..=IMAGES_PER_SEQUENCE).contains(&n) {
            bail!("sequence {}: no homography H_1_{n} (pairs are (1, n), n = 2..=6)", self.name);
        }
        Ok(self.homographies[n - 2])
    }
}

/// How an image is brought to a benchmark's target size.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ResizeMode {
    /// Scale by one factor, the smallest that makes the image cover the target, then crop the
    /// centre (rpautrat/SuperPoint's `ratio_preserving_resize`): no distortion, a margin lost.
    #[default]
    Crop,
    /// Scale x and y by separate factors to the target: nothing lost, portrait and odd-aspect images
    /// squashed.
    Stretch,
}

impl std::str::FromStr for ResizeMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "crop" => Ok(ResizeMode::Crop),
            "stretch" => Ok(ResizeMode::Stretch),
            _ => Err(format!("{s:?}: expected crop or stretch")),
        }
    }
}

impl ResizeMode {
    pub fn as_str(self) -> &'static str {
        match self {
            ResizeMode::Crop => "crop",
            ResizeMode::Stretch => "stretch",
        }
    }
}

/// The resize of an image of `size` pixels to `target` (`[w, h]`) under `mode`: the intermediate
/// size it is resampled to, the top-left pixel of the crop taken from that, and the matrix of the
/// whole step (original pixels → target pixels).
#[derive(Clone, Debug, PartialEq)]
pub struct ResizeTransform {
    pub resized: [u32; 2],
    pub crop_origin: [u32; 2],
    pub matrix: Matrix3<f64>,
}

/// See [`ResizeTransform`]. Crop mode resizes to `round(size · s)` with `s = max(tw/w, th/h)` (at least
/// the target on both axes) and crops the centre, offset `⌊(resized − target)/2⌋` as TensorFlow's
/// `resize_image_with_crop_or_pad`; the matrix uses the exact per-axis factors of that integer size.
pub fn resize_transform(size: [u32; 2], target: [u32; 2], mode: ResizeMode) -> ResizeTransform {
    match mode {
        ResizeMode::Stretch => {
            ResizeTransform { resized: target, crop_origin: [0, 0], matrix: resize_matrix(size, target) }
        }
        ResizeMode::Crop => {
            let s = (target[0] as f64 / size[0] as f64).max(target[1] as f64 / size[1] as f64);
            let resized: [u32; 2] =
                std::array::from_fn(|i| ((size[i] as f64 * s).round() as u32).max(target[i]));
            let crop_origin: [u32; 2] = std::array::from_fn(|i| (resized[i] - target[i]) / 2);
            let shift = Matrix3::new(
                1.0,
                0.0,
                -(crop_origin[0] as f64),
                0.0,
                1.0,
                -(crop_origin[1] as f64),
                0.0,
                0.0,
                1.0,
            );
            ResizeTransform { resized, crop_origin, matrix: shift * resize_matrix(size, resized) }
        }
    }
}

/// The most an image may be enlarged (per axis) to reach a protocol size. Beyond it one pixel of
/// the image spans more than 4 of the protocol's, so the correct distance ε (3 px), the NMS boxes
/// and the 4 px border measure interpolation rather than the image: such a pair's number would be
/// averaged in as if it meant something.
pub const MAX_ENLARGEMENT: u32 = 4;

/// Check, before anything is evaluated, that every image of `seqs` reaches `target` (`[W, H]`;
/// `flag` names the option that set it, e.g. `--hc-size`) enlarged at most [`MAX_ENLARGEMENT`]×
/// on each axis — under either [`ResizeMode`] the larger of `W/w` and `H/h`. Errors name the first
/// image too small, its size and the smallest size the protocol can use.
pub fn check_image_sizes(seqs: &[Sequence], target: [u32; 2], flag: &str) -> Result<()> {
    let min = target.map(|t| t.div_ceil(MAX_ENLARGEMENT));
    for seq in seqs {
        for n in 1..=IMAGES_PER_SEQUENCE {
            let path = seq.image_path(n);
            let (w, h) = image::image_dimensions(&path)
                .with_context(|| format!("reading the size of image {}", path.display()))?;
            if w < min[0] || h < min[1] {
                let factor = (target[0] as f64 / w as f64).max(target[1] as f64 / h as f64);
                bail!(
                    "HPatches image {} is {w}×{h}: the protocol brings it to {}×{} ({flag}), enlarging \
                     it {factor:.1}×; images must be at least {}×{} (enlarged at most {MAX_ENLARGEMENT}×) \
                     for its ε, NMS and border to measure the image",
                    path.display(),
                    target[0],
                    target[1],
                    min[0],
                    min[1]
                );
            }
        }
    }
    Ok(())
}

/// A resized image pair (1, n) of a sequence, as the benchmarks use it.
#[derive(Clone, Debug)]
pub struct Pair {
    /// Sequence name.
    pub sequence: String,
    pub subset: Subset,
    /// The second image's index n (2..=6).
    pub index: usize,
    /// Image 1, 8-bit grey (`docs/conventions.md` §8 grey conversion, area resize, `floor(v + 0.5)`).
    pub image_a: GrayImage,
    /// Image n, likewise.
    pub image_b: GrayImage,
    /// Ground truth mapping pixels of `image_a` to pixels of `image_b` at the resized sizes.
    pub h: Matrix3<f64>,
}

impl Pair {
    /// `"<sequence>/1_<n>"`, unique within a data set.
    pub fn name(&self) -> String {
        format!("{}/1_{}", self.sequence, self.index)
    }
}

/// Read every sequence under `root` (folders whose names start with `i_` or `v_`; anything else is
/// ignored), sorted by name. Errors name the missing image or the malformed homography file; a root
/// with no sequence at all is an error too.
pub fn load_sequences(root: &Path) -> Result<Vec<Sequence>> {
    let entries =
        std::fs::read_dir(root).with_context(|| format!("reading HPatches folder {}", root.display()))?;
    let mut seqs = Vec::new();
    for entry in entries {
        let entry = entry.with_context(|| format!("reading HPatches folder {}", root.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let subset = if name.starts_with("i_") {
            Subset::Illumination
        } else if name.starts_with("v_") {
            Subset::Viewpoint
        } else {
            continue;
        };
        if !entry.path().is_dir() {
            continue;
        }
        seqs.push(load_sequence(&entry.path(), name, subset)?);
    }
    if seqs.is_empty() {
        bail!("{}: no HPatches sequence folders (i_* or v_*) found", root.display());
    }
    seqs.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(seqs)
}

fn load_sequence(dir: &Path, name: String, subset: Subset) -> Result<Sequence> {
    for n in 1..=IMAGES_PER_SEQUENCE {
        let p = dir.join(format!("{n}.ppm"));
        if !p.is_file() {
            bail!("HPatches sequence {name}: missing image {}", p.display());
        }
    }
    let mut homographies = [Matrix3::identity(); IMAGES_PER_SEQUENCE - 1];
    for (i, h) in homographies.iter_mut().enumerate() {
        let p = dir.join(format!("H_1_{}", i + 2));
        if !p.is_file() {
            bail!("HPatches sequence {name}: missing homography file {}", p.display());
        }
        *h = read_homography(&p)?;
    }
    Ok(Sequence { name, subset, dir: dir.to_path_buf(), homographies })
}

/// Parse a 3×3 homography file: nine whitespace-separated finite numbers, row-major, invertible.
pub fn read_homography(path: &Path) -> Result<Matrix3<f64>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    parse_homography(&text).with_context(|| format!("homography file {}", path.display()))
}

fn parse_homography(text: &str) -> Result<Matrix3<f64>> {
    let vals: Vec<&str> = text.split_whitespace().collect();
    // a token that is no number is named first: counting it as a number would mislead
    if let Some((i, bad)) = vals.iter().enumerate().find(|(_, s)| s.parse::<f64>().is_err()) {
        let shown: String = bad.chars().take(40).collect();
        bail!(
            "token {} of {} (`{shown}`) is not a number; expected 9 numbers (3×3, row by row, \
             whitespace separated)",
            i + 1,
            vals.len()
        );
    }
    if vals.len() != 9 {
        bail!("expected 9 numbers (3×3, row by row, whitespace separated), found {}", vals.len());
    }
    let mut m = [0.0; 9];
    for (i, (v, s)) in m.iter_mut().zip(&vals).enumerate() {
        *v = s.parse::<f64>()?;
        if !v.is_finite() {
            bail!("entry ({}, {}) is not finite ({s}); expected a finite number", i / 3, i % 3);
        }
    }
    let h = Matrix3::from_row_slice(&m);
    // singular up to rounding: |det| against the product of the column lengths (Hadamard's bound,
    // 1 for orthogonal columns), which no column's own scale — a large translation, pixels against
    // ratios — can make small
    let columns: f64 = (0..3).map(|c| h.column(c).norm()).product();
    if columns == 0.0 || h.determinant().abs() <= 1e-12 * columns {
        bail!(
            "the matrix is singular (determinant {:e}, columns of lengths {:.3e}, {:.3e}, {:.3e}): \
             not a homography",
            h.determinant(),
            h.column(0).norm(),
            h.column(1).norm(),
            h.column(2).norm()
        );
    }
    Ok(h)
}

/// Write `h` in the HPatches text format (three lines of three numbers), atomically.
pub fn write_homography(path: &Path, h: &Matrix3<f64>) -> Result<()> {
    let mut s = String::new();
    for r in 0..3 {
        let row: Vec<String> = (0..3).map(|c| format!("{:.12e}", h[(r, c)])).collect();
        s.push_str(&row.join(" "));
        s.push('\n');
    }
    atomic_file::write_bytes(path, s.as_bytes())
}

/// The matrix of resizing an image from `from` to `to` pixels (`[w, h]`), `docs/conventions.md` §1 per axis:
/// `x' = (x + 0.5)·sx − 0.5`, `y' = (y + 0.5)·sy − 0.5`, i.e. `[[sx, 0, 0.5sx − 0.5], [0, sy, 0.5sy − 0.5], [0, 0, 1]]`.
pub fn resize_matrix(from: [u32; 2], to: [u32; 2]) -> Matrix3<f64> {
    let sx = to[0] as f64 / from[0] as f64;
    let sy = to[1] as f64 / from[1] as f64;
    Matrix3::new(sx, 0.0, 0.5 * sx - 0.5, 0.0, sy, 0.5 * sy - 0.5, 0.0, 0.0, 1.0)
}

/// `H' = S_b · H · S_a⁻¹`: the homography between image A resized `size_a → target_a` and image B
/// resized `size_b → target_b`, given `h` between the originals (A → B, pixels).
pub fn resized_homography(
    h: &Matrix3<f64>,
    size_a: [u32; 2],
    target_a: [u32; 2],
    size_b: [u32; 2],
    target_b: [u32; 2],
) -> Matrix3<f64> {
    transformed_homography(h, &resize_matrix(size_a, target_a), &resize_matrix(size_b, target_b))
}

/// `H' = T_b · H · T_a⁻¹`: the homography between the images `h` relates (A → B) after each was
/// transformed by its resize (and crop) matrix `t_a`, `t_b`.
pub fn transformed_homography(h: &Matrix3<f64>, t_a: &Matrix3<f64>, t_b: &Matrix3<f64>) -> Matrix3<f64> {
    // resize-and-crop matrices are diagonal-plus-translation with positive scales: always invertible
    let t_a_inv = t_a.try_inverse().expect("resize matrices are invertible");
    t_b * h * t_a_inv
}

/// Apply a homography to a pixel; `None` where the point maps to infinity.
pub fn apply_homography(h: &Matrix3<f64>, p: [f64; 2]) -> Option<[f64; 2]> {
    let v = h * nalgebra::Vector3::new(p[0], p[1], 1.0);
    if v[2].abs() < 1e-300 || !v[2].is_finite() {
        return None;
    }
    Some([v[0] / v[2], v[1] / v[2]])
}

/// Load pair (1, n) of `seq`, both images converted to grey and brought to `target` (`[w, h]`) by
/// `mode`, with the homography adjusted to the resized images.
pub fn load_pair(seq: &Sequence, n: usize, target: [u32; 2], mode: ResizeMode) -> Result<Pair> {
    let h = seq.homography(n)?;
    let (image_a, t_a) = load_resized(&seq.image_path(1), target, mode)?;
    let (image_b, t_b) = load_resized(&seq.image_path(n), target, mode)?;
    let h = transformed_homography(&h, &t_a, &t_b);
    Ok(Pair { sequence: seq.name.clone(), subset: seq.subset, index: n, image_a, image_b, h })
}

/// All pairs (1, 2) … (1, 6) of every sequence, in sequence order.
pub fn load_pairs(seqs: &[Sequence], target: [u32; 2], mode: ResizeMode) -> Result<Vec<Pair>> {
    use rayon::prelude::*;
    let jobs: Vec<(usize, usize)> =
        (0..seqs.len()).flat_map(|s| (2..=IMAGES_PER_SEQUENCE).map(move |n| (s, n))).collect();
    jobs.par_iter().map(|&(s, n)| load_pair(&seqs[s], n, target, mode)).collect()
}

/// Read an image, convert to grey and bring it to `target` by `mode`; returns it with the matrix of
/// that step (original pixels → returned pixels).
fn load_resized(path: &Path, target: [u32; 2], mode: ResizeMode) -> Result<(GrayImage, Matrix3<f64>)> {
    let img = crate::image_file::open(path)?;
    let t = resize_transform([img.width(), img.height()], target, mode);
    let grey = resize_grey(&preprocess::grey_f32(&img), t.resized);
    let [ox, oy] = t.crop_origin;
    let grey = if t.resized == target {
        grey
    } else {
        image::imageops::crop_imm(&grey, ox, oy, target[0], target[1]).to_image()
    };
    Ok((preprocess::round_to_u8(&grey), t.matrix))
}

/// Resize a grey image: area averaging (OpenCV `INTER_AREA`) when both axes shrink; when either axis
/// grows, bilinear interpolation at `x = (x' + 0.5)/s − 0.5` (the `docs/conventions.md` §1 mapping, clamped to the
/// image so the border does not blend with black) — OpenCV's `INTER_AREA` would use a sharper,
/// nearly nearest-neighbour rule there. Both keep the `docs/conventions.md` §1 geometry that [`resize_matrix`] assumes.
pub fn resize_grey(img: &GrayF32, target: [u32; 2]) -> GrayF32 {
    let size = [img.width(), img.height()];
    if target[0] <= size[0] && target[1] <= size[1] {
        return preprocess::resize_area(img, target).expect("both axes shrink");
    }
    let inv = resize_matrix(target, size);
    let max = [size[0] as f64 - 1.0, size[1] as f64 - 1.0];
    let map = PixelMapBuf::from_fn(target, |p| {
        let q = apply_homography(&inv, p)?;
        Some([q[0].clamp(0.0, max[0]), q[1].clamp(0.0, max[1])])
    });
    warp_lut::remap_f32(img, map.view())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resize_matrix_matches_the_pixel_convention() {
        // 640 → 320: pixel 0 and 1 of the original straddle pixel 0 of the half-size image.
        let s = resize_matrix([640, 480], [320, 240]);
        let p = apply_homography(&s, [0.5, 0.5]).unwrap();
        assert!((p[0] - 0.0).abs() < 1e-12 && (p[1] - 0.0).abs() < 1e-12);
        // The image corners of the area [-0.5, W-0.5) map to the corners of the new area.
        let c = apply_homography(&s, [639.5, 479.5]).unwrap();
        assert!((c[0] - 319.5).abs() < 1e-12 && (c[1] - 239.5).abs() < 1e-12);
    }

    #[test]
    fn parse_rejects_bad_matrices() {
        assert!(parse_homography("1 0 0 0 1 0 0 0").unwrap_err().to_string().contains("9 numbers"));
        assert!(parse_homography("1 0 0 0 1 0 0 0 x").unwrap_err().to_string().contains("`x`"));
        assert!(parse_homography("1 0 0 0 1 0 0 0 nan").unwrap_err().to_string().contains("not finite"));
        assert!(parse_homography("1 2 3 2 4 6 0 0 1").unwrap_err().to_string().contains("singular"));
        // tokens that are not numbers are named, not counted as numbers
        let e = parse_homography("foo bar").unwrap_err().to_string();
        assert!(e.contains("token 1 of 2 (`foo`) is not a number") && !e.contains("found 2"), "{e}");
        // a large translation is a homography, however small |det| is against its largest entry
        let t = parse_homography("1 0 10000\n0 1 0\n0 0 1\n").unwrap();
        assert_eq!(t[(0, 2)], 10000.0);
        assert!(parse_homography("1 0 10000 0 0 0 0 0 1").unwrap_err().to_string().contains("singular"));
        assert!(parse_homography("2 4 1e4 1 2 5e3 0 0 1").unwrap_err().to_string().contains("singular"));
        let h = parse_homography("0.9 0.01 12\n-0.02 1.1 -3\n1e-5 2e-5 1\n").unwrap();
        assert_eq!(h[(0, 2)], 12.0);
        assert_eq!(h[(2, 0)], 1e-5);
    }
}
