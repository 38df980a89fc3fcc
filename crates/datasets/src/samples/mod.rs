//! Embedded sample data: small data sets in the *real* layouts (HPatches, RobotCar), generated from
//! a seed and source pictures — the fisheye set's test-split photographs ([`sources`]) — so that
//! every benchmark runs without a download.
//!
//! ```text
//! <root>/fsp-samples.json                    marker: builder version, seed, sources (and each
//!                                            photograph's SHA-256), every builder setting
//! <root>/hpatches-sources.json              the picture each sequence shows (photograph, SHA-256)
//! <root>/hpatches-sequences-release/i_sample_<k>, v_sample_<k>
//! <root>/robotcar/mono_left/*.png, robotcar/models/, robotcar/camera.json
//! ```
//!
//! A set is built once: [`ensure`] reuses `<root>` when its marker matches the requested build and
//! otherwise rebuilds it completely into a temporary folder that replaces `<root>` at the end.

pub mod hpatches_set;
pub mod render;
pub mod robotcar_set;
pub mod scene;
pub mod sources;

pub use hpatches_set::HPatchesSampleConfig;
pub use robotcar_set::RobotCarSampleConfig;
pub use sources::Sources;

use anyhow::{Context, Result};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Bumped whenever the builders' output changes, so caches built by older code are rebuilt.
pub const BUILDER_VERSION: u32 = 2;
/// The marker file at the root of a sample set.
pub const MARKER: &str = "fsp-samples.json";
/// Beside it: which picture each HPatches-layout sequence shows (a photograph with its source,
/// file, SHA-256 and licence, or a procedural scene's number).
pub const HPATCHES_SOURCES: &str = "hpatches-sources.json";

/// Everything that determines a sample set.
#[derive(Clone, Debug)]
pub struct SampleConfig {
    pub seed: u64,
    pub sources: Sources,
    pub hpatches: HPatchesSampleConfig,
    pub robotcar: RobotCarSampleConfig,
}

impl SampleConfig {
    /// The default set (6 + 6 HPatches sequences at 640×480, 16 RobotCar frames at 1024²) for `seed`,
    /// from the test-split photographs.
    pub fn new(seed: u64) -> Self {
        SampleConfig {
            seed,
            sources: Sources::Auto,
            hpatches: Default::default(),
            robotcar: Default::default(),
        }
    }

    /// A tiny set from procedural pictures (for tests: fast, no Python).
    pub fn tiny(seed: u64) -> Self {
        SampleConfig {
            seed,
            sources: Sources::Procedural,
            hpatches: HPatchesSampleConfig {
                illumination: 2,
                viewpoint: 2,
                size: [80, 60],
                ..Default::default()
            },
            robotcar: RobotCarSampleConfig { frames: 4, side: 128 },
        }
    }
}

/// Paths into a built sample set.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SamplePaths {
    pub root: PathBuf,
    /// For `bench-hpatches --hpatches`.
    pub hpatches: PathBuf,
    /// For `eval-robotcar --robotcar` (raw Bayer PNGs).
    pub robotcar_images: PathBuf,
    /// For `eval-robotcar --models` (SDK `models/` folder).
    pub robotcar_models: PathBuf,
    /// Camera name inside the models folder (`mono_left`).
    pub robotcar_camera: &'static str,
    /// The rendering camera as our camera file.
    pub camera: PathBuf,
}

impl SamplePaths {
    pub fn at(root: &Path) -> Self {
        let rc = root.join("robotcar");
        SamplePaths {
            root: root.to_path_buf(),
            hpatches: root.join("hpatches-sequences-release"),
            robotcar_images: rc.join(robotcar_set::CAMERA_NAME),
            robotcar_models: rc.join("models"),
            robotcar_camera: robotcar_set::CAMERA_NAME,
            camera: rc.join("camera.json"),
        }
    }
}

/// The default root: `<cache>/samples` ([`crate::env::cache_dir`]: the same cache for the binary
/// and `cargo xtask`).
pub fn default_root() -> PathBuf {
    crate::env::cache_dir().join("samples")
}

/// The marker of `cfg` built from `sources`: every setting of the builders and the photographs by
/// their SHA-256, so that a change of either rebuilds the set.
fn marker_value(cfg: &SampleConfig, sources: &sources::PictureSources) -> Value {
    json!({
        "builder_version": BUILDER_VERSION,
        "seed": cfg.seed,
        "sources": sources.kind,
        "photographs": sources.photos.iter().map(|r| &r.sha256).collect::<Vec<_>>(),
        "hpatches": cfg.hpatches,
        "robotcar": { "frames": cfg.robotcar.frames, "side": cfg.robotcar.side },
    })
}

