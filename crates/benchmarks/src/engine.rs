//! The evaluation over pairs shared by both benchmarks: every method detects on both images of every
//! pair (in parallel), the metric of the protocol is measured per pair, and the values are aggregated
//! per subset into report records.

use crate::method::{Method, Methods};
use crate::progress::Progress;
use crate::report::{BenchReport, PairRecord, Report, ResultRecord};
use anyhow::{Context, Result};
use datasets::Subset;
use image::{GrayImage, Rgb, RgbImage};
use keypoints::draw::match_figure;
use keypoints::Detections;
use metrics::{
    homography_accuracy, homography_accuracy_rate, matching_score, mean_matching_score, mean_repeatability,
    repeatability_by_zone, repeated_points, rmse, RansacParams,
};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};
use warp_lut::ImageMapping;

/// One pair to evaluate, whatever the dataset.
pub struct EvalPair {
    pub name: String,
    pub subset: Subset,
    pub image_a: GrayImage,
    pub image_b: GrayImage,
    /// Keys of the images for imported features (`<key>.npz`).
    pub key_a: String,
    pub key_b: String,
    /// The ground truth from image A to image B.
    pub mapping: Box<dyn ImageMapping>,
    /// Where keypoints may lie in both images (the camera frame's mask at the pair's size).
    pub mask: Option<std::sync::Arc<keypoints::KeypointMask>>,
    /// Rings of field angle of both images' camera: repeatability is also reported per ring.
    pub zones: Option<std::sync::Arc<crate::zones::FieldAngleZones>>,
    /// What the pair was made from, for the comparisons' clustered bootstrap: the source
    /// photographs of a rendered picture, the base frame of a folder, the HPatches sequence
    /// (`metrics::clustered_difference`; empty: the pair is its own cluster).
    pub clusters: Vec<String>,
}

impl EvalPair {
    /// `method` on image A (`second` false) or B of the pair: every point at least `border` px
    /// inside the image that the pair's mask allows, best first. Not cut to a top k: the metrics
    /// keep the top k of the points in the view both images share (the protocol's order,
    /// `docs/protocol.md`), for every method alike.
    fn detect(&self, method: &Method, second: bool, nms: u32, border: u32) -> Result<Detections> {
        let (image, key) = if second { (&self.image_b, &self.key_b) } else { (&self.image_a, &self.key_a) };
        keypoints::KeypointMask::allowed(self.mask.as_deref(), |n| method.detect(image, key, nms, n, border))
    }
}

/// What to measure on a set of pairs (`docs/conventions.md` §6).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Measure {
    Repeatability,
    /// H_c with RANSAC (HPatches).
    Homography,
    /// M_c and RMSE (RobotCar).
    Matching,
}

impl Measure {
    fn name(self) -> &'static str {
        match self {
            Measure::Repeatability => "repeatability",
            Measure::Homography => "H_c",
            Measure::Matching => "M_c",
        }
    }
}

/// One evaluation of a set of pairs: which metric, with which NMS sides and k.
/// The protocols' border rule: the 4 px frame the SuperPoint evaluation removes (`remove_borders`).
pub const DEFAULT_BORDER: u32 = 4;

pub struct Task<'a> {
    /// The benchmark's key of the records (`robotcar`, `hpatches`; `report.json` `dataset`).
    pub dataset: &'a str,
    /// The data's own name, for progress labels ([`crate::data_used::DataUsed::name`]).
    pub label: &'a str,
    pub measure: Measure,
    /// Box-NMS sides, each evaluated on its own.
    pub nms: &'a [u32],
    pub k: usize,
    /// Points closer than this to the image edge are dropped before the top k, for every method alike
    /// (the SuperPoint evaluation's `remove_borders`: 4 px).
    pub border: u32,
    /// Correct distance ε, pixels.
    pub eps: f64,
    /// Match figures per method and subset (matching measures only; drawn at the last NMS value).
    pub figures: usize,
}

