//! Matching on image files (`fsp match`): two images, or a sequence of frames whose consecutive
//! frames are matched, each frame detected once ([`crate::detect`]'s batched detection), with
//! descriptor matching, optional RANSAC verification with a verdict, and one JSON, npz and figure
//! per pair.
//!
//! Keypoints are always reported in the pixels of the input image (`docs/conventions.md` §1). With a
//! camera they also become bearings (`Camera::unproject`), and `Verify::Essential` fits an essential
//! matrix to them (`metrics::two_view`); every verified pair gets a verdict
//! (`metrics::verify::VerdictRule`, `docs/conventions.md` §9).

use crate::detect::NewFolders;
use crate::detect::{check_images, check_prefix, detect_all, expand_images, stem, with_ext};
use crate::detect::{Detected, DetectorOptions, ImageTime};
use anyhow::{bail, ensure, Context, Result};
use benchmarks::Progress;
use fisheye_camera::{Camera, FisheyeCamera};
use image::Rgb;
use keypoints::npz::{NpyArray, NpyData};
use metrics::two_view::Degeneracy;
use metrics::verify::{FittedModel, Verdict, Verification};
/// How a job verifies its matches (`MatchJob::verify`) and when a verification supports its
/// geometry (`MatchJob::verdict`).
pub use metrics::verify::{VerdictRule, Verify};
use serde::Serialize;
use std::path::{Path, PathBuf};
use superpoint_net::{Precision, SuperPointDetector};

/// One matching run (`fsp match`).
#[derive(Clone, Debug)]
pub struct MatchJob {
    /// The two images, A then B; or a sequence — a folder of frames, or more than two images —
    /// whose consecutive frames are matched (1–2, 2–3, …), `detector.batch` frames per forward
    /// pass, each frame detected once.
    pub images: Vec<PathBuf>,
    /// The network and its decoding.
    pub detector: DetectorOptions,
    /// Output prefix for two images: writes OUT.json (summary and every match), OUT.npz
    /// (`keypoints_a` N×2, `keypoints_b` M×2, `matches` K×2 indices into them, `distances` K,
    /// `inliers` K as 0/1) and OUT.png (A and B side by side, inliers green, outliers red, with a
    /// legend). For a sequence a folder: OUT/A--B.{json,npz,png} per consecutive pair A, B (by
    /// stem) and OUT/sequence.csv (one line per pair: keypoints, matches, inliers).
    pub out: PathBuf,
    /// Keep only cross-checked matches (each the other's nearest neighbour); `false` keeps every
    /// point of A's nearest neighbour.
    pub mutual: bool,
    /// Lowe's ratio test: keep a match only when its descriptor distance is below R times the
    /// distance to the second-nearest point of B (e.g. 0.8). `None`: no ratio test.
    pub ratio: Option<f32>,
    /// Geometric verification by RANSAC: none, homography (planar scenes, pure rotation),
    /// fundamental (general scenes; on fisheye pixels only approximate — allow a larger `ransac_px`)
    /// or essential (on the bearings of `camera`: exact for any lens).
    pub verify: Verify,
    /// RANSAC inlier threshold in pixels (reprojection error for a homography, Sampson distance for
    /// a fundamental matrix).
    pub ransac_px: f64,
    /// RANSAC inlier threshold in degrees for the essential matrix: the angle between a bearing
    /// and the epipolar plane of its match (the larger of the two views').
    pub ransac_deg: f64,
    /// The camera of image A (any camera file `fisheye_camera::load_camera` reads), of the input
    /// images' size: keypoints also become bearings (written to OUT.npz), and `Verify::Essential`
    /// uses them. Required by `Verify::Essential`.
    pub camera: Option<PathBuf>,
    /// The camera of image B when it differs from A's (two images only).
    pub camera_b: Option<PathBuf>,
    /// When a verified pair supports its geometry (inliers, ratio, NFA).
    pub verdict: VerdictRule,
    /// Fail when a verified pair is unsupported — after writing every output, naming the pairs.
    pub require_supported: bool,
    /// Draw at most this many match lines in OUT.png (evenly spread over the matches; all are
    /// written to OUT.json and OUT.npz).
    pub max_lines: usize,
}

/// One match in `match`'s JSON: `[index in A, index in B, descriptor distance, inlier, [x_a, y_a], [x_b, y_b]]`.
type MatchRow = (usize, usize, f32, bool, [f32; 2], [f32; 2]);

#[derive(Serialize)]
struct MatchJson<'a> {
    images: [String; 2],
    weights: String,
    precision: Precision,
    sizes: [[u32; 2]; 2],
    keypoints: [usize; 2],
    /// Whether the keypoints were refined to sub-pixel positions (`DetectorOptions::subpixel`).
    subpixel: bool,
    mutual: bool,
    ratio: Option<f32>,
    verify: &'static str,
    ransac_px: Option<f64>,
    ransac_deg: Option<f64>,
    cameras: Option<[String; 2]>,
    /// Where the pair's time went, in seconds.
    time: PairTime,
    inliers: usize,
    model: Option<ModelJson>,
    verdict: Option<&'a Verdict>,
    matches: Vec<MatchRow>,
}

/// The fitted model in `match`'s JSON.
#[derive(Serialize)]
struct ModelJson {
    /// homography, fundamental or essential
    kind: &'static str,
    /// H (pixels A → B), F (`x_bᵀ F x_a = 0`, pixels) or E (`b_bᵀ E b_a = 0`, bearings), row-major.
    matrix: [[f64; 3]; 3],
    threshold: f64,
    threshold_unit: &'static str,
    /// Essential: `X_b = R·X_a + t`.
    rotation: Option<[[f64; 3]; 3]>,
    /// Essential: unit direction; null for a pure rotation.
    translation: Option<[f64; 3]>,
    /// Essential: none, pure_rotation or planar.
    degeneracy: Option<Degeneracy>,
    /// Essential: share of the inliers triangulated in front of both cameras.
    in_front: Option<f64>,
    /// Essential: shares of the inliers a rotation and a homography explain.
    rotation_share: Option<f64>,
    homography_share: Option<f64>,
}

