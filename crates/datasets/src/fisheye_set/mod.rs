//! The fisheye training set: any number of fisheye pictures of random 3-D scenes textured with real
//! photographs (from system and Python packages, see [`photos`]) and procedural textures, rendered
//! through a fisheye camera ([`crate::samples::scene`]), in three splits that never share a
//! photograph or a scene seed, and beside the set a sealed test split of its own.
//!
//! ```text
//! <root>/fsp-fisheye-set.json                marker: builder version, configuration, photographs
//! <root>/<split>/manifest.json               sources (package, version, licence, file, SHA-256),
//!                                            camera, and every picture with its scene seed
//! <root>/<split>/camera.json                 the camera at the split's size (`docs/formats.md` §1)
//! <root>/<split>/images/<nnnnn>.png          grey pictures, or, for a Bayer split, RobotCar's layout:
//! <root>/<split>/mono_left/<timestamp>.png   raw RGGB mosaics and
//! <root>/<split>/models/                     the SDK camera model (intrinsics + distortion LUT)
//! ```
//!
//! `<split>` is `train`, `validation` or `test`. A photograph's split is a function of its SHA-256
//! alone ([`photos::split_of`]), so it is the same on every machine whatever else is installed; a
//! picture's scene seed is derived from (set seed, split, index). Picture `i` of a split depends only
//! on the set seed, the split's photographs, the camera and the side, so a smaller set with the
//! same photographs (the demo set) holds the first pictures of the larger one.
//!
//! The `test` split was evaluated for every shipped version and informed choices, so it is the
//! **development split** now. The **sealed test split** ([`Split::Sealed`]) is a set of its own in
//! the sibling folder `<root>-sealed` ([`sealed_root`]; its split folder is `sealed/`, laid out as
//! `test/`): pictures of the test split's photographs only, whose scene seeds and procedural
//! textures come from a seed stream that no other split uses. Building it never reads or writes
//! `<root>`.

pub mod photos;
pub mod pose_pairs;

use crate::robotcar::{list_images, FisheyeFolder, ImageKind};
use crate::samples::robotcar_set;
use crate::samples::scene::{self, PixelFormat, RayGrid, SceneParams, Texture, TexturePool};
use crate::samples::Outcome;
use anyhow::{bail, Context, Result};
use fisheye_camera::{Camera, FisheyeCamera, PinholeCamera};
use photos::{PhotoConfig, PhotoRecord};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Bumped whenever the builder's output changes, so sets built by older code are rebuilt.
pub const BUILDER_VERSION: u32 = 1;
/// The marker file at the root of a set.
pub const MARKER: &str = "fsp-fisheye-set.json";
/// Each split's manifest.
pub const MANIFEST: &str = "manifest.json";
/// First timestamp (µs) and interval (µs) of the RobotCar-layout file names.
const T0_US: u64 = 1_418_381_798_000_000;
const DT_US: u64 = 62_500;

/// The splits: the three of a fisheye set, and the sealed test split beside it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Validation,
    /// The former test split, now the development split: evaluated for every shipped version.
    Test,
    /// The sealed test split: the test split's photographs, scene seeds and procedural textures of
    /// its own stream; built into [`sealed_root`], evaluated once per shipped model.
    Sealed,
}

impl Split {
    /// The three splits a fisheye set's folder holds (the sealed split lives beside it).
    pub const ALL: [Split; 3] = [Split::Train, Split::Validation, Split::Test];

    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::Test => "test",
            Split::Sealed => "sealed",
        }
    }

    /// The split in words, for reports: `test` is the development split now.
    pub fn description(self) -> &'static str {
        match self {
            Split::Train => "training split",
            Split::Validation => "validation split",
            Split::Test => "development split (the former test split)",
            Split::Sealed => "sealed test split",
        }
    }

    /// The split whose photographs the split's pictures show: its own, the test split's for the
    /// sealed split ([`photos::split_of`] never gives `Sealed`).
    pub fn photographs(self) -> Split {
        match self {
            Split::Sealed => Split::Test,
            s => s,
        }
    }

    /// The seed stream of the split: scene seeds and procedural textures of different splits come
    /// from different streams (the sealed split's, the fourth, was never used before it).
    fn stream(self) -> u64 {
        match self {
            Split::Train => 0xF15E_0001,
            Split::Validation => 0xF15E_0002,
            Split::Test => 0xF15E_0003,
            Split::Sealed => 0xF15E_0004,
        }
    }
}

