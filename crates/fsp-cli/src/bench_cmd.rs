//! `bench-hpatches` and `eval-robotcar`: the paper's Tables 1 and 2 (and Figure 4-style match figures)
//! for any list of methods, on a real dataset or on the embedded sample data.

use crate::draw::match_figure;
use crate::methods::{parse_methods, Method, METHODS_HELP};
use crate::report::{markdown_table, write_report, Column, PairRecord, Report, ResultRecord};
use anyhow::{bail, ensure, Context, Result};
use clap::Args;
use datasets::pairs::{make_pairs, plan, TestPair};
use datasets::robotcar::{even_sample, FisheyeFolder};
use datasets::samples::{self, SampleConfig};
use datasets::Subset;
use image::{GrayImage, RgbImage};
use indicatif::{ProgressBar, ProgressStyle};
use keypoints::Detections;
use metrics::{
    homography_accuracy, homography_accuracy_rate, matching_score, mean_matching_score, mean_repeatability,
    repeatability, rmse, RansacParams,
};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use superpoint_net::DeviceChoice;
use warp_lut::{Homography, ImageMapping, WarpBank, WarpSampling};

/// Options shared by both benchmarks.
#[derive(Args, Clone)]
pub struct CommonArgs {
    #[arg(long, value_delimiter = ',', default_value = "fast,harris,shi,sift,orb", help = METHODS_HELP)]
    pub methods: Vec<String>,
    /// Correct distance ε in pixels (repeatability and H_c: d ≤ ε; M_c: d < ε).
    #[arg(long, default_value_t = metrics::DEFAULT_EPS)]
    pub eps: f64,
    /// Report directory: report.json, report.md, pairs.csv and figures (written at the end, atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Device for network methods: auto (CUDA when available), cpu or cuda.
    #[arg(long, default_value = "auto")]
    pub device: DeviceChoice,
    /// Worker threads for the evaluation (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Seed of every random choice (sample data, test warps, gammas).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of pairs per method and subset drawn as match figures.
    #[arg(long, default_value_t = 2)]
    pub figures: usize,
}

/// One pair to evaluate, whatever the dataset.
struct EvalPair {
    name: String,
    subset: Subset,
    image_a: GrayImage,
    image_b: GrayImage,
    /// Keys of the images for imported features (`<key>.npz`).
    key_a: String,
    key_b: String,
    mapping: Box<dyn ImageMapping>,
}

/// What to measure on a set of pairs.
#[derive(Clone, Copy, PartialEq)]
enum Protocol {
    Repeatability,
    /// H_c with RANSAC (HPatches).
    Homography,
    /// M_c and RMSE (RobotCar).
    Matching,
}

/// Detection time vs. total time, summed over worker threads.
#[derive(Default)]
struct Clock {
    detect: Duration,
    total: Duration,
}

struct Outcome {
    results: Vec<ResultRecord>,
    per_pair: Vec<PairRecord>,
    figures: Vec<(String, RgbImage)>,
}

