//! Embedded sample data: small data sets in the *real* layouts (HPatches, RobotCar), generated from
//! a seed and source pictures, so that every benchmark runs without a download.
//!
//! ```text
//! <root>/fsp-samples.json                    marker: builder version, seed, sources, sizes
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
pub const BUILDER_VERSION: u32 = 1;
/// The marker file at the root of a sample set.
pub const MARKER: &str = "fsp-samples.json";

/// Everything that determines a sample set.
#[derive(Clone, Debug)]
pub struct SampleConfig {
    pub seed: u64,
    pub sources: Sources,
    pub hpatches: HPatchesSampleConfig,
    pub robotcar: RobotCarSampleConfig,
}

impl SampleConfig {
    /// The default set (4 + 4 HPatches sequences at 640×480, 16 RobotCar frames at 1024²) for `seed`.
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
            hpatches: HPatchesSampleConfig { illumination: 2, viewpoint: 2, size: [80, 60] },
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

fn marker_value(cfg: &SampleConfig, source_kind: &str) -> Value {
    json!({
        "builder_version": BUILDER_VERSION,
        "seed": cfg.seed,
        "sources": source_kind,
        "hpatches": {
            "illumination": cfg.hpatches.illumination,
            "viewpoint": cfg.hpatches.viewpoint,
            "size": cfg.hpatches.size,
        },
        "robotcar": { "frames": cfg.robotcar.frames, "side": cfg.robotcar.side },
    })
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
    let pictures = sources::Pictures::resolve(&cfg.sources, cfg.seed)?;
    let want = marker_value(cfg, &pictures.kind);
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
    let pictures = sources::Pictures::resolve(&cfg.sources, cfg.seed)?;
    build_with(root, cfg, &pictures, &marker_value(cfg, &pictures.kind), |_| false)?;
    Ok(SamplePaths::at(root))
}

fn read_marker(root: &Path) -> Option<Value> {
    let text = std::fs::read_to_string(root.join(MARKER)).ok()?;
    serde_json::from_str(&text).ok()
}

fn build_with(
    root: &Path,
    cfg: &SampleConfig,
    pictures: &sources::Pictures,
    marker: &Value,
    keep: impl Fn(&Path) -> bool,
) -> Result<()> {
    let fill = |tmp: &Path| {
        let paths = SamplePaths::at(tmp);
        std::fs::create_dir_all(&paths.hpatches)?;
        hpatches_set::build(&paths.hpatches, &cfg.hpatches, pictures, cfg.seed)
            .context("building the HPatches-layout samples")?;
        robotcar_set::build(&tmp.join("robotcar"), &cfg.robotcar, pictures, cfg.seed)
            .context("building the RobotCar-layout samples")?;
        let mut text = serde_json::to_string_pretty(marker)?;
        text.push('\n');
        atomic_file::write_bytes(&tmp.join(MARKER), text.as_bytes())
    };
    crate::atomic_dir::replace_dir_unless(root, MARKER, fill, keep)
        .with_context(|| format!("building sample data in {}", root.display()))
}

/// The source pictures a sample set was built from (`"skimage"` or `"procedural"`), read from the
/// marker of the set containing `path`; `None` when `path` is not inside a sample set.
pub fn sample_sources(path: &Path) -> Option<String> {
    read_marker(&sample_root(path)?)?.get("sources")?.as_str().map(str::to_string)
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