/// One split: how many pictures, their size and their format.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitConfig {
    pub count: usize,
    /// Shorter image side in pixels (the default camera is square).
    pub side: u32,
    /// Raw RGGB Bayer PNGs in RobotCar's layout (with the SDK models folder) instead of grey PNGs.
    pub bayer: bool,
}

/// Everything that determines a set (and its sealed test split).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FisheyeSetConfig {
    pub seed: u64,
    pub train: SplitConfig,
    pub validation: SplitConfig,
    pub test: SplitConfig,
    /// The sealed test split, built on its own into [`sealed_root`] ([`ensure_sealed`]). Not part
    /// of the set's marker (serialised into the sealed set's marker instead), so that it never
    /// causes the set itself to be rebuilt.
    #[serde(skip, default = "default_sealed")]
    pub sealed: SplitConfig,
    /// A camera file (any supported calibration format); `None`: the RobotCar-layout sample camera
    /// ([`robotcar_set::sample_camera`]) with its dark surround beyond 98°.
    pub camera: Option<PathBuf>,
    pub photos: PhotoConfig,
    /// Shares of the photographs that go to the test and validation splits (by hash).
    pub test_fraction: f64,
    pub validation_fraction: f64,
    /// Procedural textures per split (bricks and shape collages, seeded per split).
    pub procedural_textures: usize,
}

/// The default sealed test split: 300 pictures at 512² as RobotCar-layout Bayer frames, like the
/// test split.
fn default_sealed() -> SplitConfig {
    SplitConfig { count: 300, side: 512, bayer: true }
}

impl Default for FisheyeSetConfig {
    /// The default set: 5 000 training pictures at 256² (grey), 200 validation pictures at 256²,
    /// 300 test (development) pictures at 512² as RobotCar-layout Bayer frames (the base images of
    /// `eval-robotcar`: 256² for repeatability, 512² for matching), and a sealed test split like
    /// the test split.
    fn default() -> Self {
        FisheyeSetConfig {
            seed: 0,
            train: SplitConfig { count: 5000, side: 256, bayer: false },
            validation: SplitConfig { count: 200, side: 256, bayer: false },
            test: SplitConfig { count: 300, side: 512, bayer: true },
            sealed: default_sealed(),
            camera: None,
            photos: PhotoConfig::default(),
            test_fraction: 0.2,
            validation_fraction: 0.1,
            procedural_textures: 24,
        }
    }
}

impl FisheyeSetConfig {
    /// The demo's set: the first 16 / 4 / 16 pictures of the default set.
    pub fn demo() -> Self {
        let d = Self::default();
        FisheyeSetConfig {
            train: SplitConfig { count: 16, ..d.train.clone() },
            validation: SplitConfig { count: 4, ..d.validation.clone() },
            test: SplitConfig { count: 16, ..d.test.clone() },
            sealed: SplitConfig { count: 16, ..d.sealed.clone() },
            ..d
        }
    }

    /// A tiny set from procedural textures only (tests: fast, no packages, no Python).
    pub fn tiny(seed: u64) -> Self {
        FisheyeSetConfig {
            seed,
            train: SplitConfig { count: 6, side: 64, bayer: false },
            validation: SplitConfig { count: 2, side: 64, bayer: false },
            test: SplitConfig { count: 3, side: 96, bayer: true },
            sealed: SplitConfig { count: 3, side: 96, bayer: true },
            photos: PhotoConfig::none(),
            procedural_textures: 4,
            ..Self::default()
        }
    }

    pub fn split(&self, s: Split) -> &SplitConfig {
        match s {
            Split::Train => &self.train,
            Split::Validation => &self.validation,
            Split::Test => &self.test,
            Split::Sealed => &self.sealed,
        }
    }

    /// Checks the three splits of the set, and the sealed split when `sealed`.
    fn validate(&self, sealed: bool) -> Result<()> {
        let extra = sealed.then_some(Split::Sealed);
        for s in Split::ALL.into_iter().chain(extra) {
            let c = self.split(s);
            if c.side < 32 || c.count == 0 {
                bail!(
                    "fisheye set: the {} split needs at least one picture of at least 32 px (got {} of {})",
                    s.as_str(),
                    c.count,
                    c.side
                );
            }
        }
        let (t, v) = (self.test_fraction, self.validation_fraction);
        if !(t > 0.0 && v > 0.0 && t + v < 1.0) {
            bail!("fisheye set: test and validation fractions must be positive and sum to less than 1 (got {t}, {v})");
        }
        if self.procedural_textures == 0 {
            bail!("fisheye set: procedural_textures must be at least 1");
        }
        Ok(())
    }
}

