//! `eval-pose`: relative pose from two fisheye views of one rendered scene, a benchmark beyond the
//! paper (`docs/protocol.md`). Every method detects on both pictures of a pose pair
//! ([`datasets::fisheye_set::pose_pairs`]: real parallax and occlusion, the true R, t and depth),
//! matches by mutual nearest neighbours of its descriptors, and the project's essential-matrix
//! RANSAC on the keypoints' bearings ([`metrics::two_view::relative_pose`]) gives R and t; the
//! errors are measured as the feature-matching literature does ([`metrics::pose`]).

use crate::data_used::DataUsed;
use crate::engine::{col, Clock, Outcome, Session};
use crate::method::{Method, Methods};
use crate::progress::Execution;
use crate::report::{markdown_table, shown_path, BenchReport, PairRecord, ResultRecord};
use anyhow::{Context, Result};
use datasets::fisheye_set::pose_pairs::{self, PairKind, PosePair, PosePairConfig, PosePairSet};
use datasets::fisheye_set::{photos::PhotoConfig, FisheyeSetConfig, Split};
use fisheye_camera::Camera;
use image::{GrayImage, Rgb, RgbImage};
use keypoints::{Detections, KeypointMask};
use metrics::matching::{match_descriptors, MatchRule};
use metrics::pose::{auc_share, counterpart_correct, epipolar_correct, median, pose_auc, PoseError};
use metrics::two_view::{relative_pose, BearingPair, Degeneracy};
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// One per-pair column of the pose table: its metric name's value for a pair, if it has one.
type PairColumn = fn(&PairResult) -> Option<f64>;

/// The key of the records (`report.json` `dataset`).
pub const DATASET: &str = "pose";
/// The reference row: the true correspondences of a pixel grid, rounded to pixels.
pub const REFERENCE: &str = "ground-truth";

/// The pose protocol: the pairs, the detection (NMS, k, border), the RANSAC threshold and the
/// thresholds of the metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseProtocol {
    /// Motion pairs (one camera, two poses) and rig pairs (two cameras of a rig).
    pub motion_pairs: usize,
    pub rig_pairs: usize,
    /// Side of the square pictures, pixels.
    pub side: u32,
    pub nms: u32,
    pub k: usize,
    /// Points within this many pixels of the image edge are dropped, for every method alike.
    pub border: u32,
    /// Keypoints lie inside each camera's lens, eroded by this many pixels (the dark surround and
    /// its edge give no ground truth, and every method finds "corners" on the circle).
    pub lens_erode: u32,
    /// RANSAC inlier threshold: the angle of a bearing to its epipolar plane, degrees.
    pub ransac_deg: f64,
    /// A match is correct for the epipolar precision when its angular error under the *true*
    /// essential matrix is at most this, degrees.
    pub precision_deg: f64,
    /// A match is correct for the depth precision when it lies within this many pixels of the true
    /// counterpart (`< eps`).
    pub eps: f64,
    /// Pose-AUC thresholds, degrees.
    pub auc_deg: [f64; 3],
    /// Grid step of the reference row's pixels, pixels.
    pub reference_step: u32,
    /// The fisheye set's seed (scenes, poses) and RANSAC's sampling seed.
    pub seed: u64,
    /// Match figures per method and kind of pair.
    pub figures: usize,
}

impl Default for PoseProtocol {
    fn default() -> Self {
        PoseProtocol {
            motion_pairs: 100,
            rig_pairs: 50,
            side: 512,
            nms: 4,
            k: 1000,
            border: crate::DEFAULT_BORDER,
            lens_erode: 4,
            ransac_deg: 0.5,
            precision_deg: 1.0,
            eps: metrics::DEFAULT_EPS,
            auc_deg: [5.0, 10.0, 20.0],
            reference_step: 16,
            seed: 0,
            figures: 1,
        }
    }
}

/// Where the pairs are and what textures them.
#[derive(Clone, Debug, Default)]
pub struct PoseInputs {
    /// The pose-pair folder (built there on first use); `None`: `<cache>/pose-pairs`.
    pub pairs_dir: Option<PathBuf>,
    /// Procedural textures only (no photographs; tests).
    pub procedural: bool,
    /// Never install the wallpaper packages (use what is installed).
    pub no_install: bool,
}