/// Detection time vs. total time, summed over the worker threads (so they can exceed the wall
/// clock), and per method the detection time and the number of images it was spent on.
#[derive(Default)]
pub struct Clock {
    detect: Duration,
    total: Duration,
    /// Method → (detection time, detections: one image at one size and NMS).
    by_method: BTreeMap<String, (Duration, usize)>,
}

impl Clock {
    /// Count one pair's time: `detect` spent in `method`'s detection of `images` images, `total`
    /// on the pair in all (detection included).
    pub(crate) fn add(&mut self, method: &str, detect: Duration, total: Duration, images: usize) {
        self.detect += detect;
        self.total += total;
        let m = self.by_method.entry(method.to_string()).or_default();
        m.0 += detect;
        m.1 += images;
    }
}

/// What one [`Task`] produced.
#[derive(Default)]
pub struct Outcome {
    pub results: Vec<ResultRecord>,
    pub per_pair: Vec<PairRecord>,
    pub figures: Vec<(String, RgbImage)>,
    /// Pair name → its clusters ([`EvalPair::clusters`]).
    pub clusters: BTreeMap<String, Vec<String>>,
}

enum PairValues {
    /// The pair's repeatability and, where the pair has rings, `(repeated, counted)` per ring.
    Rep(metrics::RepeatabilityPair, Option<Vec<(usize, usize)>>),
    Hom(metrics::HomographyPair),
    Match(metrics::MatchingPair),
}

/// Evaluate every method on `pairs` (in the current rayon pool).
pub fn evaluate(
    methods: &Methods,
    pairs: &[EvalPair],
    task: &Task,
    clock: &Mutex<Clock>,
    progress: &dyn Progress,
) -> Result<Outcome> {
    let mut out = Outcome::default();
    let Some(first) = pairs.first() else { return Ok(out) };
    out.clusters = pairs.iter().map(|p| (p.name.clone(), p.clusters.clone())).collect();
    let size = [first.image_a.width(), first.image_a.height()];
    for method in methods.iter() {
        if task.measure != Measure::Repeatability && !method.has_descriptors() {
            continue;
        }
        for &nms in task.nms {
            let label = format!("{} {} {} nms={nms}", task.label, method.name(), task.measure.name());
            progress.start(&label, pairs.len() as u64);
            let per: Vec<Result<PairValues>> = pairs
                .par_iter()
                .map(|p| {
                    let t0 = Instant::now();
                    let det_a = p.detect(method, false, nms, task.border)?;
                    let det_b = p.detect(method, true, nms, task.border)?;
                    let t_det = t0.elapsed();
                    let v = measure(task, &det_a, &det_b, p)
                        .with_context(|| format!("pair {} with method {}", p.name, method.name()))?;
                    let mut c = clock.lock().expect("clock lock");
                    c.detect += t_det;
                    c.total += t0.elapsed();
                    let m = c.by_method.entry(method.name().to_string()).or_default();
                    m.0 += t_det;
                    m.1 += 2;
                    progress.advance();
                    Ok(v)
                })
                .collect();
            progress.finish();
            let per: Vec<PairValues> = per.into_iter().collect::<Result<_>>()?;
            for subset in [Subset::Illumination, Subset::Viewpoint] {
                let idx: Vec<usize> = (0..pairs.len()).filter(|&i| pairs[i].subset == subset).collect();
                if idx.is_empty() {
                    continue;
                }
                let cell =
                    Cell { method: method.name(), dataset: task.dataset, subset, nms, k: task.k, size };
                aggregate(&mut out, &cell, task.measure, &idx, pairs, &per);
            }
        }
        if task.measure != Measure::Repeatability && task.figures > 0 {
            for subset in [Subset::Illumination, Subset::Viewpoint] {
                for p in pairs.iter().filter(|p| p.subset == subset).take(task.figures) {
                    let nms = *task.nms.last().expect("an NMS value");
                    let fig = figure(method, p, task.measure, nms, task.k, task.border, task.eps)?;
                    let file = format!("matches_{}_{}.png", sanitize(method.name()), sanitize(&p.name));
                    out.figures.push((file, fig));
                }
            }
        }
    }
    Ok(out)
}