/// Where one split's files are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitPaths {
    pub split: Split,
    pub dir: PathBuf,
    /// The picture folder (`images/` or, for Bayer, `mono_left/`).
    pub images: PathBuf,
    pub kind: ImageKind,
    /// The camera at the split's size (our camera file).
    pub camera: PathBuf,
    /// For a Bayer split: the SDK `models/` folder, camera name [`robotcar_set::CAMERA_NAME`].
    pub models: Option<PathBuf>,
    pub manifest: PathBuf,
}

impl SplitPaths {
    fn at(root: &Path, split: Split, bayer: bool) -> SplitPaths {
        let dir = root.join(split.as_str());
        SplitPaths {
            split,
            images: dir.join(if bayer { robotcar_set::CAMERA_NAME } else { "images" }),
            kind: if bayer { ImageKind::BayerRggb } else { ImageKind::Plain },
            camera: dir.join("camera.json"),
            models: bayer.then(|| dir.join("models")),
            manifest: dir.join(MANIFEST),
            dir,
        }
    }

    /// The picture files, in order.
    pub fn list(&self) -> Result<Vec<PathBuf>> {
        list_images(&self.images)
    }

    /// The split as a fisheye folder, read the way real data is: RobotCar's loader (LUT fit) for a
    /// Bayer split, the camera file otherwise.
    pub fn folder(&self) -> Result<FisheyeFolder> {
        match &self.models {
            Some(m) => FisheyeFolder::robotcar(&self.images, m, robotcar_set::CAMERA_NAME),
            None => FisheyeFolder::plain(&self.images, &self.camera),
        }
    }

    /// Name, path, picture count and manifest hash, for reports.
    pub fn summary(&self) -> Result<DataSummary> {
        let bytes =
            std::fs::read(&self.manifest).with_context(|| format!("reading {}", self.manifest.display()))?;
        let doc: Value =
            serde_json::from_slice(&bytes).with_context(|| format!("parsing {}", self.manifest.display()))?;
        let count = doc["images"].as_array().map(Vec::len).unwrap_or(0);
        Ok(DataSummary {
            name: doc["name"].as_str().unwrap_or("fisheye-set").to_string(),
            path: self.images.clone(),
            count,
            manifest_sha256: Some(photos::sha256_hex(&bytes)),
        })
    }
}

/// Where a set's splits are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FisheyeSetPaths {
    pub root: PathBuf,
    pub train: SplitPaths,
    pub validation: SplitPaths,
    /// The development split (the former test split).
    pub test: SplitPaths,
    /// The sealed test split, in [`sealed_root`] of `root` (present only once built by
    /// [`ensure_sealed`]).
    pub sealed: SplitPaths,
}

impl FisheyeSetPaths {
    pub fn at(root: &Path, cfg: &FisheyeSetConfig) -> Self {
        let p = |s: Split| SplitPaths::at(root, s, cfg.split(s).bayer);
        FisheyeSetPaths {
            root: root.to_path_buf(),
            train: p(Split::Train),
            validation: p(Split::Validation),
            test: p(Split::Test),
            sealed: SplitPaths::at(&sealed_root(root), Split::Sealed, cfg.sealed.bayer),
        }
    }

    pub fn split(&self, s: Split) -> &SplitPaths {
        match s {
            Split::Train => &self.train,
            Split::Validation => &self.validation,
            Split::Test => &self.test,
            Split::Sealed => &self.sealed,
        }
    }

    /// The summaries of the three splits of the set's folder (train, validation, test).
    pub fn summaries(&self) -> Result<Vec<DataSummary>> {
        Split::ALL.iter().map(|&s| self.split(s).summary()).collect()
    }
}

/// Which data a run used, for reports: a name, the folder, the number of pictures and, for
/// generated data, the SHA-256 of its manifest (which pins every source and seed).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DataSummary {
    pub name: String,
    pub path: PathBuf,
    pub count: usize,
    pub manifest_sha256: Option<String>,
}

