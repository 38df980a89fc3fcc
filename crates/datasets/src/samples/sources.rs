//! Source pictures for the sample sets: the photographs of the fisheye set's **test split** — found
//! as the fisheye set finds its photographs ([`crate::fisheye_set::photos`]: the wallpaper packages,
//! scikit-image through `$FSP_PYTHON`, or a folder), split by the same content hash, so never a
//! training or validation photograph — read at run time and never stored in the repository; or,
//! when there are none or they are not wanted, seeded procedural scenes.

use crate::fisheye_set::photos::{self, PhotoConfig, PhotoRecord};
use crate::fisheye_set::{FisheyeSetConfig, Split};
use anyhow::{Context, Result};
use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Where the pictures come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Sources {
    /// The test-split photographs of the fisheye set's own sources (the default photograph
    /// configuration, [`PhotoConfig::default`]), else procedural scenes.
    Auto,
    /// The test-split photographs among the jpg/png files of this folder (split by content hash as
    /// the fisheye set splits the photographs of `make-fisheye-set --photos`).
    PhotoDir(PathBuf),
    /// Procedural scenes only (what tests use: no packages, no Python).
    Procedural,
}

/// Longest side a source photograph keeps once decoded (larger ones are shrunk by an integer box
/// filter): about twice the largest view a sample cuts from it.
const MAX_PHOTO_SIDE: u32 = 3072;

/// The resolved sources: which photographs (hashed, not decoded yet), or procedural scenes.
#[derive(Clone, Debug)]
pub struct PictureSources {
    /// `"test-split photographs"`, `"test-split photographs in <folder>"` or `"procedural"`,
    /// recorded in the sample marker.
    pub kind: String,
    /// The photographs used, in order (empty for procedural scenes).
    pub photos: Vec<PhotoRecord>,
    /// What the search left out or did not find, in words (for the person building the set).
    pub notes: Vec<String>,
    seed: u64,
}

impl PictureSources {
    /// Resolve `sources`: find the photographs, keep those of the test split whose shorter side is
    /// at least `min_side` pixels (smaller ones would be enlarged into blur), or prepare procedural
    /// scenes from `seed` — with a note saying why when photographs were asked for. A folder
    /// without a usable test-split photograph is an error naming it.
    pub fn resolve(sources: &Sources, seed: u64, min_side: u32) -> Result<PictureSources> {
        let set = FisheyeSetConfig::default();
        let cfg = match sources {
            Sources::Procedural => return Ok(Self::procedural(seed, vec![])),
            Sources::Auto => PhotoConfig::default(),
            Sources::PhotoDir(d) => PhotoConfig { folder: Some(d.clone()), ..PhotoConfig::none() },
        };
        let found = photos::find(&cfg, set.test_fraction, set.validation_fraction)?;
        let mut notes = found.notes;
        let test: Vec<PhotoRecord> = found.records.into_iter().filter(|r| r.split == Split::Test).collect();
        let n_test = test.len();
        let sized: Vec<(PhotoRecord, bool)> = test
            .into_par_iter()
            .map(|r| {
                let big = image::image_dimensions(&r.file).is_ok_and(|(w, h)| w.min(h) >= min_side);
                (r, big)
            })
            .collect();
        let kept: Vec<PhotoRecord> = sized.iter().filter(|(_, big)| *big).map(|(r, _)| r.clone()).collect();
        if kept.len() < n_test {
            notes.push(format!(
                "{} test-split photographs left out: shorter side under {min_side} px",
                n_test - kept.len()
            ));
        }
        if kept.is_empty() {
            let why = format!(
                "no test-split photograph of at least {min_side} px ({n_test} test-split photographs found)"
            );
            if let Sources::PhotoDir(d) = sources {
                anyhow::bail!(
                    "{}: {why}; a photograph's split is a salted hash of its contents, so only some \
                     photographs of a folder are test photographs (docs/data.md)",
                    d.display()
                );
            }
            notes.push(format!("{why}: the sample set uses procedural scenes"));
            return Ok(Self::procedural(seed, notes));
        }
        let kind = match sources {
            Sources::PhotoDir(d) => format!("test-split photographs in {}", d.display()),
            _ => "test-split photographs".into(),
        };
        Ok(PictureSources { kind, photos: kept, notes, seed })
    }

