//! The fisheye test set of `docs/conventions.md` §6 and §8 (RobotCar-style): from base images, illumination pairs
//! (`I_γ = round(255·(I/255)^γ)`, `γ ~ U[0.1, 2]`, identity ground truth) and viewpoint pairs (one
//! test-bank warp per base image, or several distinct ones: [`plan_per_image`];
//! `I' = round(bilinear(I, F⁻¹(x')))` with a zero border, not multiplied by the mask), at every
//! requested square size; and the export of such a set (`pairs.json` plus PNGs) and its reader.

use crate::robotcar::BaseImage;
use crate::Subset;
use anyhow::{bail, ensure, Context, Result};
use fisheye_camera::{FisheyeCamera, SquareFraming};
use image::GrayImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use warp_lut::{FisheyeWarp, Identity, ImageMapping, PixelMapBuf, WarpBank, WarpParams};

/// Side of the repeatability images (256×256).
pub const REPEATABILITY_SIDE: u32 = 256;
/// Side of the matching (M_c, RMSE) images (512×512).
pub const MATCHING_SIDE: u32 = 512;

/// Range of the illumination pairs' gamma (`docs/conventions.md` §6).
pub const GAMMA_RANGE: (f64, f64) = (0.1, 2.0);

/// The random choices for one pair of each subset: its base image, its gamma and its warp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairPlan {
    /// Index of the base image.
    pub base: usize,
    /// Which of its base image's draws this is, `0..draws`.
    pub draw: usize,
    /// How many pairs of each subset its base image gives (`pairs_per_image` of [`plan_per_image`]).
    pub draws: usize,
    pub gamma: f64,
    pub warp: WarpParams,
}

/// One plan per base image: [`plan_per_image`] with one pair of each subset per image.
pub fn plan(n_base: usize, test_bank: &WarpBank, seed: u64) -> Result<Vec<PairPlan>> {
    plan_per_image(n_base, 1, test_bank, seed)
}

/// `per_image` plans per base image, base image by base image: plan `q = i·per_image + j` (draw `j`
/// of base image `i`) has the `q`-th gamma drawn from `ChaCha8Rng::seed_from_u64(seed)` and
/// test-bank warp `q` (cycling when the bank is shorter), so the `per_image` warps of one image are
/// distinct warps of the bank; with `per_image = 1` this is one gamma and warp `i` per image. For a
/// folder of few photographs: the pairs of one image are draws on one photograph, not independent
/// evidence. Errors when the bank is empty, `per_image` is 0 or exceeds the bank's warps.
pub fn plan_per_image(
    n_base: usize,
    per_image: usize,
    test_bank: &WarpBank,
    seed: u64,
) -> Result<Vec<PairPlan>> {
    if test_bank.is_empty() {
        bail!("the test warp bank is empty");
    }
    ensure!(per_image >= 1, "pairs per image must be at least 1");
    ensure!(
        per_image <= test_bank.len(),
        "{per_image} pairs per image need {per_image} distinct test warps, the test bank has {}",
        test_bank.len()
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n_base * per_image)
        .map(|q| {
            let gamma = rng.random_range(GAMMA_RANGE.0..=GAMMA_RANGE.1);
            Ok(PairPlan {
                base: q / per_image,
                draw: q % per_image,
                draws: per_image,
                gamma,
                warp: test_bank.get(q % test_bank.len())?,
            })
        })
        .collect()
}

/// One generated (or imported) test pair at one size.
#[derive(Clone, Debug)]
pub struct TestPair {
    /// Unique name: `<base index, 4 digits>_<base name>_<kind>_<side>`; with several pairs per base
    /// image `<base index>_<base name>_<draw, 2 digits>_<kind>_<side>`.
    pub name: String,
    pub kind: Subset,
    /// Name of the base image (file stem).
    pub base: String,
    /// The camera of both images (square, `side × side`).
    pub camera: FisheyeCamera,
    /// The warp of a viewpoint pair, `None` for illumination pairs.
    pub warp: Option<WarpParams>,
    /// The gamma of an illumination pair, `None` for viewpoint pairs.
    pub gamma: Option<f64>,
    pub image_a: GrayImage,
    pub image_b: GrayImage,
}

