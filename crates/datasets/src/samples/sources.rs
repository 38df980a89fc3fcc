//! Source pictures for the sample sets: the real photographs bundled with scikit-image (found through
//! the runner's Python, `$FSP_PYTHON`, and read at run time — never stored in the repository), or,
//! when that is unavailable or not wanted, seeded procedural scenes.

use anyhow::{Context, Result};
use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// scikit-image's photographs (and textures) used, in this order, when present.
pub const SKIMAGE_PHOTOS: &[&str] = &[
    "astronaut.png",
    "coffee.png",
    "chelsea.png",
    "rocket.jpg",
    "camera.png",
    "motorcycle_left.png",
    "hubble_deep_field.jpg",
    "brick.png",
    "gravel.png",
    "grass.png",
    "coins.png",
    "moon.png",
    "page.png",
    "ihc.png",
];

/// Where the pictures come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Sources {
    /// scikit-image's photographs if `$FSP_PYTHON` can locate them, else procedural scenes.
    Auto,
    /// The photographs of this folder (file names of [`SKIMAGE_PHOTOS`]).
    PhotoDir(PathBuf),
    /// Procedural scenes only (what tests use: no Python needed).
    Procedural,
}

/// A resolved set of source pictures.
pub struct Pictures {
    /// `"skimage"`, `"photos in <folder>"` or `"procedural"`, recorded in the sample marker.
    pub kind: String,
    photos: Vec<RgbImage>,
    seed: u64,
}

impl Pictures {
    /// Resolve `sources`: load the photographs, or prepare procedural scenes from `seed`.
    pub fn resolve(sources: &Sources, seed: u64) -> Result<Pictures> {
        let dir = match sources {
            Sources::Procedural => None,
            Sources::PhotoDir(d) => Some(d.clone()),
            Sources::Auto => skimage_data_dir(),
        };
        let procedural = || Pictures { kind: "procedural".into(), photos: Vec::new(), seed };
        let Some(dir) = dir else { return Ok(procedural()) };
        let mut photos = Vec::new();
        for name in SKIMAGE_PHOTOS {
            let p = dir.join(name);
            if p.is_file() {
                let img = image::open(&p).with_context(|| format!("reading source photo {}", p.display()))?;
                photos.push(img.to_rgb8());
            }
        }
        if photos.is_empty() {
            if matches!(sources, Sources::PhotoDir(_)) {
                anyhow::bail!(
                    "{}: none of the source photos ({}) found",
                    dir.display(),
                    SKIMAGE_PHOTOS.join(", ")
                );
            }
            return Ok(procedural());
        }
        let kind = match sources {
            Sources::PhotoDir(d) => format!("photos in {}", d.display()),
            _ => "skimage".into(),
        };
        Ok(Pictures { kind, photos, seed })
    }

    /// Picture number `i` (cycling through the photographs; procedural scenes are generated on
    /// demand at `w × h`, photographs keep their own size).
    pub fn get(&self, i: usize, w: u32, h: u32) -> RgbImage {
        if self.photos.is_empty() {
            procedural_scene(w, h, self.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(i as u64))
        } else {
            self.photos[i % self.photos.len()].clone()
        }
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