impl PoseInputs {
    /// The pair set's configuration for `p`.
    pub fn config(&self, p: &PoseProtocol) -> PosePairConfig {
        let photos = if self.procedural {
            PhotoConfig::none()
        } else {
            PhotoConfig { install: !self.no_install, ..PhotoConfig::default() }
        };
        PosePairConfig {
            set: FisheyeSetConfig { seed: p.seed, photos, ..FisheyeSetConfig::default() },
            side: p.side,
            motion: p.motion_pairs,
            rig: p.rig_pairs,
        }
    }
}

/// One pair, loaded.
struct Loaded {
    pair: PosePair,
    image_a: GrayImage,
    image_b: GrayImage,
    key_a: String,
    key_b: String,
    mask_a: Arc<KeypointMask>,
    mask_b: Arc<KeypointMask>,
}

/// The opened pairs: the set, its pictures and the lens masks.
pub struct PoseData {
    pub inputs: PoseInputs,
    pub set: PosePairSet,
    pairs: Vec<Loaded>,
}

impl PoseData {
    /// Build (or reuse) the pairs of `protocol` and read their pictures.
    pub fn open(inputs: &PoseInputs, protocol: &PoseProtocol) -> Result<PoseData> {
        let root = inputs.pairs_dir.clone().unwrap_or_else(pose_pairs::default_root);
        let (set, _) = pose_pairs::ensure(&root, &inputs.config(protocol))?;
        // one mask per camera (the set shares each camera between its views)
        let mut masks: Vec<(Arc<fisheye_camera::FisheyeCamera>, Arc<KeypointMask>)> = Vec::new();
        let mut mask_of = |v: &pose_pairs::View| -> Arc<KeypointMask> {
            if let Some((_, m)) = masks.iter().find(|(c, _)| Arc::ptr_eq(c, &v.camera)) {
                return m.clone();
            }
            let m = Arc::new(KeypointMask::new(v.lens_mask(protocol.lens_erode)));
            masks.push((v.camera.clone(), m.clone()));
            m
        };
        let views: Vec<_> = set.pairs.iter().map(|p| (mask_of(&p.a), mask_of(&p.b))).collect();
        let stem =
            |p: &std::path::Path| p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let pairs = set
            .pairs
            .par_iter()
            .zip(views)
            .map(|(p, (mask_a, mask_b))| {
                let read = |f: &std::path::Path| -> Result<GrayImage> {
                    Ok(datasets::image_file::open(f)?.to_luma8())
                };
                Ok(Loaded {
                    image_a: read(&p.a.image)?,
                    image_b: read(&p.b.image)?,
                    key_a: stem(&p.a.image),
                    key_b: stem(&p.b.image),
                    mask_a,
                    mask_b,
                    pair: p.clone(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(PoseData { inputs: inputs.clone(), set, pairs })
    }

    /// The image keys and sizes, for [`Methods::check_features`].
    fn keys(&self) -> Vec<(String, [u32; 2])> {
        self.pairs
            .iter()
            .flat_map(|l| {
                [(l.key_a.clone(), l.image_a.dimensions()), (l.key_b.clone(), l.image_b.dimensions())]
            })
            .map(|(k, (w, h))| (k, [w, h]))
            .collect()
    }
}

/// What one pair gave one method.
struct PairResult {
    matches: usize,
    inliers: usize,
    error: PoseError,
    /// Share of the matches within [`PoseProtocol::precision_deg`] of the true epipolar planes.
    precision_epipolar: Option<f64>,
    /// Share of the matches (those whose point of A shows a surface) within ε of the true counterpart.
    precision_depth: Option<f64>,
    degeneracy: Option<Degeneracy>,
    /// Why no pose was estimated.
    failure: Option<String>,
    /// For a figure: the matched points and whether each is epipolar-correct.
    lines: Vec<([f32; 2], [f32; 2], bool)>,
}

/// The bearings of matched points, the relative pose and every metric of one pair.
fn measure(l: &Loaded, pa: &[[f64; 2]], pb: &[[f64; 2]], p: &PoseProtocol) -> PairResult {
    let pair = &l.pair;
    // the matches whose points both have a bearing (inside the lens masks, they all do)
    let (index, bearings): (Vec<usize>, Vec<BearingPair>) = (0..pa.len())
        .filter_map(|i| Some((i, (pair.a.camera.unproject(pa[i])?, pair.b.camera.unproject(pb[i])?))))
        .unzip();
    let t_dir = pair.translation_direction();
    let correct = epipolar_correct(&pair.rotation, &t_dir, &bearings, p.precision_deg);
    let mut epi = vec![false; pa.len()];
    for (&i, &c) in index.iter().zip(&correct) {
        epi[i] = c;
    }
    let precision_epipolar =
        (!bearings.is_empty()).then(|| correct.iter().filter(|&&c| c).count() as f64 / bearings.len() as f64);
    let gt = pair.ground_truth();
    let truth: Vec<Option<Option<[f64; 2]>>> = pa
        .iter()
        .map(|&x| gt.point(false, x).map(|xa| gt.seen_from_b(&(pair.rotation * xa + pair.translation))))
        .collect();
    let (good, counted) = counterpart_correct(&truth, pb, p.eps);
    let precision_depth = (counted > 0).then(|| good as f64 / counted as f64);
    let params = metrics::verify::essential_params(p.ransac_deg);
    let params = metrics::RansacParams { seed: p.seed, ..params };
    let (error, inliers, degeneracy, failure) = match relative_pose(&bearings, &params) {
        Ok(est) => (
            PoseError::of(&est.rotation, est.translation.as_ref(), &pair.rotation, &t_dir),
            est.inlier_count(),
            Some(est.degeneracy),
            None,
        ),
        Err(e) => (PoseError::FAILED, 0, None, Some(format!("{e:#}"))),
    };
    let lines = (0..pa.len())
        .map(|i| ([pa[i][0] as f32, pa[i][1] as f32], [pb[i][0] as f32, pb[i][1] as f32], epi[i]))
        .collect();
    PairResult {
        matches: pa.len(),
        inliers,
        error,
        precision_epipolar,
        precision_depth,
        degeneracy,
        failure,
        lines,
    }
}

/// `method` on one picture: every point it finds at least `border` px inside the image, the top k
/// of those inside the lens mask.
fn detect(
    method: &Method,
    image: &GrayImage,
    key: &str,
    mask: &KeypointMask,
    p: &PoseProtocol,
) -> Result<Detections> {
    let all = method.detect(image, key, p.nms, usize::MAX, p.border)?;
    Ok(mask.keep(&all, p.k))
}

/// One method on one pair: detect, mutual nearest-neighbour matching, the pose.
fn method_pair(method: &Method, l: &Loaded, p: &PoseProtocol) -> Result<(PairResult, Duration)> {
    let t0 = Instant::now();
    let a = detect(method, &l.image_a, &l.key_a, &l.mask_a, p)?;
    let b = detect(method, &l.image_b, &l.key_b, &l.mask_b, p)?;
    let t_det = t0.elapsed();
    let (pa, pb) = match (&a.descriptors, &b.descriptors) {
        (Some(da), Some(db)) => {
            let matches = match_descriptors(da, db, &MatchRule { mutual: true, ratio: None })
                .with_context(|| format!("matching {} on pair {}", method.name(), l.pair.name))?;
            let point = |d: &Detections, i: usize| [d.points[i][0] as f64, d.points[i][1] as f64];
            matches.iter().map(|m| (point(&a, m.a), point(&b, m.b))).unzip()
        }
        _ => (vec![], vec![]),
    };
    Ok((measure(l, &pa, &pb, p), t_det))
}

/// The reference: A's pixels on a grid of `reference_step` px, each with its true counterpart in
/// B rounded to the nearest pixel (as an integer-pixel detector with perfect matching would have it).
fn reference_pair(l: &Loaded, p: &PoseProtocol) -> PairResult {
    let gt = l.pair.ground_truth();
    let [w, h] = l.pair.a.camera.size();
    let step = p.reference_step.max(1);
    let (mut pa, mut pb) = (Vec::new(), Vec::new());
    for y in (step / 2..h).step_by(step as usize) {
        for x in (step / 2..w).step_by(step as usize) {
            let px = [x as f64, y as f64];
            if !l.mask_a.allows([x as f32, y as f32]) {
                continue;
            }
            if let Some(q) = gt.counterpart(px) {
                let q = [(q[0] + 0.5).floor(), (q[1] + 0.5).floor()];
                if l.mask_b.allows([q[0] as f32, q[1] as f32]) {
                    pa.push(px);
                    pb.push(q);
                }
            }
        }
    }
    measure(l, &pa, &pb, p)
}

/// Aggregate one method's pair results per kind of pair into records.
fn aggregate(out: &mut Outcome, name: &str, data: &PoseData, per: &[PairResult], p: &PoseProtocol) {
    let size = [p.side, p.side];
    for kind in PairKind::ALL {
        let idx: Vec<usize> = (0..data.pairs.len()).filter(|&i| data.pairs[i].pair.kind == kind).collect();
        if idx.is_empty() {
            continue;
        }
        let subset = kind.as_str();
        let record = |metric: &str, n: usize, value: Option<f64>| ResultRecord {
            method: name.into(),
            dataset: DATASET.into(),
            subset: subset.into(),
            metric: metric.into(),
            nms: p.nms,
            k: p.k,
            size,
            pairs: n,
            value: value.unwrap_or(f64::NAN),
        };
        let n = idx.len();
        let errors: Vec<f64> = idx.iter().map(|&i| per[i].error.max_deg()).collect();
        for (t, auc) in p.auc_deg.iter().zip(pose_auc(&errors, &p.auc_deg)) {
            out.results.push(record(&auc_metric(*t), n, Some(auc)));
        }
        let rot: Vec<f64> = idx.iter().map(|&i| per[i].error.rotation_deg).collect();
        let tra: Vec<f64> = idx.iter().map(|&i| per[i].error.translation_deg).collect();
        out.results.push(record("rotation_error_median", n, median(&rot)));
        out.results.push(record("translation_error_median", n, median(&tra)));
        let columns: [(&str, PairColumn); 5] = [
            ("precision_epipolar", |r| r.precision_epipolar),
            ("precision_depth", |r| r.precision_depth),
            ("inliers", |r| Some(r.inliers as f64)),
            ("matches", |r| Some(r.matches as f64)),
            ("failures", |r| Some(r.error.max_deg().is_infinite() as u8 as f64)),
        ];
        for (metric, f) in columns {
            let v: Vec<f64> = idx.iter().filter_map(|&i| f(&per[i])).collect();
            out.results.push(record(metric, v.len(), metrics::mean(v.iter().copied())));
        }
        for &i in &idx {
            let r = &per[i];
            let pair_record = |metric: &str, value: Option<f64>| PairRecord {
                method: name.into(),
                dataset: DATASET.into(),
                subset: subset.into(),
                pair: data.pairs[i].pair.name.clone(),
                metric: metric.into(),
                nms: p.nms,
                k: p.k,
                value,
            };
            for t in &p.auc_deg {
                out.per_pair.push(pair_record(&auc_metric(*t), Some(auc_share(r.error.max_deg(), *t))));
            }
            let finite = |v: f64| v.is_finite().then_some(v);
            out.per_pair.push(pair_record("pose_error_deg", finite(r.error.max_deg())));
            out.per_pair.push(pair_record("rotation_error_deg", finite(r.error.rotation_deg)));
            out.per_pair.push(pair_record("translation_error_deg", finite(r.error.translation_deg)));
            out.per_pair.push(pair_record("precision_epipolar", r.precision_epipolar));
            out.per_pair.push(pair_record("precision_depth", r.precision_depth));
            out.per_pair.push(pair_record("inliers", Some(r.inliers as f64)));
            out.per_pair.push(pair_record("matches", Some(r.matches as f64)));
        }
    }
}

/// The record name of the pose AUC at `t` degrees: `AUC@5`.
fn auc_metric(t: f64) -> String {
    format!("AUC@{t}")
}

/// The figure of one pair: the mutual matches, green where they agree with the true epipolar
/// geometry, with the estimate's errors.
fn figure(name: &str, l: &Loaded, r: &PairResult, p: &PoseProtocol) -> Result<RgbImage> {
    let grey = Rgb([230, 230, 230]);
    let good = r.lines.iter().filter(|x| x.2).count();
    let estimate = match &r.failure {
        Some(why) => format!("no pose: {why}"),
        None => format!(
            "rotation error {:.2}°, translation direction error {:.2}°, {} RANSAC inliers{}",
            r.error.rotation_deg,
            r.error.translation_deg,
            r.inliers,
            match r.degeneracy {
                Some(Degeneracy::PureRotation) => " (reported a pure rotation: no translation)",
                Some(Degeneracy::Planar) => " (reported a planar scene)",
                _ => "",
            }
        ),
    };
    let caption = [
        (
            format!("{name} on {} ({} pair, NMS {}, top {})", l.pair.name, l.pair.kind.as_str(), p.nms, p.k),
            grey,
        ),
        (format!("{} mutual nearest-neighbour matches", r.lines.len()), grey),
        (estimate, grey),
        (
            format!("green: {good} within {}° of the true epipolar planes", p.precision_deg),
            keypoints::draw::GREEN,
        ),
        (format!("red: {} further", r.lines.len() - good), keypoints::draw::RED),
    ];
    let img = keypoints::draw::match_figure(&l.image_a, &l.image_b, &r.lines);
    figures::with_caption(&img, &caption)
}

fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

/// Evaluate one method (or the reference, `None`) on every pair.
fn run_method(
    method: Option<&Method>,
    data: &PoseData,
    p: &PoseProtocol,
    clock: &Mutex<Clock>,
    exec: &Execution,
) -> Result<Vec<PairResult>> {
    let name = method.map_or(REFERENCE, Method::name);
    exec.progress.start(&format!("{} {name} pose", data.set.name), data.pairs.len() as u64);
    let per: Vec<Result<PairResult>> = data
        .pairs
        .par_iter()
        .map(|l| {
            let t0 = Instant::now();
            let (r, t_det) = match method {
                Some(m) => method_pair(m, l, p)?,
                None => (reference_pair(l, p), Duration::ZERO),
            };
            if method.is_some() {
                clock.lock().expect("clock lock").add(name, t_det, t0.elapsed(), 2);
            }
            exec.progress.advance();
            Ok(r)
        })
        .collect();
    exec.progress.finish();
    per.into_iter().collect()
}

/// Run the pose benchmark: every method with descriptors, and the reference row.
pub fn eval_pose(
    protocol: &PoseProtocol,
    methods: &Methods,
    data: &PoseData,
    exec: &Execution,
) -> Result<BenchReport> {
    let session = Session::start();
    let p = protocol;
    methods.check_features(&data.keys())?;
    let pool = exec.pool()?;
    let files: Vec<PathBuf> =
        data.pairs.iter().flat_map(|l| [l.pair.a.image.clone(), l.pair.b.image.clone()]).collect();
    let images_dir = data.set.root.join("images");
    let (outcome, used, skipped) = pool.install(|| -> Result<(Outcome, DataUsed, Vec<String>)> {
        let available = data.set.available.values().sum::<usize>() * 2;
        let used = DataUsed::scan(&data.set.name, &images_dir, available, &files);
        if let Some(w) = &used.warning {
            exec.progress.note(&format!("warning: {w}"));
        }
        let mut out = Outcome::default();
        let mut skipped = Vec::new();
        for method in methods.iter() {
            if !method.has_descriptors() {
                skipped.push(method.name().to_string());
                exec.progress.note(&format!("{}: no descriptors, nothing to match: left out", method.name()));
                continue;
            }
            let per = run_method(Some(method), data, p, &session.clock, exec)?;
            aggregate(&mut out, method.name(), data, &per, p);
            for kind in PairKind::ALL {
                for (l, r) in data.pairs.iter().zip(&per).filter(|(l, _)| l.pair.kind == kind).take(p.figures)
                {
                    let file = format!("matches_{}_{}.png", sanitize(method.name()), sanitize(&l.pair.name));
                    out.figures.push((file, figure(method.name(), l, r, p)?));
                }
            }
        }
        let per = run_method(None, data, p, &session.clock, exec)?;
        aggregate(&mut out, REFERENCE, data, &per, p);
        out.clusters = data.pairs.iter().map(|l| (l.pair.name.clone(), l.pair.photos.clone())).collect();
        Ok((out, used, skipped))
    })?;
    let camera =
        |cam: &fisheye_camera::FisheyeCamera| fisheye_camera::io::camera_to_json(cam, &Default::default());
    let first_of = |kind: PairKind| data.pairs.iter().find(|l| l.pair.kind == kind);
    let (mount_r, mount_c) = pose_pairs::rig_mount();
    let config = serde_json::json!({
        "pairs": data.set.root,
        "data": {
            "name": data.set.name,
            "path": data.set.root,
            "count": data.pairs.len(),
            "manifest_sha256": data.set.manifest_sha256,
        },
        "data_split": Split::Test.description(),
        "photographs": data.set.photos.len(),
        "motion_pairs": data.pairs.iter().filter(|l| l.pair.kind == PairKind::Motion).count(),
        "rig_pairs": data.pairs.iter().filter(|l| l.pair.kind == PairKind::Rig).count(),
        "size": [p.side, p.side],
        "cameras": {
            "main": first_of(PairKind::Motion).or(first_of(PairKind::Rig)).map(|l| camera(&l.pair.a.camera)).transpose()?,
            "rig": first_of(PairKind::Rig).map(|l| camera(&l.pair.b.camera)).transpose()?,
        },
        "rig_mount": {
            "rotation": (0..3).map(|i| (0..3).map(|j| mount_r[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "centre_m": [mount_c[0], mount_c[1], mount_c[2]],
        },
        "motion": {
            "baseline_m": pose_pairs::BASELINE_M,
            "max_rotation_deg": pose_pairs::MAX_ROTATION_DEG,
            "min_covisible": pose_pairs::MIN_COVISIBLE,
        },
        "methods": methods.specs(),
        "left_out": skipped,
        "networks": methods.networks(),
        "subpixel": methods.subpixel_record(),
        "nms": p.nms,
        "k": p.k,
        "border": p.border,
        "lens_erode": p.lens_erode,
        "matching": "mutual nearest neighbours of the descriptors (L2; Hamming for binary)",
        "ransac": {
            "model": "essential matrix on bearings (five-point, angular error, Levenberg–Marquardt refinement)",
            "threshold_deg": p.ransac_deg,
            "confidence": metrics::verify::essential_params(p.ransac_deg).confidence,
            "max_iters": metrics::verify::essential_params(p.ransac_deg).max_iters,
            "seed": p.seed,
        },
        "auc_deg": p.auc_deg,
        "precision_deg": p.precision_deg,
        "eps": p.eps,
        "reference_step": p.reference_step,
        "seed": p.seed,
    });
    let opening = opening(&used, data, p);
    let threads = pool.current_num_threads();
    let mut report =
        session.report("eval-pose", false, used, &opening, config, vec![outcome], threads, pose_tables);
    report.report.sample_data = true;
    Ok(report)
}

/// The opening of `report.md`: the data, the pairs, how a pose is estimated, what each table measures.
fn opening(used: &DataUsed, data: &PoseData, p: &PoseProtocol) -> String {
    let count = |k: PairKind| data.pairs.iter().filter(|l| l.pair.kind == k).count();
    let (m, r) = (count(PairKind::Motion), count(PairKind::Rig));
    let main = data.pairs.first().map(|l| l.pair.a.camera.model().title()).unwrap_or("?");
    let field = |v: Option<&pose_pairs::View>| {
        v.map(|v| 2.0 * v.lens_theta.unwrap_or(v.camera.theta_max()).min(v.camera.theta_max()).to_degrees())
    };
    let main_field = field(data.pairs.first().map(|l| &l.pair.a)).unwrap_or(f64::NAN);
    let rig_field = field(data.pairs.iter().find(|l| l.pair.kind == PairKind::Rig).map(|l| &l.pair.b))
        .unwrap_or(2.0 * pose_pairs::RIG_LENS_THETA_DEG);
    let photos = match data.set.photos.len() {
        0 => "procedural textures only (no photographs)".to_string(),
        n => format!(
            "the {n} photographs of the fisheye set's test split — its {} — and procedural textures",
            Split::Test.description()
        ),
    };
    format!(
        "**What was measured.** Relative pose between two fisheye views of one rendered 3-D scene, with real \
         parallax and occlusion — not a warp of one image. Each pair is a random scene (a street canyon, an \
         open square or a room; surfaces textured with {photos}; scene seeds of their own, so no pair shows a \
         scene of the test split's pictures) ray-cast twice at {s}×{s}: {m} *motion* pairs — one camera (the fisheye \
         set's {main} camera, {main_field:.0}° of field) at a random pose and again after a motion of {b0}–{b1} m in any \
         horizontal direction, turned by up to {rot}° — and {r} *rig* pairs — that camera and a second one of \
         another lens model (Kannala–Brandt, {rig_field:.0}°), mounted {rig_b:.2} m away, turned {yaw}° right and {pitch}° \
         down, at the same instant. A second pose is kept only where the camera stays in free space and sees \
         at least {cov:.0} % of what the first sees. The ground truth is the renderer's geometry: the true R \
         and t of the two renderings, and the surface every pixel shows.\n\n\
         Every method keeps its k = {k} best points (NMS {nms}) inside each lens (eroded by {erode} px), \
         matches them by mutual nearest neighbours of its descriptors (L2; Hamming for binary ones), and the \
         project's essential-matrix RANSAC on the keypoints' bearings (five-point samples, an inlier within \
         {ransac}° of its epipolar plane in both views, Levenberg–Marquardt refinement, R and t with the \
         cheirality check) estimates the pose. The tables give the **pose AUC** at 5°, 10° and 20° — the area \
         under the curve of the share of pairs whose pose error (the larger of the rotation error and the \
         translation-direction error) is below a threshold, up to that threshold, as SuperGlue and LoFTR \
         compute it; a failed estimate counts as an infinite error — the median errors, the **precision** of \
         the matches (by the true epipolar geometry on the sphere, and by the true counterpart from depth), \
         and the RANSAC inliers. The last table is a reference: the true correspondences of a pixel grid, \
         rounded to pixels, through the same estimation.\n\n\
         Pairs used: {m} motion and {r} rig pairs of `{name}` ({path}; pairs.json sha256 {sha}), {n} pictures: {list}.",
        s = p.side,
        b0 = pose_pairs::BASELINE_M[0],
        b1 = pose_pairs::BASELINE_M[1],
        rot = pose_pairs::MAX_ROTATION_DEG,
        rig_b = pose_pairs::RIG_CENTRE_M.iter().map(|c| c * c).sum::<f64>().sqrt(),
        yaw = pose_pairs::RIG_YAW_DEG,
        pitch = pose_pairs::RIG_PITCH_DEG,
        cov = 100.0 * pose_pairs::MIN_COVISIBLE,
        k = p.k,
        nms = p.nms,
        erode = p.lens_erode,
        ransac = p.ransac_deg,
        name = used.name,
        path = shown_path(&data.set.root),
        sha = data.set.manifest_sha256,
        n = used.images.len(),
        list = crate::data_used::image_list(&used.images),
    )
}

/// The definitions printed under the tables.
const POSE_DEFINITIONS: &str = "*AUC@T*: the pose error of a pair is max(rotation error, translation-direction \
error) in degrees (the rotation error is the angle of R_est·R_trueᵀ; the translation error the angle between the \
estimated and the true directions, folded to [0°, 90°] as SuperGlue and LoFTR do, since an essential matrix fixes \
t up to sign); pairs without an estimate, or whose estimate is a pure rotation (no t), have an infinite error. AUC@T \
is the area under the recall curve (share of pairs with error below e) from 0 to T, over T, the curve joining the \
sorted errors by straight lines (the literature's `error_auc`). *Median rot./transl. error*: over all n pairs, \
failures as ∞ (so ∞ when more than half fail). *Precision (epipolar)*: the share of a pair's mutual matches whose \
bearings lie within the precision threshold of the true epipolar planes in both views, averaged over the pairs with \
matches. *Precision (depth)*: the share of the matches whose point of A shows a surface (not the sky) that lie within \
ε of that point's true counterpart in B — a point B does not see (occluded) makes its match wrong. *Inliers*, \
*matches*: per pair, averaged. *Failed*: the share of pairs without a pose (too few matches, no model, or a pure \
rotation).";

fn pose_tables(results: &[ResultRecord], config: &serde_json::Value) -> String {
    let columns = |subset: &str| -> Vec<crate::report::Column> {
        let mut c: Vec<_> = config["auc_deg"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|t| t.as_f64())
            .map(|t| {
                col(
                    DATASET,
                    &format!("AUC@{t}°"),
                    subset,
                    &auc_metric(t),
                    config["nms"].as_u64().unwrap_or(0) as u32,
                )
            })
            .collect();
        let nms = config["nms"].as_u64().unwrap_or(0) as u32;
        for (h, m) in [
            ("median rot. error (°)", "rotation_error_median"),
            ("median transl. error (°)", "translation_error_median"),
            ("precision (epipolar)", "precision_epipolar"),
            ("precision (depth)", "precision_depth"),
            ("inliers", "inliers"),
            ("matches", "matches"),
            ("failed", "failures"),
        ] {
            c.push(col(DATASET, h, subset, m, nms));
        }
        c
    };
    let (methods, reference): (Vec<ResultRecord>, Vec<ResultRecord>) =
        results.iter().cloned().partition(|r| r.method != REFERENCE);
    let size = format!("{}×{}", config["size"][0], config["size"][1]);
    let rule = format!(
        "NMS = {}, k = {}; RANSAC {}°, precision {}° and ε = {} px",
        config["nms"], config["k"], config["ransac"]["threshold_deg"], config["precision_deg"], config["eps"]
    );
    let mut md = String::new();
    for (i, (subset, what)) in [
        ("motion", "motion pairs (one camera, two poses)"),
        ("rig", "rig pairs (two cameras of a rig, one instant)"),
    ]
    .iter()
    .enumerate()
    {
        if !methods.iter().any(|r| r.subset == *subset) {
            continue;
        }
        md.push_str(&markdown_table(
            &format!("Table {} — relative pose, {what}, {size} ({rule})", i + 1),
            &methods,
            &columns(subset),
        ));
        md.push('\n');
    }
    let mut ref_columns = Vec::new();
    for subset in ["motion", "rig"] {
        for mut c in columns(subset) {
            if ["AUC@5", "AUC@20", "rotation_error_median", "translation_error_median", "inliers"]
                .iter()
                .any(|m| c.metric == *m)
            {
                c.header = format!("{subset}: {}", c.header);
                ref_columns.push(c);
            }
        }
    }
    md.push_str(&markdown_table(
        &format!(
            "Reference — the true correspondences of a {}-px grid of A's pixels, rounded to pixels, same estimation",
            config["reference_step"]
        ),
        &reference,
        &ref_columns,
    ));
    md.push_str(&format!("\n{POSE_DEFINITIONS}\n"));
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(method: &str, subset: &str, metric: &str, value: f64) -> ResultRecord {
        ResultRecord {
            method: method.into(),
            dataset: DATASET.into(),
            subset: subset.into(),
            metric: metric.into(),
            nms: 4,
            k: 1000,
            size: [512, 512],
            pairs: 40,
            value,
        }
    }

    #[test]
    fn tables_show_both_kinds_bold_the_best_and_keep_the_reference_apart() {
        let config = serde_json::json!({
            "auc_deg": [5.0, 10.0, 20.0], "nms": 4, "k": 1000, "size": [512, 512],
            "ransac": {"threshold_deg": 0.5}, "precision_deg": 1.0, "eps": 3.0, "reference_step": 16,
        });
        let r = vec![
            rec("sift", "motion", "AUC@5", 0.2),
            rec("orb", "motion", "AUC@5", 0.1),
            rec("sift", "motion", "rotation_error_median", 2.0),
            rec("orb", "motion", "rotation_error_median", f64::INFINITY),
            rec("sift", "motion", "failures", 0.1),
            rec("orb", "motion", "failures", 0.3),
            rec("sift", "rig", "AUC@5", 0.05),
            rec(REFERENCE, "motion", "AUC@5", 0.99),
        ];
        let md = pose_tables(&r, &config);
        let t1 =
            md.split("### ").find(|t| t.starts_with("Table 1 — relative pose, motion pairs")).expect("{md}");
        assert!(t1.contains("| method | AUC@5° | AUC@10° | AUC@20° | median rot. error (°) |"), "{t1}");
        assert!(t1.contains("| sift | **0.200** | – | – | **2.000** |"), "lower errors are better: {t1}");
        assert!(t1.contains("| orb | 0.100 | – | – | ∞ |"), "{t1}");
        assert!(t1.contains("**0.100** |\n"), "fewer failures are better: {t1}");
        assert!(!t1.contains(REFERENCE), "the reference is not a competitor: {t1}");
        assert!(md.contains("### Table 2 — relative pose, rig pairs"), "{md}");
        let reference = md.split("### ").find(|t| t.starts_with("Reference")).expect("reference table");
        assert!(reference.contains("| ground-truth | **0.990** |"), "{reference}");
        assert!(md.contains("*AUC@T*") && md.contains("folded"), "{md}");
    }
}