    fn procedural(seed: u64, notes: Vec<String>) -> PictureSources {
        PictureSources { kind: "procedural".into(), photos: Vec::new(), notes, seed }
    }

    /// Decode the photographs (in parallel); a file that cannot be decoded is an error naming it.
    pub fn load(&self) -> Result<Pictures> {
        let photos = self
            .photos
            .par_iter()
            .map(|r| {
                let img = crate::image_file::open(&r.file)
                    .with_context(|| format!("decoding source photo {}", r.file.display()))?;
                Ok(photos::shrink(&img.to_rgb8(), MAX_PHOTO_SIDE))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Pictures { photos, seed: self.seed })
    }
}

/// Decoded source pictures.
pub struct Pictures {
    photos: Vec<RgbImage>,
    seed: u64,
}

impl Pictures {
    /// Procedural scenes from `seed` (no photographs).
    pub fn procedural(seed: u64) -> Pictures {
        Pictures { photos: Vec::new(), seed }
    }

    /// The number of photographs (0: procedural scenes).
    pub fn photo_count(&self) -> usize {
        self.photos.len()
    }

    /// Which source picture number `i` is: the photograph's index in [`PictureSources::photos`]
    /// (they cycle), or `i` itself for procedural scenes.
    pub fn source_index(&self, i: usize) -> usize {
        if self.photos.is_empty() {
            i
        } else {
            i % self.photos.len()
        }
    }