#[allow(clippy::too_many_arguments)]
fn evaluate(
    methods: &[Method],
    pairs: &[EvalPair],
    dataset: &str,
    protocol: Protocol,
    nms_values: &[u32],
    k: usize,
    common: &CommonArgs,
    clock: &Mutex<Clock>,
) -> Result<Outcome> {
    let mut out = Outcome { results: Vec::new(), per_pair: Vec::new(), figures: Vec::new() };
    let Some(first) = pairs.first() else { return Ok(out) };
    let size = [first.image_a.width(), first.image_a.height()];
    for method in methods {
        if protocol != Protocol::Repeatability && !method.has_descriptors() {
            continue;
        }
        for &nms in nms_values {
            let label = format!("{dataset} {} {} nms={nms}", method.name(), protocol_name(protocol));
            let bar = progress(pairs.len() as u64, &label);
            let per: Vec<Result<PairValues>> = pairs
                .par_iter()
                .map(|p| {
                    let t0 = Instant::now();
                    let det_a = method.detect(&p.image_a, &p.key_a, nms, k)?;
                    let det_b = method.detect(&p.image_b, &p.key_b, nms, k)?;
                    let t_det = t0.elapsed();
                    let v = measure(protocol, &det_a, &det_b, p, k, common.eps)
                        .with_context(|| format!("pair {} with method {}", p.name, method.name()))?;
                    let mut c = clock.lock().expect("clock lock");
                    c.detect += t_det;
                    c.total += t0.elapsed();
                    bar.inc(1);
                    Ok(v)
                })
                .collect();
            bar.finish_and_clear();
            let per: Vec<PairValues> = per.into_iter().collect::<Result<_>>()?;
            for subset in [Subset::Illumination, Subset::Viewpoint] {
                let idx: Vec<usize> = (0..pairs.len()).filter(|&i| pairs[i].subset == subset).collect();
                if idx.is_empty() {
                    continue;
                }
                aggregate(
                    &mut out,
                    method.name(),
                    dataset,
                    subset,
                    protocol,
                    nms,
                    k,
                    size,
                    &idx,
                    pairs,
                    &per,
                );
            }
        }
        if protocol != Protocol::Repeatability && common.figures > 0 {
            for subset in [Subset::Illumination, Subset::Viewpoint] {
                for p in pairs.iter().filter(|p| p.subset == subset).take(common.figures) {
                    let nms = *nms_values.last().expect("an NMS value");
                    let fig = figure(method, p, nms, k, common.eps)?;
                    let file = format!("matches_{}_{}.png", sanitize(method.name()), sanitize(&p.name));
                    out.figures.push((file, fig));
                }
            }
        }
    }
    Ok(out)
}

fn protocol_name(p: Protocol) -> &'static str {
    match p {
        Protocol::Repeatability => "repeatability",
        Protocol::Homography => "H_c",
        Protocol::Matching => "M_c",
    }
}

enum PairValues {
    Rep(metrics::RepeatabilityPair),
    Hom(metrics::HomographyPair),
    Match(metrics::MatchingPair),
}

fn measure(
    protocol: Protocol,
    a: &Detections,
    b: &Detections,
    p: &EvalPair,
    k: usize,
    eps: f64,
) -> Result<PairValues> {
    let m = p.mapping.as_ref();
    Ok(match protocol {
        Protocol::Repeatability => PairValues::Rep(repeatability(a, b, m, k, eps)),
        Protocol::Homography => {
            PairValues::Hom(homography_accuracy(a, b, m, k, eps, &RansacParams::opencv(eps))?)
        }
        Protocol::Matching => PairValues::Match(matching_score(a, b, m, k, eps)?),
    })
}