impl ModelJson {
    fn new(v: &Verification) -> Option<ModelJson> {
        let m = v.model.as_ref()?;
        let kind = v.verify.as_str();
        let base = ModelJson {
            kind,
            matrix: m.matrix(),
            threshold: v.threshold,
            threshold_unit: v.verify.unit().unwrap_or(""),
            rotation: None,
            translation: None,
            degeneracy: None,
            in_front: None,
            rotation_share: None,
            homography_share: None,
        };
        Some(match m {
            FittedModel::Essential(p) => ModelJson {
                rotation: Some(metrics::verify::rows(&p.rotation)),
                translation: p.translation.map(|t| [t[0], t[1], t[2]]),
                degeneracy: Some(p.degeneracy),
                in_front: p.in_front,
                rotation_share: Some(p.rotation_share),
                homography_share: Some(p.homography_share),
                ..base
            },
            _ => base,
        })
    }
}

/// What one matched pair amounted to.
#[derive(Clone, Debug, PartialEq)]
pub struct PairSummary {
    pub images: [PathBuf; 2],
    pub keypoints: [usize; 2],
    pub matches: usize,
    pub inliers: usize,
    /// The verdict (`None` without verification): supported or not.
    pub supported: Option<bool>,
    /// The verdict's reason.
    pub verdict: Option<String>,
    /// The pair's output prefix (PREFIX.{json,npz,png}).
    pub output: PathBuf,
    /// Where the pair's time went.
    pub time: PairTime,
}

/// Where a matched pair's time went, in seconds: each image's detection (`crate::detect::ImageTime`;
/// a frame of a sequence is detected once, and its time is given with both of its pairs) and the
/// matching with its geometric verification.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PairTime {
    pub detect: [ImageTime; 2],
    pub match_s: f64,
}

/// What a matching run wrote.
#[derive(Clone, Debug)]
pub struct MatchSummary {
    /// The frames matched (two for a pair).
    pub frames: usize,
    /// A sequence (a folder, or more than two images): outputs in the `out` folder, with
    /// `sequence.csv`; else the one pair's outputs at the `out` prefix.
    pub sequence: bool,
    /// Each consecutive pair, in order.
    pub pairs: Vec<PairSummary>,
    /// The precision the network computed in (`docs/precision.md`).
    pub precision: Precision,
}

/// Match `job.images` — two images, or consecutive frames of a sequence — and write each pair's
/// outputs (and a sequence's `sequence.csv`). Every destination is checked, and every image
/// decoded, before the first output is written; a failed sequence removes the output folder it
/// made; `progress` gets one phase `match` over the frames.
///
/// With `job.require_supported`, a run with an unsupported pair fails after writing everything.
pub fn match_images(job: &MatchJob, progress: &dyn Progress) -> Result<MatchSummary> {
    check_verification(job)?;
    let paths = expand_images(&job.images)?;
    ensure!(
        paths.len() >= 2,
        "match needs two images (give --image twice) or a sequence (a folder of frames); got {} image",
        paths.len()
    );
    let sequence = paths.len() > 2 || job.images.iter().any(|p| p.is_dir());
    ensure!(
        !(sequence && job.camera_b.is_some()),
        "a sequence of frames has one camera: give --camera only (--camera-b is for two images)"
    );
    let load = |p: &Path| fisheye_camera::load_camera(p).with_context(|| format!("camera {}", p.display()));
    let cameras = match (&job.camera, &job.camera_b) {
        (Some(a), b) => {
            let ca = load(a)?;
            let cb = match b {
                Some(b) => load(b)?,
                None => ca.clone(),
            };
            let names = [a.display().to_string(), b.as_ref().unwrap_or(a).display().to_string()];
            Some(Cameras { models: [ca, cb], names })
        }
        (None, Some(_)) => bail!("--camera-b needs --camera (the camera of image A)"),
        (None, None) => None,
    };
    let d = job.detector.build_detector()?;
    let weights = job.detector.weights()?;
    ensure!(
        keypoints::Detector::has_descriptors(&d),
        "{} has no descriptor head (MagicPoint): cannot match",
        weights.display()
    );
    // every image is decoded before the first output is written
    check_images(&paths)?;
    let mut made = NewFolders::default();
    let prefixes: Vec<PathBuf> = if sequence {
        datasets::robotcar::ensure_distinct_stems(&paths)?;
        made.create(&job.out)?;
        paths.windows(2).map(|w| job.out.join(format!("{}--{}", stem(&w[0]), stem(&w[1])))).collect()
    } else {
        check_prefix(&job.out)?;
        vec![job.out.clone()]
    };
    let csv_path = job.out.join("sequence.csv");
    for prefix in &prefixes {
        for ext in ["json", "npz", "png"] {
            atomic_file::check_destination(&with_ext(prefix, ext))?;
        }
    }
    if sequence {
        atomic_file::check_destination(&csv_path)?;
    }
    let (mut prev, mut rows): (Option<Detected>, Vec<PairSummary>) = (None, Vec::new());
    detect_all(&d, &paths, &job.detector, progress, "match", |cur| {
        if let Some(p) = prev.take() {
            rows.push(match_pair(&d, job, &weights, cameras.as_ref(), &p, &cur, &prefixes[rows.len()])?);
        }
        prev = Some(cur);
        Ok(())
    })?;
    if sequence {
        let mut csv =
            String::from("image_a,image_b,keypoints_a,keypoints_b,matches,inliers,output,supported\n");
        for r in &rows {
            csv.push_str(&format!(
                "{},{},{},{},{},{},{},{}\n",
                r.images[0].display(),
                r.images[1].display(),
                r.keypoints[0],
                r.keypoints[1],
                r.matches,
                r.inliers,
                r.output.display(),
                r.supported.map_or(String::new(), |s| s.to_string())
            ));
        }
        atomic_file::write_bytes(&csv_path, csv.as_bytes())?;
    }
    // everything is written: an unsupported pair below fails the run but keeps its outputs
    made.keep();
    if job.require_supported {
        let bad: Vec<String> = rows
            .iter()
            .filter(|r| r.supported == Some(false))
            .map(|r| {
                format!(
                    "{} – {}: {}",
                    r.images[0].display(),
                    r.images[1].display(),
                    r.verdict.as_deref().unwrap_or("unsupported")
                )
            })
            .collect();
        ensure!(
            bad.is_empty(),
            "{} of {} pairs do not support their geometry (--verify {}: at least {} inliers, ratio ≥ {}, \
             NFA ≤ {}); every output is written:\n  {}",
            bad.len(),
            rows.len(),
            job.verify.as_str(),
            job.verdict.min_inliers,
            job.verdict.min_ratio,
            job.verdict.max_nfa,
            bad.join("\n  ")
        );
    }
    Ok(MatchSummary { frames: paths.len(), sequence, pairs: rows, precision: d.precision() })
}