    /// Picture number `i` covering at least `w × h` pixels: photograph `i` (cycling through them)
    /// scaled, aspect kept, by the smallest factor that makes it cover `w × h` (triangle filter,
    /// so shrinking averages rather than aliases), or procedural scene `i` generated at `w × h`.
    pub fn cover(&self, i: usize, w: u32, h: u32) -> RgbImage {
        let (w, h) = (w.max(2), h.max(2));
        if self.photos.is_empty() {
            return procedural_scene(
                w,
                h,
                self.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(i as u64),
            );
        }
        let photo = &self.photos[i % self.photos.len()];
        let f = (w as f64 / photo.width() as f64).max(h as f64 / photo.height() as f64);
        let size = |s: u32, min: u32| ((s as f64 * f).ceil() as u32).max(min);
        let (nw, nh) = (size(photo.width(), w), size(photo.height(), h));
        image::imageops::resize(photo, nw, nh, image::imageops::FilterType::Triangle)
    }
}

/// scikit-image's `data` folder, asked of `$FSP_PYTHON`; `None` when Python or the package is missing.
pub fn skimage_data_dir() -> Option<PathBuf> {
    let py = crate::env::python()?;
    let out = std::process::Command::new(py)
        .args(["-c", "import skimage, os; print(os.path.dirname(skimage.__file__))"])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let dir = Path::new(String::from_utf8(out.stdout).ok()?.trim()).join("data");
    dir.is_dir().then_some(dir)
}

/// A seeded scene with structure a keypoint detector responds to: a smooth two-colour gradient
/// background, value-noise texture, and random filled rectangles, discs, triangles and checkerboard
/// patches in random colours.
pub fn procedural_scene(w: u32, h: u32, seed: u64) -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let c0: [f32; 3] =
        [rng.random_range(30.0..200.0), rng.random_range(30.0..200.0), rng.random_range(30.0..200.0)];
    let c1: [f32; 3] =
        [rng.random_range(30.0..200.0), rng.random_range(30.0..200.0), rng.random_range(30.0..200.0)];
    let angle: f32 = rng.random_range(0.0..std::f32::consts::TAU);
    let (ca, sa) = (angle.cos(), angle.sin());
    // Value noise on a coarse grid, bilinearly interpolated.
    let cell = (w.max(h) / 12).max(2) as f32;
    let gw = (w as f32 / cell) as usize + 2;
    let gh = (h as f32 / cell) as usize + 2;
    let grid: Vec<f32> = (0..gw * gh).map(|_| rng.random_range(-25.0..25.0)).collect();
    let mut img = RgbImage::from_fn(w, h, |x, y| {
        let t = ((x as f32 * ca + y as f32 * sa) / w.max(h) as f32 * 0.5 + 0.5).clamp(0.0, 1.0);
        let (gx, gy) = (x as f32 / cell, y as f32 / cell);
        let (ix, iy) = (gx as usize, gy as usize);
        let (fx, fy) = (gx - ix as f32, gy - iy as f32);
        let g = |i: usize, j: usize| grid[j * gw + i];
        let n = (1.0 - fy) * ((1.0 - fx) * g(ix, iy) + fx * g(ix + 1, iy))
            + fy * ((1.0 - fx) * g(ix, iy + 1) + fx * g(ix + 1, iy + 1));
        Rgb([0, 1, 2].map(|c| (c0[c] * (1.0 - t) + c1[c] * t + n).clamp(0.0, 255.0) as u8))
    });
    let size = w.min(h) as f32;
    let n_shapes = 12 + (w as usize * h as usize / 20_000).min(40);
    for _ in 0..n_shapes {
        let colour = Rgb([rng.random::<u8>(), rng.random::<u8>(), rng.random::<u8>()]);
        let cx = rng.random_range(0.0..w as f32);
        let cy = rng.random_range(0.0..h as f32);
        let r = rng.random_range(0.04..0.16) * size;
        let kind = rng.random_range(0..4u32);
        let rot: f32 = rng.random_range(0.0..std::f32::consts::PI);
        let (cr, sr) = (rot.cos(), rot.sin());
        let tri: Vec<[f32; 2]> = (0..3)
            .map(|_| [cx + rng.random_range(-r..r) * 1.5, cy + rng.random_range(-r..r) * 1.5])
            .collect();
        let (x0, x1) = (((cx - 2.0 * r).max(0.0)) as u32, ((cx + 2.0 * r).min(w as f32 - 1.0)) as u32);
        let (y0, y1) = (((cy - 2.0 * r).max(0.0)) as u32, ((cy + 2.0 * r).min(h as f32 - 1.0)) as u32);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f32 - cx, y as f32 - cy);
                let (u, v) = (dx * cr + dy * sr, -dx * sr + dy * cr);
                let inside = match kind {
                    0 => u.abs() < r && v.abs() < 0.6 * r,
                    1 => dx * dx + dy * dy < r * r,
                    2 => in_triangle([x as f32, y as f32], &tri),
                    _ => {
                        u.abs() < r
                            && v.abs() < r
                            && ((((u + r) / (0.5 * r)) as i32 + ((v + r) / (0.5 * r)) as i32) % 2 == 0)
                    }
                };
                if inside {
                    img.put_pixel(x, y, colour);
                }
            }
        }
    }
    img
}

fn in_triangle(p: [f32; 2], t: &[[f32; 2]]) -> bool {
    let s = |a: [f32; 2], b: [f32; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    let (d0, d1, d2) = (s(t[0], t[1]), s(t[1], t[2]), s(t[2], t[0]));
    (d0 >= 0.0 && d1 >= 0.0 && d2 >= 0.0) || (d0 <= 0.0 && d1 <= 0.0 && d2 <= 0.0)
}

/// Bilinear sample of an RGB image at pixel `[x, y]` (`docs/conventions.md` §1 centres), coordinates clamped to the
/// image (edge pixels extend outwards). Returns floats in `[0, 255]`.
pub fn sample_rgb(img: &RgbImage, p: [f64; 2]) -> [f32; 3] {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let x = p[0].clamp(0.0, w - 1.0);
    let y = p[1].clamp(0.0, h - 1.0);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = ((x0 + 1).min(img.width() - 1), (y0 + 1).min(img.height() - 1));
    let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let px = |x, y| img.get_pixel(x, y).0.map(|v| v as f32);
    let (a, b, c, d) = (px(x0, y0), px(x1, y0), px(x0, y1), px(x1, y1));
    [0, 1, 2].map(|k| (1.0 - fy) * ((1.0 - fx) * a[k] + fx * b[k]) + fy * ((1.0 - fx) * c[k] + fx * d[k]))
}
