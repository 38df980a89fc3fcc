//! The data-preparation jobs: a synthetic-shapes dataset (`shapes`), the embedded HPatches- and
//! RobotCar-layout sample sets (`make-samples`) and the fisheye training set or its sealed test
//! split (`make-fisheye-set`), each from plain options.

use anyhow::{bail, Context, Result};
use datasets::fisheye_set::{self, photos::PhotoConfig, FisheyeSetConfig, Split, SplitPaths};
use datasets::samples::{self, SampleConfig, Sources};
use std::path::PathBuf;
use synthetic_shapes::export::write_dataset;
use synthetic_shapes::{GeneratorConfig, HomographicConfig, PhotometricConfig, ShapeKind};

/// A split's name, path, picture count and manifest hash.
pub use datasets::fisheye_set::DataSummary;
/// Whether a data set was built, or one built by this version with the same configuration was
/// already there.
pub use datasets::samples::Outcome;
/// The paths of the sample sets (the flags of `bench-hpatches` and `eval-robotcar` that read them).
pub use datasets::samples::SamplePaths;

/// A synthetic-shapes dataset to write: PNGs, one npz of keypoints per image, a preview grid and
/// an index (`dataset.json`).
#[derive(Clone, Debug)]
pub struct ShapesJob {
    /// Number of images (at least 1).
    pub count: u64,
    /// Image size `[width, height]` in pixels; `None`: the configuration's.
    pub size: Option<[u32; 2]>,
    /// Image i of a seed is always the same image, whatever `count`.
    pub seed: u64,
    /// Output folder (`images/NNNNNN.png`, `points/NNNNNN.npz`, `preview.png`, `dataset.json`).
    pub out: PathBuf,
    /// Shape type names (`ShapeKind::name`); `None`: the configuration's.
    pub types: Option<Vec<String>>,
    /// Photometric and homographic augmentation with the reference parameters.
    pub augment: bool,
    /// Generator configuration (JSON; missing fields take their defaults), overridden by `size`,
    /// `types` and `augment`.
    pub config: Option<PathBuf>,
    /// Number of images in the preview grid.
    pub preview: usize,
}

/// What [`write_shapes`] wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShapesWritten {
    pub count: u64,
    /// Image size `[width, height]` in pixels.
    pub size: [usize; 2],
    /// Ground-truth keypoints over all images.
    pub keypoints: usize,
}

fn parse_types(names: &[String]) -> Result<Vec<ShapeKind>> {
    names
        .iter()
        .map(|n| {
            ShapeKind::from_name(n.trim()).with_context(|| {
                let all: Vec<&str> = ShapeKind::ALL.iter().map(|k| k.name()).collect();
                format!("--types: unknown shape type '{n}' (known: {})", all.join(", "))
            })
        })
        .collect()
}

/// Write the synthetic-shapes dataset of `job`.
pub fn write_shapes(job: &ShapesJob) -> Result<ShapesWritten> {
    let mut cfg = match &job.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            serde_json::from_str::<GeneratorConfig>(&text)
                .with_context(|| format!("parsing {}", p.display()))?
        }
        None => GeneratorConfig::default(),
    };
    if let Some([w, h]) = job.size {
        (cfg.width, cfg.height) = (w as usize, h as usize);
    }
    if let Some(t) = &job.types {
        cfg.types = parse_types(t)?;
    }
    if job.augment {
        cfg.photometric = PhotometricConfig::default();
        cfg.homographic = HomographicConfig::default();
    }
    if job.count == 0 {
        bail!("--count must be at least 1");
    }
    let index = write_dataset(&cfg, job.seed, job.count, &job.out, job.preview)?;
    Ok(ShapesWritten {
        count: index.count,
        size: [cfg.width, cfg.height],
        keypoints: index.images.iter().map(|e| e.keypoints).sum(),
    })
}

/// The sample sets to build or reuse.
#[derive(Clone, Debug, Default)]
pub struct SamplesJob {
    /// Output folder; `None`: `$FSP_CACHE_DIR/samples`, where the benchmarks look. It must be
    /// absent, empty or an earlier sample set, replaced only once the new set is complete.
    pub out: Option<PathBuf>,
    /// Seed of the photometric changes, homographies, camera path and exposure changes.
    pub seed: u64,
    /// Procedural scenes even when test-split photographs of the fisheye set exist.
    pub procedural: bool,
    /// The source photographs' folder instead (its test-split files only).
    pub photos: Option<PathBuf>,
    /// Rebuild even when a set built by this version with this seed is already there.
    pub force: bool,
    /// The tiny set for smoke tests (procedural pictures).
    pub tiny: bool,
}

/// What [`make_samples`] left in place.
#[derive(Clone, Debug)]
pub struct SampleSets {
    pub paths: SamplePaths,
    pub outcome: Outcome,
    /// The pictures the sets were made from, in words (`unknown` when not recorded).
    pub sources: String,
    /// The name of the HPatches-layout set (empty when not recorded).
    pub hpatches_name: String,
}

/// Build (or reuse) the sample sets of `job`.
pub fn make_samples(job: &SamplesJob) -> Result<SampleSets> {
    let root = job.out.clone().unwrap_or_else(samples::default_root);
    let mut cfg = if job.tiny { SampleConfig::tiny(job.seed) } else { SampleConfig::new(job.seed) };
    cfg.sources = match (job.procedural || job.tiny, &job.photos) {
        (true, _) => Sources::Procedural,
        (false, Some(dir)) => Sources::PhotoDir(dir.clone()),
        (false, None) => Sources::Auto,
    };
    let (paths, outcome) = if job.force {
        (samples::build(&root, &cfg)?, Outcome::Built)
    } else {
        samples::ensure(&root, &cfg)?
    };
    let sources = samples::sample_sources(&paths.root).unwrap_or_else(|| "unknown".into());
    let hpatches_name = samples::hpatches_sample_name(&paths.hpatches).unwrap_or_default();
    Ok(SampleSets { paths, outcome, sources, hpatches_name })
}