fn measure(task: &Task, a: &Detections, b: &Detections, p: &EvalPair) -> Result<PairValues> {
    let (m, k, eps) = (p.mapping.as_ref(), task.k, task.eps);
    Ok(match task.measure {
        Measure::Repeatability => {
            let points = repeated_points(a, b, m, k, eps);
            let rings = p.zones.as_ref().map(|z| repeatability_by_zone(&points, z.rings(), |q| z.zone_of(q)));
            PairValues::Rep(points.summary(), rings)
        }
        Measure::Homography => {
            PairValues::Hom(homography_accuracy(a, b, m, k, eps, &RansacParams::opencv(eps))?)
        }
        Measure::Matching => PairValues::Match(matching_score(a, b, m, k, eps)?),
    })
}

/// Where the records of one aggregation belong.
struct Cell<'a> {
    method: &'a str,
    dataset: &'a str,
    subset: Subset,
    nms: u32,
    k: usize,
    /// `[width, height]` of the evaluated images.
    size: [u32; 2],
}

fn aggregate(
    out: &mut Outcome,
    c: &Cell,
    measure: Measure,
    idx: &[usize],
    pairs: &[EvalPair],
    per: &[PairValues],
) {
    let record = |metric: &str, n: usize, value: Option<f64>| ResultRecord {
        method: c.method.into(),
        dataset: c.dataset.into(),
        subset: c.subset.as_str().into(),
        metric: metric.into(),
        nms: c.nms,
        k: c.k,
        size: c.size,
        pairs: n,
        value: value.unwrap_or(f64::NAN),
    };
    let pair_record = |i: usize, metric: &str, value: Option<f64>| PairRecord {
        method: c.method.into(),
        dataset: c.dataset.into(),
        subset: c.subset.as_str().into(),
        pair: pairs[i].name.clone(),
        metric: metric.into(),
        nms: c.nms,
        k: c.k,
        value,
    };
    match measure {
        Measure::Repeatability => {
            let v: Vec<_> = idx
                .iter()
                .filter_map(
                    |&i| if let PairValues::Rep(r, z) = &per[i] { Some((i, r, z.as_ref())) } else { None },
                )
                .collect();
            let reps: Vec<_> = v.iter().map(|(_, r, _)| (*r).clone()).collect();
            let used = reps.iter().filter(|r| r.repeatability.is_some()).count();
            out.results.push(record("repeatability", used, mean_repeatability(&reps)));
            for (i, r, _) in &v {
                out.per_pair.push(pair_record(*i, "repeatability", r.repeatability));
            }
            // per ring of field angle: each pair's ratio in the ring (none where it has no point
            // there), averaged over the pairs that have one
            let edges = idx.first().and_then(|&i| pairs[i].zones.as_ref()).map(|z| z.edges_deg().to_vec());
            if let Some(edges) = edges {
                for (ring, metric) in crate::zones::FieldAngleZones::metric_names(&edges).iter().enumerate() {
                    let values: Vec<(usize, Option<f64>)> = v
                        .iter()
                        .map(|(i, _, z)| {
                            let value = z
                                .and_then(|z| z.get(ring))
                                .and_then(|&(rep, n)| (n > 0).then(|| rep as f64 / n as f64));
                            (*i, value)
                        })
                        .collect();
                    let defined = values.iter().filter(|v| v.1.is_some()).count();
                    out.results.push(record(
                        metric,
                        defined,
                        metrics::mean(values.iter().filter_map(|v| v.1)),
                    ));
                    for (i, value) in values {
                        out.per_pair.push(pair_record(i, metric, value));
                    }
                }
            }
        }
        Measure::Homography => {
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
        Measure::Matching => {
            let v: Vec<_> = idx
                .iter()
                .filter_map(|&i| if let PairValues::Match(r) = &per[i] { Some(r.clone()) } else { None })
                .collect();
            let used = v.iter().filter(|r| r.matching_score.is_some()).count();
            out.results.push(record("M_c", used, mean_matching_score(&v)));
            out.results.push(record("RMSE", v.len(), rmse(&v)));
            out.results.push(record("RMSE_inliers", v.len(), metrics::inlier_rmse(&v)));
            for (&i, r) in idx.iter().zip(&v) {
                out.per_pair.push(pair_record(i, "M_c", r.matching_score));
                let pair_rmse = (r.matches > 0).then(|| (r.sum_sq_distance / r.matches as f64).sqrt());
                out.per_pair.push(pair_record(i, "RMSE", pair_rmse));
                let inl = (r.inliers > 0).then(|| (r.sum_sq_inlier_distance / r.inliers as f64).sqrt());
                out.per_pair.push(pair_record(i, "RMSE_inliers", inl));
            }
        }
    }
}

/// The matches of one pair that its metric counts, green where the metric calls them correct and
/// red elsewhere, with a legend naming the method, the pair, the counts and the pair's value: for
/// M_c the one-directional nearest-neighbour matches of the shared top-k points (green: d < ε, so
/// green / all = the pair's M_c), for H_c the mutual matches its RANSAC is given (green: d ≤ ε).
fn figure(
    method: &Method,
    p: &EvalPair,
    measure: Measure,
    nms: u32,
    k: usize,
    border: u32,
    eps: f64,
) -> Result<RgbImage> {
    let a = p.detect(method, false, nms, border)?;
    let b = p.detect(method, true, nms, border)?;
    let grey = Rgb([230, 230, 230]);
    let title = (format!("{} on {} (NMS {nms}, top {k})", method.name(), p.name), grey);
    if a.descriptors.is_none() || b.descriptors.is_none() {
        let none = (format!("{} and {} points, no descriptors: nothing to match", a.len(), b.len()), grey);
        return figures::with_caption(&match_figure(&p.image_a, &p.image_b, &[]), &[title, none]);
    }
    let m = p.mapping.as_ref();
    let line = |(ia, ib, ok): (usize, usize, bool)| (a.points[ia], b.points[ib], ok);
    let (lines, what, value): (Vec<_>, String, String) = match measure {
        Measure::Homography => {
            let matches = metrics::homography_matches(&a, &b, m, k)?;
            let lines: Vec<_> = matches
                .iter()
                .map(|&(ia, ib)| {
                    let (pa, pb) = (a.points[ia], b.points[ib]);
                    let d = m
                        .forward([pa[0] as f64, pa[1] as f64])
                        .map(|f| ((f[0] - pb[0] as f64).powi(2) + (f[1] - pb[1] as f64).powi(2)).sqrt());
                    line((ia, ib, d.is_some_and(|d| d <= eps)))
                })
                .collect();
            let hc = homography_accuracy(&a, &b, m, k, eps, &RansacParams::opencv(eps))?;
            let value = match hc.corner_error {
                Some(e) if hc.correct => format!("corner error {e:.2} px ≤ ε: correct for H_c"),
                Some(e) => format!("corner error {e:.2} px > ε: wrong for H_c"),
                None => "no homography estimated: wrong for H_c".into(),
            };
            let what = format!("{} mutual nearest-neighbour matches (H_c's RANSAC input)", lines.len());
            (lines, what, value)
        }
        _ => {
            let scored = metrics::matching_score_matches(&a, &b, m, k)?;
            let lines: Vec<_> = scored.iter().map(|&(ia, ib, d)| line((ia, ib, d < eps))).collect();
            let good = lines.iter().filter(|l| l.2).count();
            let value = match lines.len() {
                0 => "no M_c (no shared points)".to_string(),
                n => format!("this pair's M_c = {good}/{n} = {:.3}", good as f64 / n as f64),
            };
            let what = format!(
                "{} matches as M_c counts them (each shared point of A to its nearest in B)",
                lines.len()
            );
            (lines, what, value)
        }
    };
    let good = lines.iter().filter(|l| l.2).count();
    let within = if measure == Measure::Homography { "≤" } else { "<" };
    let caption = [
        title,
        (what, grey),
        (value, grey),
        (format!("green: {good} correct (d {within} ε = {eps} px from the truth)"), keypoints::draw::GREEN),
        (format!("red: {} wrong", lines.len() - good), keypoints::draw::RED),
    ];
    figures::with_caption(&match_figure(&p.image_a, &p.image_b, &lines), &caption)
}

fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

/// `timing.json`: `wall_s` (the wall clock from the first image loaded to the report), `threads`
/// (the worker threads), `detection_s` and `evaluation_s` (the methods' detection and the metrics,
/// each summed over the worker threads), `evaluation_over_detection`, and per method
/// `detection_ms_per_image.<method>` (its detection time over the images it detected, one image
/// at one size and NMS each).
fn timing(clock: &Mutex<Clock>, wall: Duration, threads: usize) -> BTreeMap<String, f64> {
    let c = clock.lock().expect("clock lock");
    let detect = c.detect.as_secs_f64();
    let other = (c.total.as_secs_f64() - detect).max(0.0);
    let mut t = BTreeMap::from([
        ("wall_s".into(), wall.as_secs_f64()),
        ("threads".into(), threads as f64),
        ("detection_s".into(), detect),
        ("evaluation_s".into(), other),
        ("evaluation_over_detection".into(), if detect > 0.0 { other / detect } else { f64::NAN }),
    ]);
    for (method, (d, n)) in &c.by_method {
        if *n > 0 {
            t.insert(format!("detection_ms_per_image.{method}"), 1e3 * d.as_secs_f64() / *n as f64);
        }
    }
    t
}

/// The time lines of `report.md`: what the wall clock covers, and that the detection and metric
/// times are summed over the worker threads, with each method's time per image.
fn timing_markdown(t: &BTreeMap<String, f64>) -> String {
    let per_image: Vec<String> = t
        .iter()
        .filter_map(|(k, v)| k.strip_prefix("detection_ms_per_image.").map(|m| format!("{m} {v:.1} ms")))
        .collect();
    let threads = t.get("threads").copied().unwrap_or(1.0);
    format!(
        "\nTime: {:.1} s wall clock for the whole evaluation (loading the images, making the pairs, \
         detecting, measuring, drawing the figures) on {threads} worker thread{}. Summed over those \
         threads (so it can exceed the wall clock): {:.1} s in the methods' detection and {:.1} s in the \
         metrics ({:.1} % of detection). Detection per image (one image at one size and NMS, averaged \
         over the images of both tables): {}.\n",
        t["wall_s"],
        if threads == 1.0 { "" } else { "s" },
        t["detection_s"],
        t["evaluation_s"],
        100.0 * t["evaluation_over_detection"],
        if per_image.is_empty() { "–".to_string() } else { per_image.join(", ") }
    )
}

/// The clocks of one benchmark run.
pub(crate) struct Session {
    pub clock: Mutex<Clock>,
    start: Instant,
}

impl Session {
    pub fn start() -> Session {
        Session { clock: Mutex::new(Clock::default()), start: Instant::now() }
    }

    /// The report of the run: the outcomes' records and figures, `report.md` opening with
    /// `opening` (what data, what pairs, what each table measures), then the warning on copies
    /// among the images, the protocol line and the given tables.
    #[allow(clippy::too_many_arguments)]
    pub fn report(
        &self,
        command: &str,
        sample: bool,
        data: crate::data_used::DataUsed,
        opening: &str,
        config: serde_json::Value,
        parts: Vec<Outcome>,
        threads: usize,
        tables: fn(&[ResultRecord], &serde_json::Value) -> String,
    ) -> BenchReport {
        let mut results = Vec::new();
        let mut per_pair = Vec::new();
        let mut figures = Vec::new();
        let mut pair_clusters = BTreeMap::new();
        for p in parts {
            results.extend(p.results);
            per_pair.extend(p.per_pair);
            figures.extend(p.figures);
            pair_clusters.extend(p.clusters);
        }
        let timing = timing(&self.clock, self.start.elapsed(), threads);
        let mut md = format!("# {command} — {}\n\n{opening}\n\n", data.name);
        md.push_str(&crate::data_used::warning_markdown(&data));
        if sample {
            md.push_str("**Ran on the embedded sample data**, not on the real dataset: the numbers test the pipeline, they are not the paper's.\n\n");
        }
        let mut rules = vec![format!("ε = {} px", config["eps"])];
        if let Some(b) = config.get("border") {
            rules.push(format!(
                "points within {b} px of the image edge dropped for every method before the top k"
            ));
        }
        if let Some(on) = config["subpixel"]["on"].as_bool() {
            rules.push(crate::method::subpixel_rule(on));
        }
        if let Some(r) = config.get("resize").and_then(|r| r.as_str()) {
            let how = if r == "crop" {
                "scaled to cover the size, centre-cropped"
            } else {
                "stretched to the size"
            };
            rules.push(format!("images {how} (--resize {r})"));
        }
        md.push_str(&format!("Protocol: {}.\n\n", rules.join("; ")));
        md.push_str(&tables(&results, &config));
        if let Some(nets) = config.get("networks").and_then(|v| v.as_object()).filter(|m| !m.is_empty()) {
            let list: Vec<String> = nets
                .iter()
                .map(|(name, v)| {
                    let s = |k: &str| v[k].as_str().unwrap_or("?").to_string();
                    let weights = crate::report::shown_path(std::path::Path::new(&s("weights")));
                    let shipped = v["shipped"].as_str().map(|t| format!("{t}, ")).unwrap_or_default();
                    format!("{name} = {shipped}{weights} ({}, {})", s("precision"), s("device"))
                })
                .collect();
            md.push_str(&format!("\nNetworks: {}.\n", list.join("; ")));
        }
        md.push_str(&timing_markdown(&timing));
        let report = Report {
            command: command.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            sample_data: sample,
            data_used: data,
            config,
            results,
            per_pair,
            pair_clusters,
            seed_studies: vec![],
            comparisons: vec![],
        };
        BenchReport { report, markdown: md, timing, figures }
    }
}

/// `W×H` of the images a metric was measured on, width first as every size in the project (the
/// paper's tables write H×W: its 240×320 is 320×240 here).
pub(crate) fn size_of(results: &[ResultRecord], metric: &str) -> String {
    results
        .iter()
        .find(|r| r.metric == metric)
        .map_or("–".into(), |r| format!("{}×{} (W×H)", r.size[0], r.size[1]))
}

/// A table column of `dataset`.
pub(crate) fn col(
    dataset: &str,
    header: &str,
    subset: &str,
    metric: &str,
    nms: u32,
) -> crate::report::Column {
    crate::report::Column {
        header: header.into(),
        dataset: dataset.into(),
        subset: subset.into(),
        metric: metric.into(),
        nms,
    }
}

/// What the fisheye pairs of a report are, for its headings: "RobotCar" for RobotCar frames, else
/// "fisheye pairs of <data name>" (a split of the fisheye set, named with its role — the
/// development split, the sealed test split — or any `--images` folder).
pub(crate) fn fisheye_data_label(config: &serde_json::Value) -> String {
    let name = config["data"]["name"].as_str().unwrap_or("the fisheye images");
    if let Some(split) = config["data_split"].as_str() {
        format!("fisheye pairs of {name}, the {split}")
    } else if !name.starts_with("fisheye-set") && !config["camera_fit"].is_null() {
        format!("RobotCar ({name})")
    } else {
        format!("fisheye pairs of {name}")
    }
}

/// Table 1 of the paper for one dataset: repeatability, illumination and viewpoint, NMS 4 and 8.
pub(crate) fn repeatability_table(dataset: &str, label: &str, results: &[ResultRecord]) -> String {
    let title =
        format!("Table 1 — detector repeatability, {label} ({}, k = 300)", size_of(results, "repeatability"));
    let columns: Vec<crate::report::Column> = [("illum.", "illumination"), ("viewp.", "viewpoint")]
        .iter()
        .flat_map(|&(h, subset)| {
            [4, 8].map(|nms| col(dataset, &format!("{h} NMS={nms}"), subset, "repeatability", nms))
        })
        .collect();
    crate::report::markdown_table(&title, results, &columns)
}

/// The embedded sample set, built once into the cache.
pub(crate) fn sample_paths(seed: u64, progress: &dyn Progress) -> Result<datasets::samples::SamplePaths> {
    let root = datasets::samples::default_root();
    progress.note(&format!(
        "no dataset given: using the embedded sample data in {}",
        crate::report::shown_path(&root)
    ));
    Ok(datasets::samples::ensure(&root, &datasets::samples::SampleConfig::new(seed))?.0)
}

/// A protocol's values the metrics can use, checked before anything is evaluated (each error
/// names the value and what was expected): ε finite and > 0; for each table (`name`, `[W, H]`, its
/// NMS sides, k) sides of at least 8 px, NMS sides ≥ 1, k ≥ 1, and a `border` that leaves pixels
/// inside the image (`2·border < min(W, H)`) — otherwise every number would come from no point.
pub(crate) fn check_protocol(
    eps: f64,
    border: u32,
    tables: &[(&str, [u32; 2], &[u32], usize)],
) -> Result<()> {
    anyhow::ensure!(eps.is_finite() && eps > 0.0, "ε = {eps} px: expected a finite distance > 0");
    for &(name, size, nms, k) in tables {
        let side = size[0].min(size[1]);
        anyhow::ensure!(side >= 8, "{name}: the size {}×{} is below 8 px", size[0], size[1]);
        anyhow::ensure!(
            2 * u64::from(border) < u64::from(side),
            "{name}: a border of {border} px leaves no pixel of the {}×{} images (expected a border below {} px)",
            size[0],
            size[1],
            side.div_ceil(2)
        );
        anyhow::ensure!(
            !nms.is_empty() && nms.iter().all(|&n| n >= 1),
            "{name}: NMS sides {nms:?}: expected each ≥ 1"
        );
        anyhow::ensure!(k >= 1, "{name}: k = 0 keeps no point; expected k ≥ 1");
    }
    Ok(())
}

#[cfg(test)]
mod protocol_tests {
    use super::*;

    #[test]
    fn protocols_whose_numbers_could_not_mean_anything_are_refused() {
        let ok = |eps, border, size, nms: &[u32], k| check_protocol(eps, border, &[("t", size, nms, k)]);
        assert!(ok(3.0, 4, [320, 240], &[4, 8], 300).is_ok());
        assert!(ok(3.0, 119, [320, 240], &[4], 300).is_ok());
        let err = |r: Result<()>| r.unwrap_err().to_string();
        assert!(err(ok(3.0, 120, [320, 240], &[4], 300)).contains("border of 120 px leaves no pixel"));
        assert!(err(ok(f64::NAN, 4, [320, 240], &[4], 300)).contains("ε"));
        assert!(err(ok(0.0, 4, [320, 240], &[4], 300)).contains("ε"));
        assert!(err(ok(3.0, 4, [320, 240], &[0], 300)).contains("NMS"));
        assert!(err(ok(3.0, 4, [320, 240], &[4], 0)).contains("k = 0"));
        assert!(err(ok(3.0, 0, [4, 240], &[4], 1)).contains("below 8 px"));
    }
}

#[cfg(test)]
mod mask_tests {
    use super::*;
    use keypoints::{Detector, KeypointMask};

    /// Points on a diagonal, best first: `(i, i)` with score `1 − i/100`.
    struct Diagonal;
    impl Detector for Diagonal {
        fn name(&self) -> &str {
            "diagonal"
        }
        fn has_descriptors(&self) -> bool {
            false
        }
        fn detect(&self, _: &GrayImage, _: u32, k: usize) -> Result<Detections> {
            let points: Vec<[f32; 2]> = (0..40).map(|i| [i as f32, i as f32]).take(k).collect();
            let scores = (0..points.len()).map(|i| 1.0 - i as f32 / 100.0).collect();
            Ok(Detections { points, scores, descriptors: None })
        }
    }

    #[test]
    fn a_pairs_mask_leaves_every_allowed_point_to_the_metric() {
        let method =
            Method::Detector { name: "diagonal".into(), detector: Box::new(Diagonal), network: None };
        // the mask forbids the top-left quarter: the best (small-i) points are masked out
        let mask = GrayImage::from_fn(40, 40, |x, y| image::Luma([if x < 20 && y < 20 { 0 } else { 255 }]));
        let pair = |mask: Option<GrayImage>| EvalPair {
            name: "p".into(),
            subset: Subset::Viewpoint,
            image_a: GrayImage::new(40, 40),
            image_b: GrayImage::new(40, 40),
            key_a: "a".into(),
            key_b: "b".into(),
            mapping: Box::new(
                warp_lut::Homography::new(
                    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    [40, 40],
                    [40, 40],
                )
                .unwrap(),
            ),
            mask: mask.map(|m| std::sync::Arc::new(KeypointMask::new(m))),
            zones: None,
            clusters: vec![],
        };
        let plain = pair(None).detect(&method, false, 4, 4).unwrap();
        let xs: Vec<f32> = plain.points.iter().map(|p| p[0]).collect();
        assert_eq!(xs, (4..36).map(|i| i as f32).collect::<Vec<_>>(), "the border rule alone, no top k");
        let masked = pair(Some(mask)).detect(&method, true, 4, 4).unwrap();
        let xs: Vec<f32> = masked.points.iter().map(|p| p[0]).collect();
        assert_eq!(xs, (20..36).map(|i| i as f32).collect::<Vec<_>>(), "every allowed point, best first");
    }

    /// The protocol's order: each image's points are filtered to the shared view, then cut to the
    /// top k. A shifts by (−20, −20) into B, so A's shared points are those with i ≥ 20 and B's
    /// those with j < 20; the best points of both images (small i) lie where A is not shared.
    #[test]
    fn repeatability_keeps_the_top_k_of_the_shared_view_not_of_the_image() {
        let method =
            Method::Detector { name: "diagonal".into(), detector: Box::new(Diagonal), network: None };
        let shift = [[1.0, 0.0, -20.0], [0.0, 1.0, -20.0], [0.0, 0.0, 1.0]];
        let p = EvalPair {
            name: "p".into(),
            subset: Subset::Viewpoint,
            image_a: GrayImage::new(40, 40),
            image_b: GrayImage::new(40, 40),
            key_a: "a".into(),
            key_b: "b".into(),
            mapping: Box::new(warp_lut::Homography::new(shift, [40, 40], [40, 40]).unwrap()),
            mask: None,
            zones: None,
            clusters: vec![],
        };
        let task = Task {
            dataset: "test",
            label: "test",
            measure: Measure::Repeatability,
            nms: &[4],
            k: 5,
            border: 4,
            eps: 1.0,
            figures: 0,
        };
        let (a, b) = (p.detect(&method, false, 4, 4).unwrap(), p.detect(&method, true, 4, 4).unwrap());
        let PairValues::Rep(r, _) = measure(&task, &a, &b, &p).unwrap() else { panic!("repeatability") };
        // By hand: A keeps i = 20..24 (in B: (0,0)…(4,4)), B keeps j = 4..8; only (4,4) meets
        // within 1 px, once from each side: 2 / 10. Cutting to the top 5 first would have left A
        // with i = 4..8, none of them shared: n1 = 0 and a repeatability of 0.
        assert_eq!((r.n1, r.n2, r.count1, r.count2), (5, 5, 1, 1));
        assert_eq!(r.repeatability, Some(0.2));
    }
}