impl TestPair {
    /// `[width, height]` of both images.
    pub fn size(&self) -> [u32; 2] {
        [self.image_a.width(), self.image_a.height()]
    }

    /// The ground truth A → B: the identity for illumination pairs, `F` for viewpoint pairs.
    pub fn mapping(&self) -> Result<Box<dyn ImageMapping>> {
        Ok(match self.warp {
            None => Box::new(Identity { size: self.size() }),
            Some(w) => Box::new(FisheyeWarp::new(self.camera.clone(), w)?),
        })
    }

    /// File names of the two images in an export: `<name>_a.png`, `<name>_b.png`.
    pub fn file_names(&self) -> (String, String) {
        (format!("{}_a.png", self.name), format!("{}_b.png", self.name))
    }
}

/// `round(255·(I/255)^γ)` per pixel, rounding with `floor(v + 0.5)`.
pub fn gamma_image(img: &GrayImage, gamma: f64) -> GrayImage {
    let table: Vec<u8> = (0..=255u32)
        .map(|v| (255.0 * (v as f64 / 255.0).powf(gamma) + 0.5).floor().clamp(0.0, 255.0) as u8)
        .collect();
    GrayImage::from_fn(img.width(), img.height(), |x, y| image::Luma([table[img[(x, y)][0] as usize]]))
}

/// Warp an image with `F` (`docs/conventions.md` §8): `I'(x') = round(bilinear(I, F⁻¹(x')))`, zero border.
pub fn warp_image(img: &GrayImage, warp: &FisheyeWarp) -> GrayImage {
    let map = PixelMapBuf::warp_map(warp);
    warp_lut::remap_u8(img, map.view())
}

/// Build the pairs: for every plan, one illumination and one viewpoint pair per side
/// (`base.images[j]` must be the image at `sides[j]`). `camera` is the camera of the original,
/// uncropped images, `framing` how the base images were made square; each side gets
/// `camera.square_framed(side, framing)`. Ordered by side, then kind (illumination first), then
/// plan.
pub fn make_pairs(
    bases: &[BaseImage],
    sides: &[u32],
    camera: &FisheyeCamera,
    framing: SquareFraming,
    plans: &[PairPlan],
) -> Result<Vec<TestPair>> {
    use rayon::prelude::*;
    let mut jobs = Vec::new();
    for (j, &side) in sides.iter().enumerate() {
        let cam = camera.square_framed(side, framing).with_context(|| format!("camera at {side}×{side}"))?;
        for kind in [Subset::Illumination, Subset::Viewpoint] {
            for p in plans {
                jobs.push((j, side, cam.clone(), kind, *p));
            }
        }
    }
    jobs.into_par_iter()
        .map(|(j, side, cam, kind, p)| {
            let base = bases.get(p.base).context("pair plan names a missing base image")?;
            let img = base.images.get(j).context("base image lacks a requested size")?;
            ensure!(img.dimensions() == (side, side), "base image {} is not {side}×{side}", base.name);
            let draw = if p.draws > 1 { format!("_{:02}", p.draw) } else { String::new() };
            let name = format!("{:04}_{}{draw}_{}_{side}", p.base, base.name, kind.as_str());
            let (image_b, warp, gamma) = match kind {
                Subset::Illumination => (gamma_image(img, p.gamma), None, Some(p.gamma)),
                Subset::Viewpoint => {
                    let w = FisheyeWarp::new(cam.clone(), p.warp)?;
                    (warp_image(img, &w), Some(p.warp), None)
                }
            };
            Ok(TestPair {
                name,
                kind,
                base: base.name.clone(),
                camera: cam,
                warp,
                gamma,
                image_a: img.clone(),
                image_b,
            })
        })
        .collect()
}

/// File name of the export's index.
pub const PAIRS_JSON: &str = "pairs.json";

/// One entry of `pairs.json` (`docs/formats.md` §6). `base` is an extra field (the base image's name).
#[derive(Serialize, Deserialize)]
struct Entry {
    name: String,
    kind: Subset,
    size: [u32; 2],
    image_a: String,
    image_b: String,
    camera: serde_json::Value,
    warp: Option<WarpParams>,
    gamma: Option<f64>,
    #[serde(default)]
    base: String,
}