/// The cameras of A and B, and their files' names.
struct Cameras {
    models: [FisheyeCamera; 2],
    names: [String; 2],
}

/// The verification settings are consistent: thresholds in range, a camera for the essential
/// matrix, a verification to judge when support is required.
fn check_verification(job: &MatchJob) -> Result<()> {
    job.pair_rule().check(job.camera.is_some())?;
    ensure!(
        !job.require_supported || job.verify != Verify::None,
        "a required verdict (--min-inliers) needs a geometric check (--verify homography|fundamental|essential)"
    );
    Ok(())
}

/// How the keypoints of two images are matched and verified: the part of a [`MatchJob`] about one
/// pair, without its files (what [`match_pair_of`] takes).
#[derive(Clone, Debug, PartialEq)]
pub struct PairRule {
    /// [`MatchJob::mutual`].
    pub mutual: bool,
    /// [`MatchJob::ratio`].
    pub ratio: Option<f32>,
    /// [`MatchJob::verify`].
    pub verify: Verify,
    /// [`MatchJob::ransac_px`] (pixels).
    pub ransac_px: f64,
    /// [`MatchJob::ransac_deg`] (degrees).
    pub ransac_deg: f64,
    /// [`MatchJob::verdict`].
    pub verdict: VerdictRule,
}

impl Default for PairRule {
    /// `fsp match`'s defaults: mutual matches, no ratio test, no verification, 3 px, 0.5°, the
    /// default verdict rule.
    fn default() -> Self {
        PairRule {
            mutual: true,
            ratio: None,
            verify: Verify::None,
            ransac_px: 3.0,
            ransac_deg: 0.5,
            verdict: VerdictRule::default(),
        }
    }
}

impl MatchJob {
    /// The job's rule for each pair.
    pub fn pair_rule(&self) -> PairRule {
        PairRule {
            mutual: self.mutual,
            ratio: self.ratio,
            verify: self.verify,
            ransac_px: self.ransac_px,
            ransac_deg: self.ransac_deg,
            verdict: self.verdict,
        }
    }
}

impl PairRule {
    /// The settings are consistent: thresholds in range, a camera (`camera`: one is given) for the
    /// essential matrix, a verdict rule in range. Errors name the value.
    pub fn check(&self, camera: bool) -> Result<()> {
        let job = self;
        if let Some(r) = job.ratio {
            ensure!(
                r.is_finite() && r > 0.0 && r <= 1.0,
                "ratio test {r}: expected a ratio in (0, 1] (0 keeps no match, above 1 tests nothing)"
            );
        }
        ensure!(
            job.ransac_px.is_finite() && job.ransac_px > 0.0,
            "the RANSAC threshold {} px must be a positive number",
            job.ransac_px
        );
        ensure!(
            job.ransac_deg.is_finite() && job.ransac_deg > 0.0 && job.ransac_deg < 90.0,
            "the RANSAC threshold {}° must be in (0°, 90°)",
            job.ransac_deg
        );
        ensure!(
            job.verify != Verify::Essential || camera,
            "--verify essential works on bearings: give the camera (--camera CAM, and --camera-b for a second one)"
        );
        let r = &job.verdict;
        ensure!(
            r.min_ratio.is_finite()
                && (0.0..=1.0).contains(&r.min_ratio)
                && r.max_nfa.is_finite()
                && r.max_nfa > 0.0,
            "verdict rule {r:?}: the ratio must be in [0, 1] and the NFA bound positive"
        );
        Ok(())
    }
}

/// Grey levels a keypoint's 9×9 window must span for its matches to count as evidence in the
/// verdict (`docs/conventions.md` §9): more than detection asks of a keypoint
/// (`keypoints::contrast::MIN_CONTRAST`), so that nearly flat regions — the black surround of a
/// fisheye's image circle, its noise — carry none, whatever the network finds there.
pub const MIN_TEXTURE_RANGE: u8 = 4;

/// For each point: whether the window around it spans at least [`MIN_TEXTURE_RANGE`]
/// (`keypoints::contrast::has_contrast`).
fn on_texture(img: &image::GrayImage, points: &[[f32; 2]]) -> Vec<bool> {
    points.iter().map(|&p| keypoints::contrast::has_contrast(img, p, MIN_TEXTURE_RANGE)).collect()
}