fn resolve(cfg: &SampleConfig) -> Result<sources::PictureSources> {
    sources::PictureSources::resolve(&cfg.sources, cfg.seed, cfg.hpatches.min_photo_side())
}

/// Whether a sample set was (re)built or an existing one reused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Built,
    Reused,
}

/// Make sure `root` holds the sample set of `cfg`: reuse it when its marker matches, else build it
/// (all or nothing). Returns its paths and what happened.
pub fn ensure(root: &Path, cfg: &SampleConfig) -> Result<(SamplePaths, Outcome)> {
    let pictures = resolve(cfg)?;
    let want = marker_value(cfg, &pictures);
    let have =
        std::fs::read_to_string(root.join(MARKER)).ok().and_then(|t| serde_json::from_str::<Value>(&t).ok());
    if have.as_ref() == Some(&want) {
        return Ok((SamplePaths::at(root), Outcome::Reused));
    }
    // Another process building the same set at the same time: whichever finishes second keeps the
    // first one's folder, so nobody's files change under a running reader.
    let same = |dest: &Path| read_marker(dest).as_ref() == Some(&want);
    build_with(root, cfg, &pictures, &want, same)?;
    Ok((SamplePaths::at(root), Outcome::Built))
}

/// Build the sample set of `cfg` into `root` even if a matching one is there (all or nothing: a
/// previous set stays until the new one is complete). `root` must be absent, empty or a sample set.
pub fn build(root: &Path, cfg: &SampleConfig) -> Result<SamplePaths> {
    let pictures = resolve(cfg)?;
    build_with(root, cfg, &pictures, &marker_value(cfg, &pictures), |_| false)?;
    Ok(SamplePaths::at(root))
}

