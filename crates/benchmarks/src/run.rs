//! A whole benchmark run from one configuration: one field per flag of `fsp bench-hpatches` and
//! `fsp eval-robotcar`, with the same defaults — what the CLI makes of its flags and what the
//! Python package's `bench_hpatches(**config)` and `eval_robotcar(**config)` take.
//!
//! [`run_hpatches`] and [`run_robotcar`] open the data, parse the methods, check the comparisons
//! before anything is evaluated, evaluate, add the comparisons, log an evaluation of the sealed
//! split, and write the report folder `out`; they return the report (its `report.json` content is
//! [`BenchReport::report`]).

use crate::sealed::SealedGate;
use crate::{
    BenchReport, Execution, FisheyeSource, HpatchesData, HpatchesProtocol, MaskSource, MethodOptions,
    Methods, Progress, ResizeMode, RobotcarData, RobotcarInputs, RobotcarProtocol, SquareFraming,
};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use superpoint_net::ComputeChoice;

/// The options both benchmarks take.
#[derive(Clone, Debug, PartialEq)]
pub struct RunCommon {
    /// `--methods`: classical names, shipped network names, `NAME=WEIGHTS`, `features=DIR`.
    pub methods: Vec<String>,
    /// Correct distance ε in pixels.
    pub eps: f64,
    /// Points within this many pixels of the image edge are dropped, for every method alike.
    pub border: u32,
    /// The report folder (report.json, report.md, pairs.csv, timing.json, figures).
    pub out: PathBuf,
    /// Device and precision of the network methods.
    pub compute: ComputeChoice,
    /// Sub-pixel keypoints for the methods that have a refinement.
    pub subpixel: bool,
    /// Worker threads (`None`: all cores).
    pub jobs: Option<usize>,
    /// Seed of every random choice.
    pub seed: u64,
    /// Match figures per method and subset (0: none).
    pub figures: usize,
    /// `--compare A:B`: A − B of every metric with its paired bootstrap interval.
    pub compare: Vec<(String, String)>,
    /// `--compare-seeds A1:B1,A2:B2,…`: seed studies (at least two pairs each).
    pub compare_seeds: Vec<Vec<(String, String)>>,
}

impl Default for RunCommon {
    /// The CLI's defaults; `out` is empty and must be set.
    fn default() -> Self {
        RunCommon {
            methods: crate::DEFAULT_METHODS.split(',').map(String::from).collect(),
            eps: crate::DEFAULT_EPS,
            border: crate::DEFAULT_BORDER,
            out: PathBuf::new(),
            compute: ComputeChoice::default(),
            subpixel: crate::DEFAULT_SUBPIXEL,
            jobs: None,
            seed: 0,
            figures: 2,
            compare: Vec::new(),
            compare_seeds: Vec::new(),
        }
    }
}

impl RunCommon {
    /// The methods parsed, every comparison's names among them (checked before anything runs), and
    /// the report folder given.
    pub fn methods(&self) -> Result<Methods> {
        if self.out.as_os_str().is_empty() {
            bail!("no report folder: give --out DIR");
        }
        let options = MethodOptions { compute: self.compute, subpixel: self.subpixel };
        let methods = Methods::parse(&self.methods, options)?;
        for (a, b) in self.compare.iter().chain(self.compare_seeds.iter().flatten()) {
            methods.check_comparison(a, b)?;
        }
        Ok(methods)
    }
}

/// `fsp bench-hpatches`.
#[derive(Clone, Debug, PartialEq)]
pub struct HpatchesRun {
    /// The HPatches root; `None`: the embedded HPatches-layout sample.
    pub hpatches: Option<PathBuf>,
    /// At most this many sequences of each subset.
    pub max_sequences: Option<usize>,
    /// `[W, H]` for repeatability.
    pub rep_size: [u32; 2],
    /// `[W, H]` for H_c.
    pub hc_size: [u32; 2],
    /// How images reach those sizes.
    pub resize: ResizeMode,
    pub common: RunCommon,
}

impl Default for HpatchesRun {
    fn default() -> Self {
        let p = HpatchesProtocol::default();
        HpatchesRun {
            hpatches: None,
            max_sequences: None,
            rep_size: p.rep_size,
            hc_size: p.hc_size,
            resize: p.resize,
            common: RunCommon::default(),
        }
    }
}

impl HpatchesRun {
    pub fn protocol(&self) -> HpatchesProtocol {
        let c = &self.common;
        HpatchesProtocol {
            rep_size: self.rep_size,
            hc_size: self.hc_size,
            resize: self.resize,
            eps: c.eps,
            border: c.border,
            seed: c.seed,
            figures: c.figures,
            ..Default::default()
        }
    }
}

/// What a run produced: the report (already written to `out`), and the sealed split's log when
/// the run was logged in it.
pub struct RunOutcome {
    pub report: BenchReport,
    pub sealed_log: Option<PathBuf>,
}

/// Run `bench-hpatches` as configured and write its report folder.
pub fn run_hpatches(run: &HpatchesRun, progress: &dyn Progress) -> Result<RunOutcome> {
    let c = &run.common;
    let methods = c.methods()?;
    let data = HpatchesData::open(run.hpatches.as_deref(), run.max_sequences, c.seed, progress)?;
    let report = crate::bench_hpatches(&run.protocol(), &methods, &data, &execution(c, progress))?;
    publish(report, c, None)
}

/// Which split of the fisheye set `eval-robotcar` evaluates when no folder is given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EvalSplit {
    /// The development split (the former test split).
    #[default]
    Development,
    /// The sealed test split: once per shipped model, every use logged.
    Sealed,
}