/// Bearings of `points` (`None` outside the camera's valid field), after checking that the camera
/// is of the image's size.
fn bearings(
    camera: &FisheyeCamera,
    name: &str,
    points: &[[f32; 2]],
    image: &dyn std::fmt::Display,
    size: [u32; 2],
) -> Result<Vec<Option<[f64; 3]>>> {
    ensure!(
        camera.size() == size,
        "camera {name} is for {}×{} images, {image} is {}×{}",
        camera.size()[0],
        camera.size()[1],
        size[0],
        size[1]
    );
    Ok(points.iter().map(|p| camera.unproject([p[0] as f64, p[1] as f64])).collect())
}

/// One image of a pair to match: its keypoints (with descriptors), the 8-bit grey image they were
/// detected on (its texture decides which matches count as evidence) and, for bearings, its camera
/// with the camera file's name; `name` names the image in errors.
#[derive(Clone, Copy)]
pub struct PairImage<'a> {
    pub name: &'a dyn std::fmt::Display,
    pub grey: &'a image::GrayImage,
    pub detections: &'a keypoints::Detections,
    pub camera: Option<(&'a FisheyeCamera, &'a str)>,
}

/// What matching one pair computes, before anything is written: the descriptor matches (indices
/// into A's and B's keypoints, descriptor distance), their verification (inlier mask, fitted model,
/// verdict) and, when both images have a camera, every keypoint's unit bearing (`None` outside the
/// camera's valid field), A's then B's.
#[derive(Clone, Debug)]
pub struct PairMatches {
    pub matches: Vec<metrics::matching::Match>,
    pub verification: Verification,
    pub bearings: Option<[Vec<Option<[f64; 3]>>; 2]>,
}

/// Match `a` to `b` under `rule` ([`PairRule::check`]ed by the caller): descriptor matching, then
/// the verification — on the bearings by an essential matrix for [`Verify::Essential`] (both images
/// need a camera of their size), else on pixels; only matches whose two keypoints lie on image
/// texture ([`MIN_TEXTURE_RANGE`]) count as the verdict's evidence. What `match` computes for each
/// pair it writes.
pub fn match_pair_of(rule: &PairRule, a: PairImage<'_>, b: PairImage<'_>) -> Result<PairMatches> {
    let (da, db) = (a.detections, b.detections);
    let (Some(qa), Some(qb)) = (&da.descriptors, &db.descriptors) else { bail!("no descriptors") };
    let matching = metrics::matching::MatchRule { mutual: rule.mutual, ratio: rule.ratio };
    let matches = metrics::matching::match_descriptors(qa, qb, &matching)?;
    let size = |i: &image::GrayImage| -> [u32; 2] { i.dimensions().into() };
    let rays = match (a.camera, b.camera) {
        (Some((ca, na)), Some((cb, nb))) => Some([
            bearings(ca, na, &da.points, a.name, size(a.grey))?,
            bearings(cb, nb, &db.points, b.name, size(b.grey))?,
        ]),
        _ => None,
    };
    ensure!(
        rule.verify != Verify::Essential || rays.is_some(),
        "--verify essential works on bearings: give the camera (--camera CAM, and --camera-b for a second one)"
    );
    // a match is evidence only when both keypoints lie on image texture
    let (ta, tb) = (on_texture(a.grey, &da.points), on_texture(b.grey, &db.points));
    let evidence: Vec<bool> = matches.iter().map(|m| ta[m.a] && tb[m.b]).collect();
    let verification = match (&rays, rule.verify) {
        (Some([ra, rb]), Verify::Essential) => metrics::verify::verify_bearings(
            ra,
            rb,
            &matches,
            rule.ransac_deg,
            &rule.verdict,
            Some(&evidence),
        ),
        _ => metrics::verify::verify_pixels(
            &da.points,
            &db.points,
            &matches,
            rule.verify,
            rule.ransac_px,
            &rule.verdict,
            Some(&evidence),
        ),
    };
    Ok(PairMatches { matches, verification, bearings: rays })
}