/// The fisheye set (train / validation / test), or its sealed test split, to build or reuse.
#[derive(Clone, Debug)]
pub struct FisheyeSetJob {
    /// Output folder; `None`: `$FSP_CACHE_DIR/fisheye-set`. It must be absent, empty or an earlier
    /// fisheye set, replaced only once the new one is complete.
    pub out: Option<PathBuf>,
    /// Training pictures.
    pub count: usize,
    /// Validation pictures.
    pub validation: usize,
    /// Test pictures of the development split.
    pub test: usize,
    /// Build only the sealed test split, into `OUT-sealed` beside the set; the set's own folder is
    /// not read or written.
    pub sealed: bool,
    /// Pictures of the sealed test split.
    pub sealed_count: usize,
    /// Side in pixels of the training and validation pictures.
    pub side: u32,
    /// Side in pixels of the test pictures (the sealed split's too).
    pub test_side: u32,
    /// The training and validation pictures as raw RGGB Bayer PNGs in RobotCar's layout too.
    pub bayer: bool,
    /// The rendering camera file; `None`: the RobotCar-layout sample camera.
    pub camera: Option<PathBuf>,
    /// Seed of the scenes, poses, exposures and procedural textures.
    pub seed: u64,
    /// Procedural textures only (no photographs).
    pub procedural: bool,
    /// Every photograph of this folder as well.
    pub photos: Option<PathBuf>,
    /// Install missing wallpaper packages (when allowed).
    pub install: bool,
    /// Rebuild even when a matching set is already there.
    pub force: bool,
}

/// What [`make_fisheye_set`] left in place.
#[derive(Clone, Debug)]
pub struct FisheyeSetBuilt {
    pub outcome: Outcome,
    /// The folder built: the set's, or the sealed split's.
    pub root: PathBuf,
    /// Each split built (train, validation, test; or the sealed split alone) with its summary.
    pub splits: Vec<(SplitPaths, DataSummary)>,
}

/// Build (or reuse) the fisheye set of `job`, or its sealed test split.
pub fn make_fisheye_set(job: &FisheyeSetJob) -> Result<FisheyeSetBuilt> {
    let mut cfg =
        FisheyeSetConfig { seed: job.seed, camera: job.camera.clone(), ..FisheyeSetConfig::default() };
    cfg.train.count = job.count;
    cfg.validation.count = job.validation;
    cfg.test.count = job.test;
    cfg.sealed.count = job.sealed_count;
    (cfg.train.side, cfg.validation.side, cfg.test.side) = (job.side, job.side, job.test_side);
    cfg.sealed.side = job.test_side;
    (cfg.train.bayer, cfg.validation.bayer) = (job.bayer, job.bayer);
    cfg.photos = if job.procedural {
        PhotoConfig::none()
    } else {
        PhotoConfig { folder: job.photos.clone(), ..cfg.photos }
    };
    cfg.photos.install &= job.install;
    let root = job.out.clone().unwrap_or_else(fisheye_set::default_root);
    if job.sealed {
        let (p, outcome) = if job.force {
            (fisheye_set::build_sealed(&root, &cfg)?, Outcome::Built)
        } else {
            fisheye_set::ensure_sealed(&root, &cfg)?
        };
        let summary = p.summary()?;
        return Ok(FisheyeSetBuilt {
            outcome,
            root: fisheye_set::sealed_root(&root),
            splits: vec![(p, summary)],
        });
    }
    let (paths, outcome) = if job.force {
        (fisheye_set::build(&root, &cfg)?, Outcome::Built)
    } else {
        fisheye_set::ensure(&root, &cfg)?
    };
    let splits = Split::ALL
        .into_iter()
        .map(|s| {
            let p = paths.split(s).clone();
            let summary = p.summary()?;
            Ok((p, summary))
        })
        .collect::<Result<_>>()?;
    Ok(FisheyeSetBuilt { outcome, root: paths.root, splits })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn types_parse_and_reject_unknown_names() {
        let t = parse_types(&["cube".into(), " star".into()]).unwrap();
        assert_eq!(t, vec![ShapeKind::Cube, ShapeKind::Star]);
        let e = parse_types(&["cubes".into()]).unwrap_err().to_string();
        assert!(e.contains("cubes") && e.contains("checkerboard"));
    }

    #[test]
    fn shapes_are_written_and_count_their_keypoints() {
        let dir = tempfile::tempdir().unwrap();
        let job = ShapesJob {
            count: 2,
            size: Some([64, 48]),
            seed: 3,
            out: dir.path().join("s"),
            types: Some(vec!["checkerboard".into()]),
            augment: false,
            config: None,
            preview: 2,
        };
        let w = write_shapes(&job).unwrap();
        assert_eq!((w.count, w.size), (2, [64, 48]));
        let index: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("s/dataset.json")).unwrap())
                .unwrap();
        let sum: u64 =
            index["images"].as_array().unwrap().iter().map(|e| e["keypoints"].as_u64().unwrap()).sum();
        assert_eq!(w.keypoints as u64, sum);
        let e = write_shapes(&ShapesJob { count: 0, ..job }).unwrap_err().to_string();
        assert!(e.contains("at least 1"), "{e}");
    }
}