fn read_marker(root: &Path) -> Option<Value> {
    let text = std::fs::read_to_string(root.join(MARKER)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Build into `root` (all or nothing), saying first what the photograph search noted; the
/// photographs are decoded only here.
fn build_with(
    root: &Path,
    cfg: &SampleConfig,
    sources: &sources::PictureSources,
    marker: &Value,
    keep: impl Fn(&Path) -> bool,
) -> Result<()> {
    for n in &sources.notes {
        eprintln!("sample data: {n}");
    }
    let pictures = &sources.load()?;
    let fill = |tmp: &Path| {
        let paths = SamplePaths::at(tmp);
        std::fs::create_dir_all(&paths.hpatches)?;
        let shown = hpatches_set::build(&paths.hpatches, &cfg.hpatches, pictures, cfg.seed)
            .context("building the HPatches-layout samples")?;
        let list: Vec<Value> = shown
            .iter()
            .map(|s| match sources.photos.get(s.picture) {
                Some(r) if !sources.photos.is_empty() => json!({
                    "sequence": s.sequence,
                    "photograph": {"source": r.source, "file": r.file, "sha256": r.sha256, "licence": r.licence},
                }),
                _ => json!({"sequence": s.sequence, "procedural_scene": s.picture}),
            })
            .collect();
        let mut text = serde_json::to_string_pretty(&list)?;
        text.push('\n');
        atomic_file::write_bytes(&tmp.join(HPATCHES_SOURCES), text.as_bytes())?;
        robotcar_set::build(&tmp.join("robotcar"), &cfg.robotcar, pictures, cfg.seed)
            .context("building the RobotCar-layout samples")?;
        let mut text = serde_json::to_string_pretty(marker)?;
        text.push('\n');
        atomic_file::write_bytes(&tmp.join(MARKER), text.as_bytes())
    };
    atomic_file::replace_dir_unless(root, MARKER, fill, keep)
        .with_context(|| format!("building sample data in {}", root.display()))
}

/// The source pictures a sample set was built from (`"test-split photographs"`,
/// `"test-split photographs in <folder>"` or `"procedural"`), read from the marker of the set
/// containing `path`; `None` when `path` is not inside a sample set.
pub fn sample_sources(path: &Path) -> Option<String> {
    read_marker(&sample_root(path)?)?.get("sources")?.as_str().map(str::to_string)
}

/// The number of distinct photographs the HPatches-layout sequences of the sample set at `root` show
/// ([`HPATCHES_SOURCES`]); 0 for procedural scenes.
fn photographs_shown(root: &Path) -> Option<usize> {
    let list: Value =
        serde_json::from_str(&std::fs::read_to_string(root.join(HPATCHES_SOURCES)).ok()?).ok()?;
    let mut hashes: Vec<&str> =
        list.as_array()?.iter().filter_map(|s| s["photograph"]["sha256"].as_str()).collect();
    hashes.sort_unstable();
    hashes.dedup();
    Some(hashes.len())
}

/// The photograph each HPatches-layout sequence of the sample set containing `path` shows, by
/// sequence name: the first 12 hex digits of its SHA-256, as the fisheye set names its pictures'
/// photographs ([`crate::fisheye_set::picture_photos`]) — what a bootstrap over source photographs
/// resamples, since several sequences may show one photograph. `None` outside a sample set;
/// sequences of procedural scenes are absent.
pub fn hpatches_sequence_photos(path: &Path) -> Option<std::collections::BTreeMap<String, String>> {
    let root = sample_root(path)?;
    let list: Value =
        serde_json::from_str(&std::fs::read_to_string(root.join(HPATCHES_SOURCES)).ok()?).ok()?;
    Some(
        list.as_array()?
            .iter()
            .filter_map(|s| {
                let sha = s["photograph"]["sha256"].as_str()?;
                Some((s["sequence"].as_str()?.to_string(), sha.chars().take(12).collect()))
            })
            .collect(),
    )
}

/// The HPatches-layout sample containing `path` named for what it is: "HPatches-layout sample from
/// N test-split photographs" (the photographs its sequences show; or "… from procedural scenes");
/// `None` outside a sample set.
pub fn hpatches_sample_name(path: &Path) -> Option<String> {
    let root = sample_root(path)?;
    let marker = read_marker(&root)?;
    let kind = marker.get("sources")?.as_str()?;
    let n = photographs_shown(&root)?;
    Some(if n == 0 {
        "HPatches-layout sample from procedural scenes".to_string()
    } else {
        let plural = if n == 1 { "photograph" } else { "photographs" };
        let kind = kind.strip_prefix("test-split photographs").unwrap_or("");
        format!("HPatches-layout sample from {n} test-split {plural}{kind}")
    })
}

/// How the HPatches-layout sample containing `path` was made, in words for a report (from its
/// marker): its pictures, the photometric changes of `i_*` and the growing views of `v_*`; `None`
/// outside a sample set.
pub fn hpatches_sample_description(path: &Path) -> Option<String> {
    let root = sample_root(path)?;
    let marker = read_marker(&root)?;
    let n = photographs_shown(&root)?;
    let pictures = if n == 0 {
        "procedural scenes (no test-split photograph was available)".to_string()
    } else {
        format!(
            "{n} test-split photographs of the fisheye set (a photograph's split is a salted hash of its \
             contents, so none of them is a training or validation photograph; `{HPATCHES_SOURCES}` \
             beside the sequences names the one each shows)"
        )
    };
    let (c, l) = (&marker["hpatches"]["change"], &marker["hpatches"]["light"]);
    let num = |v: &Value| v.as_f64().map_or("?".to_string(), |x| format!("{x}"));
    Some(format!(
        "{pictures}; every change grows with the image index — `i_*` sequences under photometric \
         changes, by image 6 a gamma of up to {} (or its inverse), a gain of up to {} (or its inverse), \
         shading of up to {} and sensor noise of σ = {} grey levels; `v_*` sequences seen through views \
         with, by image 6, up to ±{}° of rotation, a zoom of {}–{} and a perspective tilt of {}°, every \
         image filled",
        num(&l["gamma"]),
        num(&l["gain"]),
        num(&l["shading"]),
        num(&l["noise"]),
        num(&c["rotation_deg"]),
        num(&c["zoom"][0]),
        num(&c["zoom"][1]),
        num(&c["tilt_deg"])
    ))
}

/// The root of the sample set containing `path` (the nearest ancestor holding the marker).
pub fn sample_root(path: &Path) -> Option<PathBuf> {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    abs.ancestors().find(|p| p.join(MARKER).is_file()).map(Path::to_path_buf)
}

/// Whether `path` lies inside a sample set or a generated fisheye set (it or one of its ancestors
/// holds the marker): reports use this to say that they ran on sample data.
pub fn is_sample_data(path: &Path) -> bool {
    sample_root(path).is_some() || crate::fisheye_set::set_root(path).is_some()
}