impl DataSummary {
    /// The summary of any image folder: the split's summary when the folder is a split of a
    /// fisheye set, else its name and picture count (no manifest).
    pub fn of_folder(images: &Path) -> Result<DataSummary> {
        let dir = images.parent().unwrap_or(images);
        if dir.join(MANIFEST).is_file() && dir.parent().is_some_and(|r| r.join(MARKER).is_file()) {
            let split = SplitPaths {
                split: Split::Train,
                dir: dir.to_path_buf(),
                images: images.to_path_buf(),
                kind: ImageKind::Plain,
                camera: dir.join("camera.json"),
                models: None,
                manifest: dir.join(MANIFEST),
            };
            return split.summary();
        }
        let name = images.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        Ok(DataSummary {
            name,
            path: images.to_path_buf(),
            count: list_images(images)?.len(),
            manifest_sha256: None,
        })
    }
}

/// The source photographs of every picture of a fisheye-set split, by file stem: the first 12 hex
/// digits of the SHA-256 of each photograph the picture's scene may show (its manifest's `photos`).
/// A picture showing no photograph (procedural textures only) maps to an empty list. `None` when
/// `images` is not a split of a fisheye set (no manifest beside it). What the benchmarks'
/// clustered bootstrap resamples.
pub fn picture_photos(images: &Path) -> Result<Option<std::collections::BTreeMap<String, Vec<String>>>> {
    let dir = images.parent().unwrap_or(images);
    let manifest = dir.join(MANIFEST);
    if !(manifest.is_file() && dir.parent().is_some_and(|r| r.join(MARKER).is_file())) {
        return Ok(None);
    }
    let bytes = std::fs::read(&manifest).with_context(|| format!("reading {}", manifest.display()))?;
    let doc: Value =
        serde_json::from_slice(&bytes).with_context(|| format!("parsing {}", manifest.display()))?;
    let bad = |what: &str| anyhow::anyhow!("{}: {what}", manifest.display());
    let photos: Vec<String> = doc["photos"]
        .as_array()
        .ok_or_else(|| bad("no `photos` list"))?
        .iter()
        .map(|p| {
            p["sha256"]
                .as_str()
                .map(|h| h.chars().take(12).collect())
                .ok_or_else(|| bad("a photo without `sha256`"))
        })
        .collect::<Result<_>>()?;
    let mut out = std::collections::BTreeMap::new();
    for img in doc["images"].as_array().ok_or_else(|| bad("no `images` list"))? {
        let file = img["file"].as_str().ok_or_else(|| bad("an image without `file`"))?;
        let stem = Path::new(file).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let used: Vec<String> = img["photos"]
            .as_array()
            .map(|list| {
                list.iter()
                    .map(|i| {
                        i.as_u64()
                            .and_then(|i| photos.get(i as usize).cloned())
                            .ok_or_else(|| bad("a photo index out of range"))
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .transpose()?
            .unwrap_or_default();
        out.insert(stem, used);
    }
    Ok(Some(out))
}

/// The split of a fisheye set that the picture folder `images` is (read from the manifest beside
/// it: `<split>/manifest.json` of a set whose root holds the marker); `None` for any other folder.
pub fn split_of_folder(images: &Path) -> Option<Split> {
    let dir = images.parent()?;
    dir.parent().filter(|r| r.join(MARKER).is_file())?;
    let doc: Value = serde_json::from_slice(&std::fs::read(dir.join(MANIFEST)).ok()?).ok()?;
    serde_json::from_value(doc.get("split")?.clone()).ok()
}

pub use crate::env::cache_dir;

/// Where the default set lives: `<cache>/fisheye-set`.
pub fn default_root() -> PathBuf {
    cache_dir().join("fisheye-set")
}

/// Where the sealed test split of the set at `root` lives: the sibling folder `<root>-sealed`
/// (`<cache>/fisheye-set-sealed` for the default set), so that building it never touches `root`.
pub fn sealed_root(root: &Path) -> PathBuf {
    let name =
        root.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "fisheye-set".into());
    root.with_file_name(format!("{name}-sealed"))
}

/// Where the demo's set lives: `<cache>/fisheye-set-demo`.
pub fn demo_root() -> PathBuf {
    cache_dir().join("fisheye-set-demo")
}

/// The default set in the cache, built on first use (photo packages installed when possible).
pub fn ensure_default() -> Result<FisheyeSetPaths> {
    ensure_reporting(&default_root(), &FisheyeSetConfig::default())
}

/// The demo's set in the cache, built on first use.
pub fn ensure_demo() -> Result<FisheyeSetPaths> {
    ensure_reporting(&demo_root(), &FisheyeSetConfig::demo())
}

/// The sealed test split of the default set in the cache (`<cache>/fisheye-set-sealed`), built on
/// first use; the default set's own folder is not read or written.
pub fn ensure_default_sealed() -> Result<SplitPaths> {
    let (root, cfg) = (default_root(), FisheyeSetConfig::default());
    let t = Instant::now();
    let (paths, outcome) = ensure_sealed(&root, &cfg)?;
    if outcome == Outcome::Built {
        eprintln!(
            "sealed test split built in {} ({:.1} s)",
            sealed_root(&root).display(),
            t.elapsed().as_secs_f64()
        );
    }
    Ok(paths)
}

fn ensure_reporting(root: &Path, cfg: &FisheyeSetConfig) -> Result<FisheyeSetPaths> {
    let t = Instant::now();
    let (paths, outcome) = ensure(root, cfg)?;
    if outcome == Outcome::Built {
        eprintln!("fisheye set built in {} ({:.1} s)", root.display(), t.elapsed().as_secs_f64());
    }
    Ok(paths)
}

/// The root of the fisheye set containing `path` (the nearest ancestor holding the marker).
pub fn set_root(path: &Path) -> Option<PathBuf> {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    abs.ancestors().find(|p| p.join(MARKER).is_file()).map(Path::to_path_buf)
}

/// The camera of the set at `side` (shorter side), and the lens limit of its pictures.
fn camera_at(base: Option<&FisheyeCamera>, side: u32) -> Result<(FisheyeCamera, Option<f64>)> {
    match base {
        None => Ok((robotcar_set::sample_camera(side)?, Some(robotcar_set::LENS_THETA_DEG.to_radians()))),
        Some(cam) => {
            let [w, h] = cam.size();
            let s = side as f64 / w.min(h) as f64;
            let size = [((w as f64 * s).round() as u32).max(side), ((h as f64 * s).round() as u32).max(side)];
            Ok((cam.resized(size)?, None))
        }
    }
}

/// The undistorted pinhole camera that the RobotCar-layout LUT of `cam` refers to: for the default
/// camera the sample set's, else one with the focal lengths of the fisheye's centre (its scale on
/// the optical axis, `k1` for the radial polynomial).
fn pinhole_for(cam: &FisheyeCamera, default: bool, side: u32) -> Result<PinholeCamera> {
    if default {
        return robotcar_set::sample_pinhole(side);
    }
    PinholeCamera::new(cam.axis_focal(), cam.principal_point(), cam.size())
}

/// The marker of `cfg` with these photographs and this camera.
fn marker_value(cfg: &FisheyeSetConfig, records: &[PhotoRecord], camera: &Value) -> Value {
    let mut c = cfg.clone();
    c.photos.install = false;
    json!({
        "builder_version": BUILDER_VERSION,
        "config": c,
        "camera": camera,
        "photos": records.iter().map(|r| json!([r.sha256, r.split])).collect::<Vec<_>>(),
    })
}

/// The marker of the sealed split of `cfg` with these (test) photographs and this camera: the set's
/// configuration without its three splits, the sealed split's configuration, the camera and the
/// photographs.
fn sealed_marker_value(cfg: &FisheyeSetConfig, records: &[PhotoRecord], camera: &Value) -> Value {
    let mut m = marker_value(cfg, records, camera);
    if let Some(c) = m["config"].as_object_mut() {
        for s in Split::ALL {
            c.remove(s.as_str());
        }
        c.insert(Split::Sealed.as_str().into(), json!(cfg.sealed));
    }
    m
}

fn read_marker(root: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(root.join(MARKER)).ok()?).ok()
}

/// What a build of `cfg` starts from: the photographs found, the base camera (if one is given),
/// the splits to build and the marker a finished set of them carries.
struct BuildInputs {
    found: photos::FoundPhotos,
    base: Option<FisheyeCamera>,
    splits: Vec<Split>,
    want: Value,
}

impl BuildInputs {
    /// The set of `cfg` (its three splits), or with `sealed` its sealed split alone (built from the
    /// test split's photographs only).
    fn of(cfg: &FisheyeSetConfig, sealed: bool) -> Result<Self> {
        cfg.validate(sealed)?;
        let mut found = photos::find(&cfg.photos, cfg.test_fraction, cfg.validation_fraction)?;
        let base = load_base_camera(cfg)?;
        let cam_json = fisheye_camera::io::camera_to_json(
            base.as_ref().unwrap_or(&robotcar_set::sample_camera(robotcar_set::FULL_SIDE)?),
            &Default::default(),
        )?;
        let (splits, want) = if sealed {
            found.records.retain(|r| r.split == Split::Sealed.photographs());
            (vec![Split::Sealed], sealed_marker_value(cfg, &found.records, &cam_json))
        } else {
            (Split::ALL.to_vec(), marker_value(cfg, &found.records, &cam_json))
        };
        Ok(Self { found, base, splits, want })
    }

    /// Build into `root` (all or nothing), saying first what the photograph search noted.
    fn build(&self, root: &Path, cfg: &FisheyeSetConfig, keep: impl Fn(&Path) -> bool) -> Result<()> {
        for n in &self.found.notes {
            eprintln!("fisheye set: {n}");
        }
        build_with(root, cfg, &self.splits, &self.found.records, self.base.as_ref(), &self.want, keep)
    }
}

/// Make sure `root` holds the set of `cfg`: reuse it when its marker matches (same builder,
/// configuration, photographs and camera), else build it (all or nothing).
pub fn ensure(root: &Path, cfg: &FisheyeSetConfig) -> Result<(FisheyeSetPaths, Outcome)> {
    let inputs = BuildInputs::of(cfg, false)?;
    if read_marker(root).as_ref() == Some(&inputs.want) {
        return Ok((FisheyeSetPaths::at(root, cfg), Outcome::Reused));
    }
    inputs.build(root, cfg, |dest| read_marker(dest).as_ref() == Some(&inputs.want))?;
    Ok((FisheyeSetPaths::at(root, cfg), Outcome::Built))
}

/// Build the set of `cfg` into `root` even when a matching one is there (all or nothing). `root`
/// must be absent, empty or a fisheye set.
pub fn build(root: &Path, cfg: &FisheyeSetConfig) -> Result<FisheyeSetPaths> {
    BuildInputs::of(cfg, false)?.build(root, cfg, |_| false)?;
    Ok(FisheyeSetPaths::at(root, cfg))
}

/// Make sure [`sealed_root`]`(root)` holds the sealed test split of `cfg` (`cfg.sealed`): reuse it
/// when its marker matches, else build it (all or nothing). Only the test split's photographs are
/// read; `root` itself is never read or written.
pub fn ensure_sealed(root: &Path, cfg: &FisheyeSetConfig) -> Result<(SplitPaths, Outcome)> {
    let sealed = sealed_root(root);
    let paths = FisheyeSetPaths::at(root, cfg).sealed;
    let inputs = BuildInputs::of(cfg, true)?;
    if read_marker(&sealed).as_ref() == Some(&inputs.want) {
        return Ok((paths, Outcome::Reused));
    }
    inputs.build(&sealed, cfg, |dest| read_marker(dest).as_ref() == Some(&inputs.want))?;
    Ok((paths, Outcome::Built))
}

/// Build the sealed test split of `cfg` into [`sealed_root`]`(root)` even when a matching one is
/// there (all or nothing); `root` itself is never read or written.
pub fn build_sealed(root: &Path, cfg: &FisheyeSetConfig) -> Result<SplitPaths> {
    BuildInputs::of(cfg, true)?.build(&sealed_root(root), cfg, |_| false)?;
    Ok(FisheyeSetPaths::at(root, cfg).sealed)
}

fn load_base_camera(cfg: &FisheyeSetConfig) -> Result<Option<FisheyeCamera>> {
    cfg.camera.as_ref().map(|p| fisheye_camera::io::load_camera(p)).transpose()
}

/// The procedural textures of a split: alternately brick walls and shape collages.
fn procedural_textures(cfg: &FisheyeSetConfig, split: Split) -> Vec<(Value, image::RgbImage)> {
    (0..cfg.procedural_textures)
        .into_par_iter()
        .map(|k| {
            let seed =
                warp_lut::derive_seed(warp_lut::derive_seed(cfg.seed, split.stream()), 1_000_000 + k as u64);
            if k % 2 == 0 {
                (json!({"kind": "bricks", "seed": seed}), scene::brick_texture(256, seed))
            } else {
                (
                    json!({"kind": "shapes", "seed": seed}),
                    crate::samples::sources::procedural_scene(256, 256, seed),
                )
            }
        })
        .collect()
}

/// The scene seed of picture `i` of `split`.
pub fn scene_seed(set_seed: u64, split: Split, i: usize) -> u64 {
    warp_lut::derive_seed(warp_lut::derive_seed(set_seed, split.stream()), i as u64)
}

fn build_with(
    root: &Path,
    cfg: &FisheyeSetConfig,
    splits: &[Split],
    records: &[PhotoRecord],
    base: Option<&FisheyeCamera>,
    marker: &Value,
    keep: impl Fn(&Path) -> bool,
) -> Result<()> {
    let t0 = Instant::now();
    let loaded = photos::load(records)?;
    eprintln!(
        "fisheye set: {} source photographs decoded in {:.1} s ({} train, {} validation, {} test)",
        loaded.len(),
        t0.elapsed().as_secs_f64(),
        records.iter().filter(|r| r.split == Split::Train).count(),
        records.iter().filter(|r| r.split == Split::Validation).count(),
        records.iter().filter(|r| r.split == Split::Test).count(),
    );
    let fill = |tmp: &Path| -> Result<()> {
        for &split in splits {
            let t = Instant::now();
            let sc = cfg.split(split);
            let paths = SplitPaths::at(tmp, split, sc.bayer);
            std::fs::create_dir_all(&paths.images)
                .with_context(|| format!("creating {}", paths.images.display()))?;
            let mine: Vec<&photos::Photo> =
                loaded.iter().filter(|p| p.record.split == split.photographs()).collect();
            let procedural = procedural_textures(cfg, split);
            let textures: Vec<Texture> = mine
                .par_iter()
                .map(|p| Texture::new(&p.image))
                .chain(procedural.par_iter().map(|(_, img)| Texture::new(img)))
                .collect();
            let pool = TexturePool { photos: mine.len(), procedural: procedural.len() };
            let (camera, lens) = camera_at(base, sc.side)?;
            let grid = RayGrid::new(&camera, lens);
            let format = if sc.bayer { PixelFormat::BayerRggb } else { PixelFormat::Grey };
            let entries: Vec<Result<Value>> = (0..sc.count)
                .into_par_iter()
                .map(|i| {
                    let seed = scene_seed(cfg.seed, split, i);
                    let params = SceneParams::random(seed, &pool, &textures);
                    let img = scene::render(&params, &textures, &grid, format);
                    let name = if sc.bayer {
                        format!("{}.png", T0_US + i as u64 * DT_US)
                    } else {
                        format!("{i:05}.png")
                    };
                    write_png_plain(&paths.images.join(&name), &img)?;
                    let used: Vec<usize> =
                        params.textures_used().into_iter().filter(|&t| t < pool.photos).collect();
                    Ok(json!({"file": name, "scene_seed": seed, "scene": params.scene.kind, "photos": used}))
                })
                .collect();
            let images = entries.into_iter().collect::<Result<Vec<_>>>()?;
            let mut extra = serde_json::Map::new();
            extra.insert(
                "source".into(),
                format!("rendering camera of the fisheye set's {} split", split.as_str()).into(),
            );
            fisheye_camera::io::write_camera_json(&paths.camera, &camera, &extra)?;
            if let Some(models) = &paths.models {
                let pinhole = pinhole_for(&camera, base.is_none(), sc.side)?;
                fisheye_camera::io::robotcar::write_models(
                    models,
                    robotcar_set::CAMERA_NAME,
                    &camera,
                    &pinhole,
                )?;
            }
            let manifest = json!({
                "name": format!("fisheye-set/{}", split.as_str()),
                "split": split,
                "builder_version": BUILDER_VERSION,
                "seed": cfg.seed,
                "count": sc.count,
                "size": camera.size(),
                "format": format,
                "layout": if sc.bayer { "robotcar" } else { "images" },
                "camera_source": match &cfg.camera {
                    Some(p) => p.display().to_string(),
                    None => "the RobotCar-layout sample camera (datasets::samples::robotcar_set)".into(),
                },
                "camera": fisheye_camera::io::camera_to_json(&camera, &Default::default())?,
                "photos": mine.iter().map(|p| &p.record).collect::<Vec<_>>(),
                "procedural_textures": procedural.iter().map(|(v, _)| v).collect::<Vec<_>>(),
                "images": images,
            });
            let mut text = serde_json::to_string_pretty(&manifest)?;
            text.push('\n');
            atomic_file::write_bytes(&paths.manifest, text.as_bytes())?;
            eprintln!(
                "fisheye set: {} {} pictures at {}×{} in {:.1} s ({} photographs, {} procedural textures)",
                sc.count,
                split.as_str(),
                camera.size()[0],
                camera.size()[1],
                t.elapsed().as_secs_f64(),
                mine.len(),
                procedural.len()
            );
        }
        let mut text = serde_json::to_string_pretty(marker)?;
        text.push('\n');
        atomic_file::write_bytes(&tmp.join(MARKER), text.as_bytes())
    };
    atomic_file::replace_dir_unless(root, MARKER, fill, keep)
        .with_context(|| format!("building the fisheye set in {}", root.display()))
}

/// Encode a grey PNG into a file of a folder that is still being built (the folder as a whole is
/// swapped in atomically, so the file itself need not be).
fn write_png_plain(path: &Path, img: &image::GrayImage) -> Result<()> {
    let bytes = atomic_file::png_bytes(img).with_context(|| format!("encoding {}", path.display()))?;
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_seeds_differ_between_splits_and_set_seeds() {
        let all = [Split::Train, Split::Validation, Split::Test, Split::Sealed];
        let mut s: Vec<u64> = all.iter().map(|&sp| scene_seed(0, sp, 0)).collect();
        s.sort_unstable();
        s.dedup();
        assert_eq!(s.len(), 4, "two splits share a stream");
        let mut streams: Vec<u64> = all.iter().map(|s| s.stream()).collect();
        streams.dedup();
        assert_eq!(streams.len(), 4);
        assert_eq!(scene_seed(0, Split::Train, 3), scene_seed(0, Split::Train, 3));
        assert_ne!(scene_seed(0, Split::Train, 3), scene_seed(1, Split::Train, 3));
        assert_eq!(Split::Sealed.photographs(), Split::Test);
        assert_eq!(Split::Validation.photographs(), Split::Validation);
    }

    #[test]
    fn the_sealed_split_lives_beside_the_set_and_not_in_its_marker() {
        assert_eq!(sealed_root(Path::new("/c/fisheye-set")), Path::new("/c/fisheye-set-sealed"));
        let cfg = FisheyeSetConfig::default();
        let paths = FisheyeSetPaths::at(Path::new("/c/fisheye-set"), &cfg);
        assert_eq!(paths.sealed.images, Path::new("/c/fisheye-set-sealed/sealed/mono_left"));
        assert_eq!(
            paths.split(Split::Sealed).models.as_deref(),
            Some(Path::new("/c/fisheye-set-sealed/sealed/models"))
        );
        // The set's marker is what it was before the sealed split existed: the same configuration
        // keys, whatever the sealed split's configuration.
        let camera = json!({});
        let mut other = cfg.clone();
        other.sealed.count = 7;
        let m = marker_value(&cfg, &[], &camera);
        assert_eq!(m, marker_value(&other, &[], &camera));
        let keys: Vec<&String> = m["config"].as_object().unwrap().keys().collect();
        assert_eq!(
            keys,
            [
                "camera",
                "photos",
                "procedural_textures",
                "seed",
                "test",
                "test_fraction",
                "train",
                "validation",
                "validation_fraction"
            ]
        );
        // The sealed marker holds the sealed split's configuration and none of the set's splits.
        let s = sealed_marker_value(&other, &[], &camera);
        assert_eq!(s["config"]["sealed"]["count"], 7);
        assert!(s["config"].get("train").is_none() && s["config"].get("test").is_none());
        assert_ne!(s, sealed_marker_value(&cfg, &[], &camera));
    }

    #[test]
    fn bad_configs_are_refused_with_the_reason() {
        let mut c = FisheyeSetConfig::tiny(0);
        c.test.count = 0;
        assert!(c.validate(false).unwrap_err().to_string().contains("test split"));
        let mut c = FisheyeSetConfig::tiny(0);
        c.validation_fraction = 0.9;
        assert!(c.validate(false).unwrap_err().to_string().contains("fractions"));
        let mut c = FisheyeSetConfig::tiny(0);
        c.sealed.count = 0;
        assert!(c.validate(false).is_ok(), "the set does not need its sealed split");
        assert!(c.validate(true).unwrap_err().to_string().contains("sealed split"));
    }
}