/// Match `a` to `b` under `job`'s rule and verification and write PREFIX.{json,npz,png}; every
/// output is computed before the first is written.
fn match_pair(
    d: &SuperPointDetector,
    job: &MatchJob,
    weights: &Path,
    cameras: Option<&Cameras>,
    a: &Detected,
    b: &Detected,
    prefix: &Path,
) -> Result<PairSummary> {
    let (ia, ib, da, db) = (&a.input, &b.input, &a.det, &b.det);
    let (name_a, name_b) = (a.path.display(), b.path.display());
    let [ca, cb] = match cameras {
        Some(c) => [Some((&c.models[0], c.names[0].as_str())), Some((&c.models[1], c.names[1].as_str()))],
        None => [None, None],
    };
    let start = std::time::Instant::now();
    let found = match_pair_of(
        &job.pair_rule(),
        PairImage { name: &name_a, grey: &ia.grey, detections: da, camera: ca },
        PairImage { name: &name_b, grey: &ib.grey, detections: db, camera: cb },
    )?;
    let PairMatches { matches, verification, bearings: rays } = found;
    let time = PairTime { detect: [a.time, b.time], match_s: start.elapsed().as_secs_f64() };
    let inliers = &verification.inliers;
    let n_in = verification.inlier_count();
    let verdict = verification.verdict.as_ref();
    // everything is computed before the first file is written
    let name = stem(weights);
    let json = MatchJson {
        images: [a.path.display().to_string(), b.path.display().to_string()],
        weights: weights.display().to_string(),
        precision: d.precision(),
        sizes: [ia.grey.dimensions().into(), ib.grey.dimensions().into()],
        keypoints: [da.len(), db.len()],
        subpixel: job.detector.subpixel,
        mutual: job.mutual,
        ratio: job.ratio,
        verify: job.verify.as_str(),
        ransac_px: matches!(job.verify, Verify::Homography | Verify::Fundamental).then_some(job.ransac_px),
        ransac_deg: (job.verify == Verify::Essential).then_some(job.ransac_deg),
        cameras: cameras.map(|c| c.names.clone()),
        time,
        inliers: n_in,
        model: ModelJson::new(&verification),
        verdict,
        matches: matches
            .iter()
            .zip(inliers)
            .map(|(m, &ok)| (m.a, m.b, m.distance, ok, da.points[m.a], db.points[m.b]))
            .collect(),
    };
    let json = serde_json::to_vec(&json)?;
    let flat = |p: &[[f32; 2]]| NpyData::F32(p.iter().flatten().copied().collect());
    let arrays = vec![
        ("keypoints_a", NpyArray::new(vec![da.len(), 2], flat(&da.points))?),
        ("keypoints_b", NpyArray::new(vec![db.len(), 2], flat(&db.points))?),
        (
            "matches",
            NpyArray::new(
                vec![matches.len(), 2],
                NpyData::I64(matches.iter().flat_map(|m| [m.a as i64, m.b as i64]).collect()),
            )?,
        ),
        (
            "distances",
            NpyArray::new(vec![matches.len()], NpyData::F32(matches.iter().map(|m| m.distance).collect()))?,
        ),
        (
            "inliers",
            NpyArray::new(vec![matches.len()], NpyData::U8(inliers.iter().map(|&x| x as u8).collect()))?,
        ),
    ];
    let mut arrays = arrays;
    let mat =
        |m: [[f64; 3]; 3]| NpyArray::new(vec![3, 3], NpyData::F64(m.iter().flatten().copied().collect()));
    if job.verify != Verify::None {
        arrays.push(("threshold", NpyArray::new(vec![], NpyData::F64(vec![verification.threshold]))?));
        arrays.push((
            "supported",
            NpyArray::new(vec![], NpyData::U8(vec![verdict.is_some_and(|v| v.supported) as u8]))?,
        ));
    }
    if let Some(m) = &verification.model {
        arrays.push(("model", mat(m.matrix())?));
        if let FittedModel::Essential(p) = m {
            arrays.push(("rotation", mat(metrics::verify::rows(&p.rotation))?));
            if let Some(t) = p.translation {
                arrays.push(("translation", NpyArray::new(vec![3], NpyData::F64(vec![t[0], t[1], t[2]]))?));
            }
        }
    }
    if let Some([ra, rb]) = &rays {
        for (name, r) in [("bearings_a", ra), ("bearings_b", rb)] {
            let flat = r.iter().flat_map(|v| v.unwrap_or([f64::NAN; 3])).collect();
            arrays.push((name, NpyArray::new(vec![r.len(), 3], NpyData::F64(flat))?));
        }
    }
    let step = matches.len().div_ceil(job.max_lines.max(1)).max(1);
    let drawn: Vec<([f32; 2], [f32; 2], bool)> = matches
        .iter()
        .zip(inliers)
        .step_by(step)
        .take(job.max_lines)
        .map(|(m, &ok)| (da.points[m.a], db.points[m.b], ok))
        .collect();
    let figure = keypoints::draw::match_figure(&ia.grey, &ib.grey, &drawn);
    let ratio_text = job.ratio.map(|r| format!(", ratio < {r}")).unwrap_or_default();
    let mutual_text = if job.mutual { "mutual" } else { "one-way" };
    let verify_text = match job.verify {
        Verify::None => "no geometric check".to_string(),
        Verify::Essential => format!("essential RANSAC {}°", job.ransac_deg),
        v => format!("{} RANSAC {} px", v.as_str(), job.ransac_px),
    };
    let share = if matches.is_empty() { 0.0 } else { 100.0 * n_in as f64 / matches.len() as f64 };
    let caption = vec![
        (
            format!(
                "{name}: {} / {} keypoints, {} {mutual_text} matches{ratio_text}",
                da.len(),
                db.len(),
                matches.len()
            ),
            Rgb([230, 230, 230]),
        ),
        (format!("green: {n_in} inliers ({share:.0} %), {verify_text}"), keypoints::draw::GREEN),
        (
            format!(
                "red: {} outliers; {} of {} matches drawn",
                matches.len() - n_in,
                drawn.len(),
                matches.len()
            ),
            keypoints::draw::RED,
        ),
    ];
    let mut caption = caption;
    if let Some(v) = verdict {
        caption
            .push((v.reason.clone(), if v.supported { keypoints::draw::GREEN } else { Rgb([240, 170, 40]) }));
    }
    let figure = figures::with_caption(&figure, &caption)?;
    let (json_path, npz_path, png_path) =
        (with_ext(prefix, "json"), with_ext(prefix, "npz"), with_ext(prefix, "png"));
    keypoints::npz::write_npz(&npz_path, &arrays, true)?;
    atomic_file::write_bytes(&json_path, &json)
        .with_context(|| format!("writing {}", json_path.display()))?;
    atomic_file::write_png(&png_path, &figure)?;
    Ok(PairSummary {
        images: [a.path.clone(), b.path.clone()],
        keypoints: [da.len(), db.len()],
        matches: matches.len(),
        inliers: n_in,
        supported: verdict.map(|v| v.supported),
        verdict: verdict.map(|v| v.reason.clone()),
        output: prefix.to_path_buf(),
        time,
    })
}

#[cfg(test)]
mod tests {
    use crate::detect::{detect_images, with_ext, DetectJob, DetectorOptions};
    use crate::matching::{match_images, MatchJob};
    use benchmarks::Quiet;
    use image::GrayImage;
    use std::path::{Path, PathBuf};
    use superpoint_net::{ComputeChoice, DeviceChoice, LayoutChoice};

    fn options(weights: PathBuf, size: Option<[u32; 2]>) -> DetectorOptions {
        DetectorOptions {
            weights: Some(weights),
            size,
            nms: 4,
            k: 30,
            layout: LayoutChoice::Auto,
            compute: ComputeChoice { device: DeviceChoice::Cpu, precision: Default::default() },
            threshold: 0.0,
            border: 4,
            maxpool_nms: false,
            subpixel: false,
            crop: false,
            mask: None,
            batch: 2,
            max_memory: Default::default(),
        }
    }