/// `fsp eval-robotcar`.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotcarRun {
    /// A folder of RobotCar raw Bayer PNGs (needs `models`; `camera` is the camera's name).
    pub robotcar: Option<PathBuf>,
    /// The RobotCar SDK `models/` folder.
    pub models: Option<PathBuf>,
    /// With `robotcar`: the camera name (default mono_left); with `images`: the camera file.
    pub camera: Option<String>,
    /// Any folder of fisheye images taken with the camera file `camera`.
    pub images: Option<PathBuf>,
    /// Without a folder: the split of the fisheye set (`None`: development).
    pub split: Option<EvalSplit>,
    /// The sealed split's log.
    pub sealed_log: PathBuf,
    /// Evaluate on the sealed split weights its log already holds, deliberately.
    pub sealed_reuse: bool,
    /// The command that started the run, as the sealed split's log records it.
    pub command: String,
    /// Base test images, sampled evenly.
    pub count: usize,
    /// Pairs of each subset per base image.
    pub pairs_per_image: usize,
    pub test_bank: Option<PathBuf>,
    pub train_bank: Option<PathBuf>,
    pub export_pairs: Option<PathBuf>,
    pub mask: Option<MaskSource>,
    /// How frames become squares (`--crop square`: centre crop; `--crop none`: padding).
    pub framing: SquareFraming,
    pub rep_side: u32,
    pub match_side: u32,
    pub common: RunCommon,
}

impl Default for RobotcarRun {
    fn default() -> Self {
        let p = RobotcarProtocol::default();
        RobotcarRun {
            robotcar: None,
            models: None,
            camera: None,
            images: None,
            split: None,
            sealed_log: crate::sealed::DEFAULT_LOG.into(),
            sealed_reuse: false,
            command: String::new(),
            count: p.count,
            pairs_per_image: p.pairs_per_image,
            test_bank: None,
            train_bank: None,
            export_pairs: None,
            mask: None,
            framing: SquareFraming::Crop,
            rep_side: p.rep_side,
            match_side: p.match_side,
            common: RunCommon::default(),
        }
    }
}

impl RobotcarRun {
    pub fn protocol(&self) -> RobotcarProtocol {
        let c = &self.common;
        RobotcarProtocol {
            count: self.count,
            pairs_per_image: self.pairs_per_image,
            rep_side: self.rep_side,
            match_side: self.match_side,
            eps: c.eps,
            border: c.border,
            seed: c.seed,
            figures: c.figures,
            ..Default::default()
        }
    }

    /// The data source and its options; a combination that names two sources is refused.
    pub fn inputs(&self) -> Result<RobotcarInputs> {
        if self.robotcar.is_some() && self.images.is_some() {
            bail!("--robotcar and --images name two folders: give one");
        }
        if self.split.is_some() && (self.robotcar.is_some() || self.images.is_some()) {
            bail!("--split picks a split of the fisheye set: give it without --robotcar or --images");
        }
        let source = match (&self.robotcar, &self.images) {
            (Some(dir), _) => FisheyeSource::Robotcar {
                images: dir.clone(),
                models: self.models.clone().context("--robotcar needs --models")?,
                camera: self.camera.clone().unwrap_or_else(|| "mono_left".into()),
            },
            (None, Some(dir)) => FisheyeSource::Images {
                images: dir.clone(),
                camera: self
                    .camera
                    .as_ref()
                    .map(PathBuf::from)
                    .context("--images needs --camera CAMERA_FILE")?,
            },
            (None, None) => match self.split {
                Some(EvalSplit::Sealed) => FisheyeSource::SealedSet,
                Some(EvalSplit::Development) | None => FisheyeSource::FisheyeSet,
            },
        };
        Ok(RobotcarInputs {
            source,
            test_bank: self.test_bank.clone(),
            train_bank: self.train_bank.clone(),
            export_pairs: self.export_pairs.clone(),
            mask: self.mask.clone(),
            framing: self.framing,
        })
    }
}

/// Run `eval-robotcar` as configured (an evaluation of the sealed split is checked against its
/// log first and logged), and write its report folder.
pub fn run_robotcar(run: &RobotcarRun, progress: &dyn Progress) -> Result<RunOutcome> {
    let c = &run.common;
    let methods = c.methods()?;
    let protocol = run.protocol();
    let data = RobotcarData::open(&run.inputs()?, &protocol)?;
    let gate = SealedGate::admit(&run.sealed_log, &methods, &data, &run.command, &c.out, run.sealed_reuse)?;
    let report = crate::eval_robotcar(&protocol, &methods, &data, &execution(c, progress))?;
    publish(report, c, gate)
}

fn execution<'a>(c: &RunCommon, progress: &'a dyn Progress) -> Execution<'a> {
    Execution { jobs: c.jobs, progress }
}

/// Add the comparisons of `common` to `report`, log an evaluation of the sealed split (`sealed`),
/// then write the report folder `common.out`.
pub fn publish(
    mut report: BenchReport,
    common: &RunCommon,
    sealed: Option<SealedGate>,
) -> Result<RunOutcome> {
    for (a, b) in &common.compare {
        report.add_comparison(a, b)?;
    }
    for study in &common.compare_seeds {
        report.add_seed_study(study)?;
    }
    let sealed_log = match sealed {
        Some(gate) => {
            let log = gate.log.path().to_path_buf();
            gate.record()?;
            Some(log)
        }
        None => None,
    };
    report.write(&common.out)?;
    Ok(RunOutcome { report, sealed_log })
}