#[derive(Serialize, Deserialize)]
struct Index {
    pairs: Vec<Entry>,
}

/// Write every pair's two PNGs and `DIR/pairs.json`, all or nothing (`atomic_file::replace_dir`).
pub fn export(dir: &Path, pairs: &[TestPair]) -> Result<()> {
    atomic_file::replace_dir(dir, PAIRS_JSON, |tmp| {
        use rayon::prelude::*;
        pairs.par_iter().try_for_each(|p| -> Result<()> {
            let (a, b) = p.file_names();
            atomic_file::write_png(&tmp.join(a), &p.image_a)?;
            atomic_file::write_png(&tmp.join(b), &p.image_b)
        })?;
        let entries = pairs
            .iter()
            .map(|p| {
                let (image_a, image_b) = p.file_names();
                Ok(Entry {
                    name: p.name.clone(),
                    kind: p.kind,
                    size: p.size(),
                    image_a,
                    image_b,
                    camera: fisheye_camera::io::camera_to_json(&p.camera, &Default::default())?,
                    warp: p.warp,
                    gamma: p.gamma,
                    base: p.base.clone(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let mut text = serde_json::to_string_pretty(&Index { pairs: entries })?;
        text.push('\n');
        atomic_file::write_bytes(&tmp.join(PAIRS_JSON), text.as_bytes())
    })
}

/// A pair as listed in an export, images not yet read.
#[derive(Clone, Debug)]
pub struct ExportedPair {
    pub name: String,
    pub kind: Subset,
    pub base: String,
    pub size: [u32; 2],
    pub image_a: PathBuf,
    pub image_b: PathBuf,
    pub camera: FisheyeCamera,
    pub warp: Option<WarpParams>,
    pub gamma: Option<f64>,
}

impl ExportedPair {
    /// Read both images (8-bit grey, of the listed size) into a [`TestPair`].
    pub fn load(&self) -> Result<TestPair> {
        let read = |p: &Path| -> Result<GrayImage> {
            let img = crate::image_file::open(p).with_context(|| format!("pair image {}", p.display()))?;
            let g = match img {
                image::DynamicImage::ImageLuma8(g) => g,
                other => bail!("{}: expected an 8-bit grey PNG, found {:?}", p.display(), other.color()),
            };
            ensure!(
                [g.width(), g.height()] == self.size,
                "{}: image is {}×{}, pairs.json says {:?}",
                p.display(),
                g.width(),
                g.height(),
                self.size
            );
            Ok(g)
        };
        Ok(TestPair {
            name: self.name.clone(),
            kind: self.kind,
            base: self.base.clone(),
            camera: self.camera.clone(),
            warp: self.warp,
            gamma: self.gamma,
            image_a: read(&self.image_a)?,
            image_b: read(&self.image_b)?,
        })
    }
}

/// Read and check `DIR/pairs.json`: every entry's fields, that illumination pairs carry a gamma and
/// no warp (viewpoint pairs the converse), that the camera has the pair's size, that names are unique
/// and that both image files exist. Errors name the file, the entry and the field.
pub fn read_export(dir: &Path) -> Result<Vec<ExportedPair>> {
    let path = dir.join(PAIRS_JSON);
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let index: Index = serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let mut names = std::collections::HashSet::new();
    index
        .pairs
        .into_iter()
        .enumerate()
        .map(|(i, e)| {
            let ctx = || format!("{} entry {i} (`{}`)", path.display(), e.name);
            check_entry(dir, &e, &mut names).with_context(ctx)
        })
        .collect()
}

fn check_entry(dir: &Path, e: &Entry, names: &mut std::collections::HashSet<String>) -> Result<ExportedPair> {
    ensure!(!e.name.is_empty(), "field `name` is empty");
    ensure!(names.insert(e.name.clone()), "field `name`: duplicate pair name");
    match e.kind {
        Subset::Illumination => {
            ensure!(e.warp.is_none(), "field `warp`: an illumination pair has no warp (must be null)");
            let g = e.gamma.context("field `gamma`: an illumination pair needs a gamma")?;
            ensure!(g.is_finite() && g > 0.0, "field `gamma`: {g} must be finite and > 0");
        }
        Subset::Viewpoint => {
            ensure!(e.gamma.is_none(), "field `gamma`: a viewpoint pair has no gamma (must be null)");
            e.warp
                .context("field `warp`: a viewpoint pair needs a warp")?
                .validate()
                .context("field `warp`")?;
        }
    }
    let camera = fisheye_camera::io::camera_from_json(&e.camera).context("field `camera`")?;
    let cam_size = fisheye_camera::Camera::size(&camera);
    ensure!(
        cam_size == e.size,
        "field `camera`: camera size {cam_size:?} differs from the pair's size {:?}",
        e.size
    );
    let file = |f: &str, field: &str| -> Result<PathBuf> {
        ensure!(
            !f.is_empty() && Path::new(f).file_name() == Some(std::ffi::OsStr::new(f)),
            "field `{field}`: `{f}` must be a plain file name"
        );
        let p = dir.join(f);
        ensure!(p.is_file(), "field `{field}`: image {} is missing", p.display());
        Ok(p)
    };
    Ok(ExportedPair {
        name: e.name.clone(),
        kind: e.kind,
        base: e.base.clone(),
        size: e.size,
        image_a: file(&e.image_a, "image_a")?,
        image_b: file(&e.image_b, "image_b")?,
        camera,
        warp: e.warp,
        gamma: e.gamma,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_matches_the_formula() {
        let img = GrayImage::from_fn(16, 16, |x, y| image::Luma([(x + 16 * y) as u8]));
        for g in [0.1, 0.5, 1.0, 1.7, 2.0] {
            let out = gamma_image(&img, g);
            for (p, q) in img.pixels().zip(out.pixels()) {
                let want = (255.0 * (p[0] as f64 / 255.0).powf(g)).round();
                assert_eq!(q[0] as f64, want, "gamma {g}, value {}", p[0]);
            }
        }
        assert_eq!(gamma_image(&img, 1.0), img, "gamma 1 is the identity");
    }

    #[test]
    fn plan_draws_gammas_in_range_and_cycles_the_bank() {
        let bank = WarpBank::sample(3, 2, &Default::default()).unwrap();
        let p = plan(5, &bank, 9).unwrap();
        assert_eq!(p.len(), 5);
        assert!(p.iter().all(|q| (GAMMA_RANGE.0..=GAMMA_RANGE.1).contains(&q.gamma)));
        assert_eq!(p[2].warp, bank.warps[0]);
        assert_eq!(p[3].warp, bank.warps[1]);
        assert_ne!(p[0].gamma, p[1].gamma);
        let q = plan(5, &bank, 9).unwrap();
        assert_eq!(p, q, "same seed, same plan");
        assert_ne!(plan(5, &bank, 10).unwrap()[0].gamma, p[0].gamma);
    }

    #[test]
    fn several_pairs_per_image_draw_distinct_warps_and_keep_one_pair_per_image_as_it_was() {
        let bank = WarpBank::sample(3, 7, &Default::default()).unwrap();
        assert_eq!(plan_per_image(4, 1, &bank, 9).unwrap(), plan(4, &bank, 9).unwrap());
        let p = plan_per_image(2, 3, &bank, 9).unwrap();
        assert_eq!(p.len(), 6);
        assert_eq!(
            p.iter().map(|q| (q.base, q.draw, q.draws)).collect::<Vec<_>>(),
            [(0, 0, 3), (0, 1, 3), (0, 2, 3), (1, 0, 3), (1, 1, 3), (1, 2, 3)]
        );
        for (q, plan) in p.iter().enumerate() {
            assert_eq!(plan.warp, bank.warps[q], "plan {q}: the q-th warp of the bank");
        }
        // the gammas are the first six draws of the seed's stream, as six images would get
        let six = plan(6, &bank, 9).unwrap();
        assert!(p.iter().zip(&six).all(|(a, b)| a.gamma == b.gamma));
        let e = plan_per_image(2, 8, &bank, 9).unwrap_err().to_string();
        assert!(e.contains("8 distinct test warps") && e.contains("has 7"), "{e}");
        assert!(plan_per_image(2, 0, &bank, 9).is_err());
    }
}