    #[test]
    fn detect_and_match_end_to_end() {
        let dir = tempfile::tempdir().unwrap();
        let weights = dir.path().join("w.safetensors");
        superpoint_net::tch::manual_seed(5);
        let net = superpoint_net::SuperPointNet::new(
            superpoint_net::Arch::superpoint(superpoint_net::Layout::Rpautrat),
            superpoint_net::tch::Device::Cpu,
        );
        net.save(&weights).unwrap();
        let img = GrayImage::from_fn(61, 43, |x, y| image::Luma([((x * 7 + y * 13 + x * y) % 256) as u8]));
        let img_path = dir.path().join("a.png");
        img.save(&img_path).unwrap();
        let out = dir.path().join("res");
        for size in [None, Some([40, 32])] {
            let job = DetectJob {
                detector: options(weights.clone(), size),
                images: vec![img_path.clone()],
                out: out.clone(),
                dense: true,
                viz: Some(dir.path().join("viz.png")),
            };
            let summary = detect_images(&job, &Quiet).unwrap();
            assert!(summary.single);
            assert_eq!(summary.outputs[0].npz, dir.path().join("res.npz"));
            let arrays = keypoints::npz::read_npz(&dir.path().join("res.npz")).unwrap();
            let get = |n: &str| &arrays.iter().find(|(k, _)| k == n).unwrap().1;
            let n = get("scores").shape[0];
            assert!(n > 0 && n <= 30);
            assert_eq!(summary.keypoints, n);
            assert_eq!(get("keypoints").shape, vec![n, 2]);
            assert_eq!(get("descriptors").shape, vec![n, 256]);
            let [w, h] = size.unwrap_or([61, 43]);
            assert_eq!(get("prob").shape, vec![h as usize, w as usize]);
            assert_eq!(get("desc").shape, vec![256, h.div_ceil(8) as usize, w.div_ceil(8) as usize]);
            let json: serde_json::Value =
                serde_json::from_slice(&std::fs::read(dir.path().join("res.json")).unwrap()).unwrap();
            assert_eq!(json["keypoints"].as_array().unwrap().len(), n);
            assert_eq!(json["size"], serde_json::json!([61, 43]));
            // keypoints are in input pixels even when the network saw 40×32
            for p in json["keypoints"].as_array().unwrap() {
                let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
                assert!((-0.5..60.5).contains(&x) && (-0.5..42.5).contains(&y));
            }
            let viz = datasets::image_file::open(&dir.path().join("viz.png")).unwrap().to_rgb8();
            // the image, then a caption strip of two lines (image and model, keypoint count)
            assert_eq!(viz.dimensions(), (61, 43 + 2 * figures::caption_line_height() + 6));
            let caption_ink = (43..viz.height()).flat_map(|y| (0..61).map(move |x| (x, y)));
            assert!(
                caption_ink.filter(|&(x, y)| viz.get_pixel(x, y)[1] > 150).count() > 20,
                "the caption is written"
            );
        }
        // a mask over the right half: every keypoint in the left half, still the top k of those
        let mask_path = dir.path().join("mask.png");
        GrayImage::from_fn(61, 43, |x, _| image::Luma([if x < 30 { 255 } else { 0 }]))
            .save(&mask_path)
            .unwrap();
        let masked = |mask: &Path, out: &str| DetectJob {
            detector: DetectorOptions {
                mask: Some(datasets::mask_source::MaskSource::File(mask.to_path_buf())),
                ..options(weights.clone(), None)
            },
            images: vec![img_path.clone()],
            out: dir.path().join(out),
            dense: false,
            viz: None,
        };
        detect_images(&masked(&mask_path, "masked"), &Quiet).unwrap();
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("masked.json")).unwrap()).unwrap();
        let pts = json["keypoints"].as_array().unwrap();
        assert_eq!(pts.len(), 30, "the mask leaves more than k candidates: k are kept");
        assert!(pts.iter().all(|p| p[0].as_f64().unwrap().round() < 30.0), "{pts:?}");
        let small = dir.path().join("small.png");
        GrayImage::from_pixel(20, 20, image::Luma([255])).save(&small).unwrap();
        let e = format!("{:#}", detect_images(&masked(&small, "bad"), &Quiet).unwrap_err());
        assert!(e.contains("small.png") && e.contains("20×20") && e.contains("61×43"), "{e}");
        assert!(!dir.path().join("bad.json").exists());
        let job = |images: Vec<PathBuf>, out: &str, verify: metrics::verify::Verify| MatchJob {
            detector: options(weights.clone(), None),
            images,
            out: dir.path().join(out),
            mutual: true,
            ratio: None,
            verify,
            ransac_px: 3.0,
            ransac_deg: 0.5,
            camera: None,
            camera_b: None,
            verdict: Default::default(),
            require_supported: false,
            max_lines: 300,
        };
        // an image matched with itself: every keypoint with itself, all inliers of the identity
        let summary = match_images(
            &job(vec![img_path.clone(), img_path.clone()], "m.png", metrics::verify::Verify::Homography),
            &Quiet,
        )
        .unwrap();
        assert!(!summary.sequence && summary.frames == 2 && summary.pairs.len() == 1);
        let fig = datasets::image_file::open(&dir.path().join("m.png")).unwrap();
        assert_eq!(fig.width(), 122);
        assert!(fig.height() > 43, "the legend strip is below the pair");
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("m.json")).unwrap()).unwrap();
        let matches = json["matches"].as_array().unwrap();
        assert!(!matches.is_empty());
        assert_eq!(json["inliers"].as_u64().unwrap() as usize, matches.len());
        assert_eq!(summary.pairs[0].matches, matches.len());
        assert!(matches.iter().all(|m| m[0] == m[1] && m[3] == true));
        let arrays = keypoints::npz::read_npz(&dir.path().join("m.npz")).unwrap();
        let names: Vec<&str> = arrays.iter().map(|(n, _)| n.as_str()).collect();
        for n in ["keypoints_a", "keypoints_b", "matches", "distances", "inliers"] {
            assert!(names.contains(&n), "{n} missing from m.npz: {names:?}");
        }
        let bad = job(vec![img_path.clone()], "x.png", metrics::verify::Verify::None);
        let e = match_images(&bad, &Quiet).unwrap_err().to_string();
        assert!(e.contains("two images") && e.contains("got 1"), "{e}");

        // a folder of frames: detected in batches (two sizes: the batch splits), one output per
        // image; matched as a sequence of consecutive pairs with a summary table
        let frames = dir.path().join("frames");
        std::fs::create_dir(&frames).unwrap();
        for (k, (w, h)) in [(61, 43), (61, 43), (48, 40)].into_iter().enumerate() {
            let f = GrayImage::from_fn(w, h, |x, y| {
                image::Luma([((x * (7 + k as u32) + y * 13 + x * y) % 256) as u8])
            });
            f.save(frames.join(format!("{k}.png"))).unwrap();
        }
        let many = dir.path().join("many");
        let viz = dir.path().join("many-viz");
        let job_many = DetectJob {
            detector: options(weights.clone(), None),
            images: vec![frames.clone()],
            out: many.clone(),
            dense: false,
            viz: Some(viz.clone()),
        };
        let summary = detect_images(&job_many, &Quiet).unwrap();
        assert!(!summary.single && summary.outputs.len() == 3);
        for k in 0..3 {
            let alone = dir.path().join(format!("alone{k}"));
            let one = DetectJob {
                detector: options(weights.clone(), None),
                images: vec![frames.join(format!("{k}.png"))],
                out: alone.clone(),
                dense: false,
                viz: None,
            };
            detect_images(&one, &Quiet).unwrap();
            let read =
                |p: PathBuf| serde_json::from_slice::<serde_json::Value>(&std::fs::read(p).unwrap()).unwrap();
            let (batched, single) = (read(many.join(format!("{k}.json"))), read(with_ext(&alone, "json")));
            // batched convolutions may differ from single ones in the last bits: near-ties can
            // swap places, the keypoints found are the same
            let points = |v: &serde_json::Value| -> std::collections::BTreeSet<String> {
                v["keypoints"].as_array().unwrap().iter().map(|p| p.to_string()).collect()
            };
            let (pb, ps) = (points(&batched), points(&single));
            assert!(
                pb.intersection(&ps).count() + 2 >= ps.len().max(pb.len()),
                "frame {k}: batched {pb:?} alone {ps:?}"
            );
            assert!(viz.join(format!("{k}.png")).is_file());
        }
        let seq = dir.path().join("seq");
        let summary =
            match_images(&job(vec![frames.clone()], "seq", metrics::verify::Verify::None), &Quiet).unwrap();
        assert!(summary.sequence && summary.frames == 3 && summary.pairs.len() == 2);
        for pair in ["0--1", "1--2"] {
            for ext in ["json", "npz", "png"] {
                assert!(seq.join(format!("{pair}.{ext}")).is_file(), "{pair}.{ext}");
            }
        }
        let csv = std::fs::read_to_string(seq.join("sequence.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        assert!(
            csv.lines().nth(1).unwrap().contains("0.png") && csv.lines().nth(1).unwrap().contains("1.png")
        );

        // two images of one name would write one output: refused before anything is written
        let other = dir.path().join("other");
        std::fs::create_dir(&other).unwrap();
        std::fs::copy(frames.join("0.png"), other.join("0.png")).unwrap();
        let clash = dir.path().join("clash");
        let e = format!(
            "{:#}",
            match_images(
                &job(vec![frames.clone(), other.clone()], "clash", metrics::verify::Verify::None),
                &Quiet
            )
            .unwrap_err()
        );
        assert!(e.contains("share the name"), "{e}");
        assert!(!clash.exists());
    }

    /// A texture of random grey rectangles and discs on a ramp, `size × size`.
    fn texture(seed: u64, size: u32) -> GrayImage {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut img = GrayImage::from_fn(size, size, |x, y| image::Luma([((x + 2 * y) % 200) as u8 + 20]));
        let s = size as i64;
        for _ in 0..220 {
            let (cx, cy, r) = (rng.random_range(0..s), rng.random_range(0..s), rng.random_range(3..18i64));
            let v: u8 = rng.random();
            let disc = rng.random_bool(0.4);
            for y in (cy - r).max(0)..(cy + r).min(s) {
                for x in (cx - r).max(0)..(cx + r).min(s) {
                    if !disc || (x - cx).pow(2) + (y - cy).pow(2) <= r * r {
                        img.put_pixel(x as u32, y as u32, image::Luma([v]));
                    }
                }
            }
        }
        img
    }

    /// The brief's verdicts through the library: an image and its fisheye warp (a real two-view
    /// geometry: the scene on A's unit sphere, B = (R, t)) support an essential matrix close to the
    /// warp's; two unrelated images and two black frames do not, and a required verdict fails
    /// after the outputs are written.
    #[test]
    fn verdicts_of_a_related_pair_an_unrelated_pair_and_black_frames() {
        use metrics::verify::Verify;
        use warp_lut::{FisheyeWarp, PixelMapBuf, WarpParams};
        let dir = tempfile::tempdir().unwrap();
        let weights = PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data/fisheye-superpoint/fisheye-superpoint.safetensors"
        ));
        let side = 256;
        let camera =
            fisheye_camera::FisheyeCamera::new(&[80.0, -2.0], [127.5, 127.5], 1.0, [side, side]).unwrap();
        let cam_path = dir.path().join("cam.json");
        fisheye_camera::io::write_camera_json(&cam_path, &camera, &serde_json::Map::new()).unwrap();
        let params = WarpParams { rotation_deg: [4.0, -7.0, 3.0], translation: [0.12, 0.02, 0.05] };
        let warp = FisheyeWarp::new(camera.clone(), params).unwrap();
        let a = texture(1, side);
        let b = warp_lut::remap_u8(&a, PixelMapBuf::warp_map(&warp).view());
        let path = |name: &str| dir.path().join(name);
        a.save(path("a.png")).unwrap();
        b.save(path("b.png")).unwrap();
        texture(2, side).save(path("other.png")).unwrap();
        GrayImage::new(side, side).save(path("black1.png")).unwrap();
        GrayImage::new(side, side).save(path("black2.png")).unwrap();
        let job = |x: &str, y: &str, verify: Verify, out: &str| MatchJob {
            detector: DetectorOptions { k: 500, threshold: 0.001, ..options(weights.clone(), None) },
            images: vec![path(x), path(y)],
            out: path(out),
            mutual: true,
            ratio: None,
            verify,
            ransac_px: 3.0,
            ransac_deg: 0.5,
            camera: Some(cam_path.clone()),
            camera_b: None,
            verdict: Default::default(),
            require_supported: false,
            max_lines: 300,
        };
        let read = |out: &str| -> serde_json::Value {
            serde_json::from_slice(&std::fs::read(path(&format!("{out}.json"))).unwrap()).unwrap()
        };
        // related: supported, R close to the warp's
        let done = match_images(&job("a.png", "b.png", Verify::Essential, "ab"), &Quiet).unwrap();
        let pair = &done.pairs[0];
        assert_eq!(pair.supported, Some(true), "{pair:?}");
        let json = read("ab");
        assert_eq!(json["verdict"]["supported"], true);
        assert_eq!(json["model"]["kind"], "essential");
        assert_eq!(json["model"]["degeneracy"], "none", "{}", json["model"]);
        let r: Vec<Vec<f64>> = serde_json::from_value(json["model"]["rotation"].clone()).unwrap();
        let truth = params.rotation_matrix();
        let c = ((0..3).map(|i| (0..3).map(|j| r[i][j] * truth[i][j]).sum::<f64>()).sum::<f64>() - 1.0) / 2.0;
        let angle = c.clamp(-1.0, 1.0).acos().to_degrees();
        assert!(angle < 1.0, "rotation {angle}° from the warp's: {}", json["model"]);
        let t: Vec<f64> = serde_json::from_value(json["model"]["translation"].clone()).unwrap();
        let tw = params.translation;
        let dot = (0..3).map(|i| t[i] * tw[i]).sum::<f64>() / tw.iter().map(|v| v * v).sum::<f64>().sqrt();
        let t_angle = dot.clamp(-1.0, 1.0).acos().to_degrees();
        assert!(t_angle < 10.0, "translation {t_angle}° from the warp's: {}", json["model"]);
        let arrays = keypoints::npz::read_npz(&path("ab.npz")).unwrap();
        let get = |n: &str| &arrays.iter().find(|(k, _)| k == n).unwrap_or_else(|| panic!("{n}")).1;
        assert_eq!(get("model").shape, vec![3, 3]);
        assert_eq!(get("rotation").shape, vec![3, 3]);
        assert_eq!(get("translation").shape, vec![3]);
        assert_eq!(get("bearings_a").shape, vec![json["keypoints"][0].as_u64().unwrap() as usize, 3]);
        assert!(get("threshold").shape.is_empty());
        // unrelated: unsupported by every model
        for verify in [Verify::Essential, Verify::Fundamental, Verify::Homography] {
            let done = match_images(&job("a.png", "other.png", verify, "unrelated"), &Quiet).unwrap();
            let pair = &done.pairs[0];
            assert_eq!(pair.supported, Some(false), "{verify:?}: {pair:?}");
            assert_eq!(read("unrelated")["verdict"]["supported"], false);
        }
        // black frames: the network still finds "keypoints" and identical frames match them with
        // the identity, but on flat regions they are no evidence: unsupported — and a required
        // verdict fails, after writing the outputs
        let black = job("black1.png", "black2.png", Verify::Essential, "black");
        let done = match_images(&black, &Quiet).unwrap();
        let pair = &done.pairs[0];
        assert_eq!(pair.supported, Some(false), "{pair:?}");
        assert!(
            pair.verdict.as_ref().unwrap().contains("flat image regions") || pair.matches == 0,
            "{pair:?}"
        );
        std::fs::remove_file(path("black.json")).unwrap();
        let e = format!(
            "{:#}",
            match_images(&MatchJob { require_supported: true, ..black.clone() }, &Quiet).unwrap_err()
        );
        assert!(e.contains("1 of 1 pairs do not support") && e.contains("black1.png"), "{e}");
        assert!(path("black.json").is_file() && path("black.npz").is_file() && path("black.png").is_file());
        // essential without a camera, a camera of another size
        let e = match_images(&MatchJob { camera: None, ..black.clone() }, &Quiet).unwrap_err().to_string();
        assert!(e.contains("--camera"), "{e}");
        let small = fisheye_camera::FisheyeCamera::new(&[40.0], [63.5, 63.5], 1.0, [128, 128]).unwrap();
        fisheye_camera::io::write_camera_json(&path("small.json"), &small, &serde_json::Map::new()).unwrap();
        let e = format!(
            "{:#}",
            match_images(&MatchJob { camera: Some(path("small.json")), ..black }, &Quiet).unwrap_err()
        );
        assert!(e.contains("128×128") && e.contains("256×256"), "{e}");
    }
}