#[allow(clippy::too_many_arguments)]
fn aggregate(
    out: &mut Outcome,
    method: &str,
    dataset: &str,
    subset: Subset,
    protocol: Protocol,
    nms: u32,
    k: usize,
    size: [u32; 2],
    idx: &[usize],
    pairs: &[EvalPair],
    per: &[PairValues],
) {
    let record = |metric: &str, n: usize, value: Option<f64>| ResultRecord {
        method: method.into(),
        dataset: dataset.into(),
        subset: subset.as_str().into(),
        metric: metric.into(),
        nms,
        k,
        size,
        pairs: n,
        value: value.unwrap_or(f64::NAN),
    };
    let pair_record = |i: usize, metric: &str, value: Option<f64>| PairRecord {
        method: method.into(),
        dataset: dataset.into(),
        subset: subset.as_str().into(),
        pair: pairs[i].name.clone(),
        metric: metric.into(),
        nms,
        k,
        value,
    };
    match protocol {
        Protocol::Repeatability => {
            let v: Vec<_> = idx
                .iter()
                .filter_map(|&i| if let PairValues::Rep(r) = &per[i] { Some(r.clone()) } else { None })
                .collect();
            let used = v.iter().filter(|r| r.repeatability.is_some()).count();
            out.results.push(record("repeatability", used, mean_repeatability(&v)));
            for (&i, r) in idx.iter().zip(&v) {
                out.per_pair.push(pair_record(i, "repeatability", r.repeatability));
            }
        }
        Protocol::Homography => {
            let v: Vec<_> = idx
                .iter()
                .filter_map(|&i| if let PairValues::Hom(r) = &per[i] { Some(r.clone()) } else { None })
                .collect();
            out.results.push(record("H_c", v.len(), homography_accuracy_rate(&v)));
            for (&i, r) in idx.iter().zip(&v) {
                out.per_pair.push(pair_record(i, "H_c", Some(r.correct as u8 as f64)));
                out.per_pair.push(pair_record(i, "corner_error", r.corner_error));
            }
        }
        Protocol::Matching => {
            let v: Vec<_> = idx
                .iter()
                .filter_map(|&i| if let PairValues::Match(r) = &per[i] { Some(r.clone()) } else { None })
                .collect();
            let used = v.iter().filter(|r| r.matching_score.is_some()).count();
            out.results.push(record("M_c", used, mean_matching_score(&v)));
            out.results.push(record("RMSE", v.len(), rmse(&v)));
            for (&i, r) in idx.iter().zip(&v) {
                out.per_pair.push(pair_record(i, "M_c", r.matching_score));
                let pair_rmse = (r.matches > 0).then(|| (r.sum_sq_distance / r.matches as f64).sqrt());
                out.per_pair.push(pair_record(i, "RMSE", pair_rmse));
            }
        }
    }
}

/// Mutual nearest-neighbour matches of one pair, green when the truth puts them within ε.
fn figure(method: &Method, p: &EvalPair, nms: u32, k: usize, eps: f64) -> Result<RgbImage> {
    let a = method.detect(&p.image_a, &p.key_a, nms, k)?;
    let b = method.detect(&p.image_b, &p.key_b, nms, k)?;
    let (Some(da), Some(db)) = (&a.descriptors, &b.descriptors) else {
        return Ok(match_figure(&p.image_a, &p.image_b, &[]));
    };
    let matches = metrics::matching::mutual_matches(da, db)?;
    let lines: Vec<([f32; 2], [f32; 2], bool)> = matches
        .iter()
        .map(|m| {
            let (pa, pb) = (a.points[m.a], b.points[m.b]);
            let ok = p.mapping.forward([pa[0] as f64, pa[1] as f64]).is_some_and(|f| {
                ((f[0] - pb[0] as f64).powi(2) + (f[1] - pb[1] as f64).powi(2)).sqrt() <= eps
            });
            (pa, pb, ok)
        })
        .collect();
    Ok(match_figure(&p.image_a, &p.image_b, &lines))
}

fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn progress(n: u64, label: &str) -> ProgressBar {
    let bar = ProgressBar::new(n);
    bar.set_style(
        ProgressStyle::with_template("{msg:40} [{bar:30}] {pos}/{len} {elapsed}/{eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(label.to_string());
    bar
}

fn thread_pool(jobs: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(j) = jobs {
        if j == 0 {
            bail!("--jobs must be ≥ 1");
        }
        b = b.num_threads(j);
    }
    b.build().context("starting the worker threads")
}

fn timing(clock: &Mutex<Clock>, wall: Duration) -> BTreeMap<String, f64> {
    let c = clock.lock().expect("clock lock");
    let detect = c.detect.as_secs_f64();
    let other = (c.total.as_secs_f64() - detect).max(0.0);
    BTreeMap::from([
        ("wall_s".into(), wall.as_secs_f64()),
        ("detection_s".into(), detect),
        ("evaluation_s".into(), other),
        ("evaluation_over_detection".into(), if detect > 0.0 { other / detect } else { f64::NAN }),
    ])
}

/// The sample set, built once into the cache.
fn sample_paths(seed: u64) -> Result<samples::SamplePaths> {
    let root = samples::default_root();
    eprintln!("no dataset given: using the embedded sample data in {}", root.display());
    Ok(samples::ensure(&root, &SampleConfig::new(seed))?.0)
}

// ---------------------------------------------------------------------------------------------
// bench-hpatches

#[derive(Args)]
pub struct BenchHpatchesArgs {
    /// HPatches root (the official `hpatches-sequences-release` folder: i_*/ and v_*/ sequences with
    /// 1.ppm … 6.ppm and H_1_2 … H_1_6). Default: the embedded sample set in the same layout.
    #[arg(long)]
    pub hpatches: Option<PathBuf>,
    /// Use at most this many sequences of each subset (default: all).
    #[arg(long)]
    pub max_sequences: Option<usize>,
    /// Image size WxH for repeatability (the paper: 320x240, i.e. 240×320 H×W).
    #[arg(long, default_value = "320x240", value_parser = parse_size)]
    pub rep_size: [u32; 2],
    /// Image size WxH for H_c (the paper: 640x480).
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    pub hc_size: [u32; 2],
    #[command(flatten)]
    pub common: CommonArgs,
}

/// `WxH` → `[W, H]`.
pub fn parse_size(s: &str) -> Result<[u32; 2]> {
    let (w, h) = s.split_once(['x', 'X']).with_context(|| format!("size {s:?}: expected WxH"))?;
    let (w, h): (u32, u32) =
        (w.trim().parse().context("size width")?, h.trim().parse().context("size height")?);
    ensure!(w >= 16 && h >= 16, "size {s:?}: sides must be ≥ 16 px");
    Ok([w, h])
}

/// Imported features for HPatches are `DIR/<sequence>_<n>_<W>x<H>.npz`, computed on image n of the
/// sequence resized to W×H (320×240 for repeatability, 640×480 for H_c).
fn hpatches_pairs(seqs: &[datasets::hpatches::Sequence], size: [u32; 2]) -> Result<Vec<EvalPair>> {
    let pairs = datasets::hpatches::load_pairs(seqs, size)?;
    pairs
        .into_iter()
        .map(|p| {
            let key = |n: usize| format!("{}_{}_{}x{}", p.sequence, n, size[0], size[1]);
            let h = [
                [p.h[(0, 0)], p.h[(0, 1)], p.h[(0, 2)]],
                [p.h[(1, 0)], p.h[(1, 1)], p.h[(1, 2)]],
                [p.h[(2, 0)], p.h[(2, 1)], p.h[(2, 2)]],
            ];
            let sa = [p.image_a.width(), p.image_a.height()];
            let sb = [p.image_b.width(), p.image_b.height()];
            let mapping =
                Homography::new(h, sa, sb).with_context(|| format!("ground truth of {}", p.name()))?;
            Ok(EvalPair {
                name: p.name(),
                subset: p.subset,
                key_a: key(1),
                key_b: key(p.index),
                image_a: p.image_a,
                image_b: p.image_b,
                mapping: Box::new(mapping),
            })
        })
        .collect()
}

pub fn bench_hpatches(args: BenchHpatchesArgs) -> Result<()> {
    let start = Instant::now();
    let common = &args.common;
    let (root, sample) = match &args.hpatches {
        Some(r) => (r.clone(), samples::is_sample_data(r)),
        None => (sample_paths(common.seed)?.hpatches, true),
    };
    let mut seqs = datasets::hpatches::load_sequences(&root)?;
    if let Some(m) = args.max_sequences {
        let mut kept = Vec::new();
        for prefix in ["i_", "v_"] {
            kept.extend(seqs.iter().filter(|s| s.name.starts_with(prefix)).take(m).cloned());
        }
        seqs = kept;
    }
    let methods = parse_methods(&common.methods, common.device)?;
    let pool = thread_pool(common.jobs)?;
    let clock = Mutex::new(Clock::default());
    let (rep, hc) = pool.install(|| -> Result<(Outcome, Outcome)> {
        let rep_pairs = hpatches_pairs(&seqs, args.rep_size)?;
        let rep = evaluate(
            &methods,
            &rep_pairs,
            "hpatches",
            Protocol::Repeatability,
            &[4, 8],
            300,
            common,
            &clock,
        )?;
        drop(rep_pairs);
        let hc_pairs = hpatches_pairs(&seqs, args.hc_size)?;
        let hc = evaluate(&methods, &hc_pairs, "hpatches", Protocol::Homography, &[8], 1000, common, &clock)?;
        Ok((rep, hc))
    })?;
    let config = serde_json::json!({
        "hpatches": root,
        "sequences": seqs.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "methods": common.methods,
        "eps": common.eps,
        "seed": common.seed,
        "repeatability": {"size": args.rep_size, "nms": [4, 8], "k": 300},
        "H_c": {"size": args.hc_size, "nms": 8, "k": 1000, "ransac": "OpenCV-style RANSAC, 3 px"},
    });
    finish(
        "bench-hpatches",
        &common.out,
        sample,
        config,
        vec![rep, hc],
        &clock,
        start.elapsed(),
        hpatches_tables,
    )
}

/// `H×W` of the images a metric was measured on (SPEC tables give sizes as H×W).
fn size_of(results: &[ResultRecord], metric: &str) -> String {
    results
        .iter()
        .find(|r| r.metric == metric)
        .map_or("–".into(), |r| format!("{}×{}", r.size[1], r.size[0]))
}

/// A table column of `dataset`.
fn col(dataset: &str, header: &str, subset: &str, metric: &str, nms: u32) -> Column {
    Column {
        header: header.into(),
        dataset: dataset.into(),
        subset: subset.into(),
        metric: metric.into(),
        nms,
    }
}

/// Table 1 of the paper for one dataset: repeatability, illumination and viewpoint, NMS 4 and 8.
fn repeatability_table(dataset: &str, label: &str, results: &[ResultRecord]) -> String {
    let title =
        format!("Table 1 — detector repeatability, {label} ({}, k = 300)", size_of(results, "repeatability"));
    let columns: Vec<Column> = [("illum.", "illumination"), ("viewp.", "viewpoint")]
        .iter()
        .flat_map(|&(h, subset)| {
            [4, 8].map(|nms| col(dataset, &format!("{h} NMS={nms}"), subset, "repeatability", nms))
        })
        .collect();
    markdown_table(&title, results, &columns)
}

fn hpatches_tables(results: &[ResultRecord]) -> String {
    let t2 = markdown_table(
        &format!(
            "Table 2 — homography estimation correctness H_c, HPatches ({}, NMS = 8, k = 1000)",
            size_of(results, "H_c")
        ),
        results,
        &[
            col("hpatches", "illumination", "illumination", "H_c", 8),
            col("hpatches", "viewpoint", "viewpoint", "H_c", 8),
        ],
    );
    format!("{}\n{t2}", repeatability_table("hpatches", "HPatches", results))
}

// ---------------------------------------------------------------------------------------------
// eval-robotcar

#[derive(Args)]
pub struct EvalRobotcarArgs {
    /// Folder of RobotCar raw Bayer (RGGB) PNGs of one camera. Needs --models and --camera NAME.
    /// Default (neither this nor --images): the test split of the fisheye set in the cache.
    #[arg(long, requires = "models")]
    pub robotcar: Option<PathBuf>,
    /// The RobotCar SDK `models/` folder (intrinsics + distortion LUT); the camera model is fitted to it.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// With --robotcar: the camera name (mono_left, mono_right, mono_rear). With --images: the camera file
    /// (our JSON or a WoodScape calibration JSON).
    #[arg(long)]
    pub camera: Option<String>,
    /// Any folder of fisheye images (jpg/png) taken with --camera FILE; images are centre-cropped to a
    /// square and resized, the camera with them.
    #[arg(long, conflicts_with = "robotcar")]
    pub images: Option<PathBuf>,
    /// Number of base test images, sampled evenly (all images when fewer).
    #[arg(long, default_value_t = 300)]
    pub count: usize,
    /// The test warp bank (JSON, SPEC §4). Default: 300 warps drawn from --seed.
    #[arg(long)]
    pub test_bank: Option<PathBuf>,
    /// A training warp bank the test warps must not overlap (checked).
    #[arg(long)]
    pub train_bank: Option<PathBuf>,
    /// Also write the generated test set (PNGs + pairs.json) to this folder, for external methods.
    #[arg(long)]
    pub export_pairs: Option<PathBuf>,
    /// Square side for repeatability (the paper: 256).
    #[arg(long, default_value_t = 256)]
    pub rep_side: u32,
    /// Square side for M_c and RMSE (the paper: 512).
    #[arg(long, default_value_t = 512)]
    pub match_side: u32,
    #[command(flatten)]
    pub common: CommonArgs,
}

fn robotcar_pairs(pairs: Vec<TestPair>, side: u32) -> Result<Vec<EvalPair>> {
    pairs
        .into_iter()
        .filter(|p| p.size() == [side, side])
        .map(|p| {
            let (fa, fb) = p.file_names();
            let stem = |f: &str| f.trim_end_matches(".png").to_string();
            Ok(EvalPair {
                mapping: p.mapping()?,
                name: p.name.clone(),
                subset: p.kind,
                key_a: stem(&fa),
                key_b: stem(&fb),
                image_a: p.image_a,
                image_b: p.image_b,
            })
        })
        .collect()
}

pub fn eval_robotcar(args: EvalRobotcarArgs) -> Result<()> {
    let start = Instant::now();
    let common = &args.common;
    let (folder, source, sample) = match (&args.robotcar, &args.images) {
        (Some(dir), _) => {
            let models = args.models.as_ref().context("--robotcar needs --models")?;
            let cam = args.camera.as_deref().unwrap_or("mono_left");
            (FisheyeFolder::robotcar(dir, models, cam)?, dir.clone(), samples::is_sample_data(dir))
        }
        (None, Some(dir)) => {
            let cam = args.camera.as_ref().context("--images needs --camera CAMERA_FILE")?;
            (FisheyeFolder::plain(dir, Path::new(cam))?, dir.clone(), samples::is_sample_data(dir))
        }
        (None, None) => {
            let test = datasets::fisheye_set::ensure_default()?.test;
            (test.folder()?, test.images, true)
        }
    };
    let test_bank = match &args.test_bank {
        Some(path) => WarpBank::load(path)?,
        None => WarpBank::sample(warp_lut::derive_seed(common.seed, 1), 300, &WarpSampling::default())?,
    };
    if let Some(path) = &args.train_bank {
        let train = WarpBank::load(path)?;
        test_bank
            .ensure_disjoint(&train)
            .with_context(|| format!("the test bank overlaps the training bank {}", path.display()))?;
    }
    let paths = even_sample(&folder.images, args.count);
    let pool = thread_pool(common.jobs)?;
    let methods = parse_methods(&common.methods, common.device)?;
    let clock = Mutex::new(Clock::default());
    let (rep, mc) = pool.install(|| -> Result<(Outcome, Outcome)> {
        let sides = [args.rep_side, args.match_side];
        let bases = folder.load(&paths, &sides)?;
        let plans = plan(bases.len(), &test_bank, common.seed)?;
        let pairs = make_pairs(&bases, &sides, &folder.camera, &plans)?;
        if let Some(dir) = &args.export_pairs {
            datasets::pairs::export(dir, &pairs)?;
            eprintln!("exported {} pairs to {}", pairs.len(), dir.display());
        }
        let warp_figure =
            pairs.iter().find(|p| p.warp.is_some() && p.size() == [args.rep_side; 2]).map(|p| {
                let warp = warp_lut::FisheyeWarp::new(p.camera.clone(), p.warp.expect("viewpoint pair"))?;
                let (fig, mean) = crate::warp_cmd::figure3(&p.image_a, &warp);
                eprintln!(
                    "Figure 3 ({}): mean |original − unwarped| inside the mask {mean:.2} grey levels",
                    p.name
                );
                anyhow::Ok(("figure3_warp.png".to_string(), image::DynamicImage::ImageLuma8(fig).to_rgb8()))
            });
        let p256 = robotcar_pairs(pairs.clone(), args.rep_side)?;
        let p512 = robotcar_pairs(pairs, args.match_side)?;
        let rep =
            evaluate(&methods, &p256, "robotcar", Protocol::Repeatability, &[4, 8], 300, common, &clock)?;
        let mut mc = evaluate(&methods, &p512, "robotcar", Protocol::Matching, &[8], 300, common, &clock)?;
        if let Some(fig) = warp_figure {
            mc.figures.push(fig?);
        }
        Ok((rep, mc))
    })?;
    let config = serde_json::json!({
        "images": source,
        "base_images": paths.len(),
        "camera": fisheye_camera::io::camera_to_json(&folder.camera, &Default::default())?,
        "camera_fit": folder.fit,
        "test_bank": {"path": args.test_bank, "seed": test_bank.seed, "warps": test_bank.len()},
        "train_bank": args.train_bank,
        "methods": common.methods,
        "eps": common.eps,
        "seed": common.seed,
        "repeatability": {"size": [args.rep_side, args.rep_side], "nms": [4, 8], "k": 300},
        "M_c": {"size": [args.match_side, args.match_side], "nms": 8, "k": 300},
    });
    finish(
        "eval-robotcar",
        &common.out,
        sample,
        config,
        vec![rep, mc],
        &clock,
        start.elapsed(),
        robotcar_tables,
    )
}

fn robotcar_tables(results: &[ResultRecord]) -> String {
    let t2 = markdown_table(
        &format!(
            "Table 2 — matching correctness M_c and RMSE (px), RobotCar ({}, NMS = 8, k = 300)",
            size_of(results, "M_c")
        ),
        results,
        &[
            col("robotcar", "M_c illum.", "illumination", "M_c", 8),
            col("robotcar", "M_c viewp.", "viewpoint", "M_c", 8),
            col("robotcar", "RMSE illum.", "illumination", "RMSE", 8),
            col("robotcar", "RMSE viewp.", "viewpoint", "RMSE", 8),
        ],
    );
    format!("{}\n{t2}", repeatability_table("robotcar", "RobotCar", results))
}

#[allow(clippy::too_many_arguments)]
fn finish(
    command: &str,
    out: &Path,
    sample: bool,
    config: serde_json::Value,
    parts: Vec<Outcome>,
    clock: &Mutex<Clock>,
    wall: Duration,
    tables: fn(&[ResultRecord]) -> String,
) -> Result<()> {
    let mut results = Vec::new();
    let mut per_pair = Vec::new();
    let mut figures = Vec::new();
    for p in parts {
        results.extend(p.results);
        per_pair.extend(p.per_pair);
        figures.extend(p.figures);
    }
    let timing = timing(clock, wall);
    let mut md = format!("# {command}\n\n");
    if sample {
        md.push_str("**Ran on the embedded sample data**, not on the real dataset: the numbers test the pipeline, they are not the paper's.\n\n");
    }
    md.push_str(&tables(&results));
    md.push_str(&format!(
        "\nDetection took {:.1} s, the evaluation machinery (loading, warping, NMS, metrics) {:.1} s ({:.1} % of detection).\n",
        timing["detection_s"],
        timing["evaluation_s"],
        100.0 * timing["evaluation_over_detection"]
    ));
    let report = Report {
        command: command.into(),
        version: env!("CARGO_PKG_VERSION").into(),
        sample_data: sample,
        config,
        results,
        per_pair,
    };
    write_report(out, &report, &md, &timing, &figures)?;
    print!("{md}");
    eprintln!("report written to {}", out.display());
    Ok(())
}
