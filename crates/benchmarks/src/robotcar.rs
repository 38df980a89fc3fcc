//! `eval-robotcar`: repeatability (Table 1), matching correctness M_c and RMSE (Table 2) on fisheye
//! test pairs made from RobotCar, any fisheye image folder, or the embedded sample set
//! (`docs/conventions.md` §6, pairs as in §7).

use crate::data_used::DataUsed;
use crate::engine::{
    col, evaluate, repeatability_table, size_of, EvalPair, Measure, Outcome, Session, Task, DEFAULT_BORDER,
};
use crate::method::Methods;
use crate::progress::Execution;
use crate::report::{markdown_table, shown_path, BenchReport, ResultRecord};
use crate::zones::{FieldAngleZones, FIELD_ANGLE_EDGES_DEG};
use anyhow::{Context, Result};
use datasets::mask_source::MaskSource;
use datasets::pairs::{make_pairs, plan_per_image, TestPair};
use datasets::robotcar::{even_sample, FisheyeFolder};
use fisheye_camera::SquareFraming;
use std::path::PathBuf;
use warp_lut::{WarpBank, WarpSampling};

/// The RobotCar protocol: square sides, NMS sides, k and ε of each table, the number of base images.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotcarProtocol {
    /// Base test images, sampled evenly (all images when fewer).
    pub count: usize,
    /// Pairs of each subset per base image: distinct test-bank warps and gammas
    /// ([`datasets::pairs::plan_per_image`]); 1 in the paper. More only for folders of few
    /// photographs, whose pairs are then not independent.
    pub pairs_per_image: usize,
    /// Square side for repeatability (the paper: 256).
    pub rep_side: u32,
    /// Square side for M_c and RMSE (the paper: 512).
    pub match_side: u32,
    pub rep_nms: Vec<u32>,
    pub rep_k: usize,
    pub match_nms: u32,
    pub match_k: usize,
    /// Points within this many pixels of the image edge are dropped, for every method alike, before
    /// the top k (the SuperPoint evaluation's `remove_borders`: 4).
    pub border: u32,
    /// Correct distance ε, pixels.
    pub eps: f64,
    /// Seed of every random choice (sample data, the default test bank, pair plans, gammas).
    pub seed: u64,
    /// Warps of the test bank drawn from `seed` when none is given.
    pub test_warps: usize,
    /// Match figures per method and subset; 0: no figures at all (not even the Figure 3 warp figure).
    pub figures: usize,
}

impl Default for RobotcarProtocol {
    fn default() -> Self {
        RobotcarProtocol {
            count: 300,
            pairs_per_image: 1,
            rep_side: 256,
            match_side: 512,
            rep_nms: vec![4, 8],
            rep_k: 300,
            match_nms: 8,
            match_k: 300,
            border: DEFAULT_BORDER,
            eps: metrics::DEFAULT_EPS,
            seed: 0,
            test_warps: 300,
            figures: 2,
        }
    }
}

impl RobotcarProtocol {
    /// The protocol for frames whose square (after the framing) has side `square`: a protocol side
    /// larger than that would enlarge the frames, so it becomes the largest multiple of 8 that fits
    /// (the networks' cell size). Returns the protocol and, when a side changed, a sentence saying so.
    /// Errors when the square is smaller than one 8 px cell.
    pub fn fitted_to(&self, square: u32) -> Result<(RobotcarProtocol, Option<String>)> {
        anyhow::ensure!(
            square >= 8,
            "the frames' square is {square}×{square} px, smaller than the networks' 8 px cell: nothing to evaluate"
        );
        let fit = |side: u32| if side <= square { side } else { square / 8 * 8 };
        let (rep, mc) = (fit(self.rep_side), fit(self.match_side));
        if (rep, mc) == (self.rep_side, self.match_side) {
            return Ok((self.clone(), None));
        }
        let note = format!(
            "the frames' square is {square}×{square} px, smaller than the protocol's \
             {}²/{}² (repeatability/M_c), so these are measured at {rep}²/{mc}² — the largest squares, \
             a multiple of 8 px, that do not enlarge the frames; numbers at other sizes are not comparable",
            self.rep_side, self.match_side
        );
        Ok((RobotcarProtocol { rep_side: rep, match_side: mc, ..self.clone() }, Some(note)))
    }
}

impl RobotcarProtocol {
    /// Every value the metrics can use (as `HpatchesProtocol::validate`): ε, NMS sides, k, the
    /// sides, and a border that leaves pixels inside both squares.
    pub fn validate(&self) -> Result<()> {
        crate::engine::check_protocol(
            self.eps,
            self.border,
            &[
                ("repeatability", [self.rep_side; 2], &self.rep_nms, self.rep_k),
                ("M_c", [self.match_side; 2], &[self.match_nms], self.match_k),
            ],
        )
    }
}

/// Where the fisheye images come from.
#[derive(Clone, Debug)]
pub enum FisheyeSource {
    /// RobotCar raw Bayer PNGs of one camera, the camera fitted to the SDK `models/` folder.
    Robotcar { images: PathBuf, models: PathBuf, camera: String },
    /// Any folder of fisheye images with a camera file (any supported calibration format).
    Images { images: PathBuf, camera: PathBuf },
    /// The development split of the fisheye set in the cache (the former test split; built on
    /// first use): the default.
    FisheyeSet,
    /// The sealed test split beside the fisheye set in the cache (built on first use, never
    /// touching the set's own folder): for the final evaluation of a shipped model, each use
    /// logged ([`crate::sealed`]).
    SealedSet,
}

/// The inputs of `eval-robotcar` besides the protocol.
#[derive(Clone, Debug)]
pub struct RobotcarInputs {
    pub source: FisheyeSource,
    /// The test warp bank (JSON); `None`: `test_warps` warps drawn from the seed.
    pub test_bank: Option<PathBuf>,
    /// A training warp bank the test warps must not overlap (checked).
    pub train_bank: Option<PathBuf>,
    /// Also write the generated test set (PNGs + pairs.json) to this folder, for external methods.
    pub export_pairs: Option<PathBuf>,
    /// Keypoint mask of the folder's full-size frames (0 = no keypoints: ego-vehicle, vignette):
    /// every method keeps its top k among the points the mask allows, in both images of a pair,
    /// and a point whose counterpart the mask forbids is not in the pair's shared view.
    /// `MaskSource::Auto`: the image circle of the folder's first image within the camera's valid
    /// pixels.
    pub mask: Option<MaskSource>,
    /// How the frames become the pairs' squares: the paper's centre crop, or padding (the whole
    /// frame; the padding is masked like `mask`).
    pub framing: SquareFraming,
}

/// The opened inputs: the image folder with its camera and the test bank.
pub struct RobotcarData {
    pub inputs: RobotcarInputs,
    pub folder: FisheyeFolder,
    /// The images' folder.
    pub images: PathBuf,
    pub sample: bool,
    /// The split of the fisheye set the images are, when they are one (read from its manifest,
    /// however the folder was given): [`Split::Sealed`](datasets::fisheye_set::Split::Sealed)
    /// evaluations must be logged ([`crate::sealed`]).
    pub split: Option<datasets::fisheye_set::Split>,
    pub test_bank: WarpBank,
    /// `inputs.mask`, read and checked against the camera's frame size.
    pub mask: Option<image::GrayImage>,
    /// For `--mask auto`: the line that says how it was made ([`eval_robotcar`] shows it).
    pub mask_note: Option<String>,
}

impl RobotcarData {
    /// Open the folder and the banks, checking that the test bank is disjoint from the training bank.
    pub fn open(inputs: &RobotcarInputs, protocol: &RobotcarProtocol) -> Result<Self> {
        let (folder, images, sample): (FisheyeFolder, _, _) = match &inputs.source {
            FisheyeSource::Robotcar { images, models, camera } => (
                FisheyeFolder::robotcar(images, models, camera)?,
                images.clone(),
                datasets::samples::is_sample_data(images),
            ),
            FisheyeSource::Images { images, camera } => (
                FisheyeFolder::plain(images, camera)?,
                images.clone(),
                datasets::samples::is_sample_data(images),
            ),
            FisheyeSource::FisheyeSet => {
                let test = datasets::fisheye_set::ensure_default()?.test;
                (test.folder()?, test.images, true)
            }
            FisheyeSource::SealedSet => {
                let sealed = datasets::fisheye_set::ensure_default_sealed()?;
                (sealed.folder()?, sealed.images, true)
            }
        };
        let split = datasets::fisheye_set::split_of_folder(&images);
        let test_bank = match &inputs.test_bank {
            Some(path) => WarpBank::load(path)?,
            None => WarpBank::sample(
                warp_lut::derive_seed(protocol.seed, 1),
                protocol.test_warps,
                &WarpSampling::default(),
            )?,
        };
        if let Some(path) = &inputs.train_bank {
            let train = WarpBank::load(path)?;
            test_bank
                .ensure_disjoint(&train)
                .with_context(|| format!("the test bank overlaps the training bank {}", path.display()))?;
        }
        let folder = folder.with_framing(inputs.framing);
        let (mask, mask_note) = match &inputs.mask {
            Some(source) => {
                use fisheye_camera::Camera;
                let first = folder.images.first().map(PathBuf::as_path);
                let loaded =
                    source.load(Some(folder.camera.size()), first, folder.kind, Some(&folder.camera))?;
                let note = loaded.note();
                (Some(loaded.image), note)
            }
            None => (None, None),
        };
        Ok(RobotcarData { inputs: inputs.clone(), folder, images, sample, split, test_bank, mask, mask_note })
    }
}

fn robotcar_pairs(pairs: Vec<TestPair>, side: u32, data: &RobotcarData) -> Result<Vec<EvalPair>> {
    // the mask of the frame (and the padding), framed and scaled like the pairs' images
    let frame = fisheye_camera::Camera::size(&data.folder.camera);
    let mask = datasets::robotcar::square_mask(data.mask.as_ref(), frame, data.folder.framing, side)?;
    let mask = mask.map(|m| std::sync::Arc::new(keypoints::KeypointMask::new(m)));
    // a rendered picture's cluster is the photographs it shows; a frame of any other folder, itself
    let photos = datasets::fisheye_set::picture_photos(&data.images)?;
    let clusters_of = |base: &str| match photos.as_ref().and_then(|m| m.get(base)) {
        Some(list) if !list.is_empty() => list.clone(),
        _ => vec![base.to_string()],
    };
    pairs
        .into_iter()
        .filter(|p| p.size() == [side, side])
        .map(|p| {
            let (fa, fb) = p.file_names();
            let stem = |f: &str| f.trim_end_matches(".png").to_string();
            let zones = FieldAngleZones::new(p.camera.clone(), &FIELD_ANGLE_EDGES_DEG);
            Ok(EvalPair {
                mapping: metrics::WithinMask::restrict(p.mapping()?, mask.as_ref()),
                name: p.name.clone(),
                subset: p.kind,
                key_a: stem(&fa),
                key_b: stem(&fb),
                image_a: p.image_a,
                image_b: p.image_b,
                mask: mask.clone(),
                zones: Some(std::sync::Arc::new(zones)),
                clusters: clusters_of(&p.base),
            })
        })
        .collect()
}

/// Run the fisheye benchmark: every method, repeatability then M_c and RMSE, plus the Figure 3 warp
/// figure of the first viewpoint pair.
pub fn eval_robotcar(
    protocol: &RobotcarProtocol,
    methods: &Methods,
    data: &RobotcarData,
    exec: &Execution,
) -> Result<BenchReport> {
    let session = Session::start();
    if let Some(note) = &data.mask_note {
        exec.progress.note(note);
    }
    // Frames smaller than a protocol square are evaluated on the largest square that fits.
    let frame = fisheye_camera::Camera::size(&data.folder.camera);
    let frame_square = data.folder.framing.square(frame).1;
    let (fitted, reduced) = protocol.fitted_to(frame_square).with_context(|| {
        let how = match data.folder.framing {
            SquareFraming::Crop => "centre-cropped (--crop square)",
            SquareFraming::Pad => "padded (--crop none)",
        };
        format!(
            "the camera's {}×{} frames, {how} to a {frame_square}×{frame_square} square",
            frame[0], frame[1]
        )
    })?;
    if let Some(note) = &reduced {
        exec.progress.note(note);
    }
    let p = &fitted;
    p.validate()?;
    // frames (and a mask) that leave no pixel to keep a keypoint on are refused before any image
    // is read: every number would come from no point
    for side in [p.rep_side, p.match_side] {
        datasets::robotcar::square_mask(data.mask.as_ref(), frame, data.folder.framing, side)?;
    }
    let paths = even_sample(&data.folder.images, p.count);
    let pool = exec.pool()?;
    let summary = datasets::fisheye_set::DataSummary::of_folder(&data.images)?;
    let rep_task = Task {
        dataset: "robotcar",
        label: &summary.name,
        measure: Measure::Repeatability,
        nms: &p.rep_nms,
        k: p.rep_k,
        border: p.border,
        eps: p.eps,
        figures: p.figures,
    };
    let match_nms = [p.match_nms];
    let match_task = Task { measure: Measure::Matching, nms: &match_nms, k: p.match_k, ..rep_task };
    let (rep, mc, used) = pool.install(|| -> Result<(Outcome, Outcome, DataUsed)> {
        // one size for both measures is one set of pairs, not the same pairs twice
        let sides: Vec<u32> =
            if p.rep_side == p.match_side { vec![p.rep_side] } else { vec![p.rep_side, p.match_side] };
        let bases = data.folder.load(&paths, &sides)?;
        let used = DataUsed::scan(&summary.name, &data.images, data.folder.images.len(), &paths);
        if let Some(w) = &used.warning {
            exec.progress.note(&format!("warning: {w}"));
        }
        let plans = plan_per_image(bases.len(), p.pairs_per_image, &data.test_bank, p.seed)?;
        let pairs = make_pairs(&bases, &sides, &data.folder.camera, data.folder.framing, &plans)?;
        for &side in &sides {
            let keys: Vec<(String, [u32; 2])> = pairs
                .iter()
                .filter(|q| q.size() == [side, side])
                .flat_map(|q| {
                    let (fa, fb) = q.file_names();
                    [fa, fb].map(|f| (f.trim_end_matches(".png").to_string(), [side, side]))
                })
                .collect();
            methods.check_features(&keys)?;
        }
        if let Some(dir) = &data.inputs.export_pairs {
            datasets::pairs::export(dir, &pairs)?;
            exec.progress.note(&format!("exported {} pairs to {}", pairs.len(), shown_path(dir)));
        }
        // no figures at all with `figures = 0`: the warp figure shows the data too
        let first_warped = pairs.iter().find(|q| q.warp.is_some() && q.size() == [p.rep_side; 2]);
        let warp_figure = first_warped.filter(|_| p.figures > 0).map(|q| {
            let warp = warp_lut::FisheyeWarp::new(q.camera.clone(), q.warp.expect("viewpoint pair"))?;
            let (fig, mean) = crate::figure3(&q.image_a, &warp)?;
            exec.progress.note(&format!(
                "Figure 3 ({}): mean |original − unwarped| inside the mask {mean:.2} grey levels",
                q.name
            ));
            anyhow::Ok(("figure3_warp.png".to_string(), fig))
        });
        let rep_pairs = robotcar_pairs(pairs.clone(), p.rep_side, data)?;
        let match_pairs = robotcar_pairs(pairs, p.match_side, data)?;
        let rep = evaluate(methods, &rep_pairs, &rep_task, &session.clock, exec.progress)?;
        let mut mc = evaluate(methods, &match_pairs, &match_task, &session.clock, exec.progress)?;
        if let Some(fig) = warp_figure {
            mc.figures.push(fig?);
        }
        Ok((rep, mc, used))
    })?;
    let opening = robotcar_opening(&used, &summary, data, p);
    let config = serde_json::json!({
        "images": data.images,
        "data": summary,
        "data_split": data.split.map(|s| s.description()),
        "base_images": paths.len(),
        "pairs_per_image": p.pairs_per_image,
        "camera": fisheye_camera::io::camera_to_json(&data.folder.camera, &Default::default())?,
        "camera_fit": data.folder.fit,
        "test_bank": {"path": data.inputs.test_bank, "seed": data.test_bank.seed, "warps": data.test_bank.len()},
        "train_bank": data.inputs.train_bank,
        "methods": methods.specs(),
        "networks": methods.networks(),
        "subpixel": methods.subpixel_record(),
        "eps": p.eps,
        "border": p.border,
        "mask": data.inputs.mask,
        "framing": data.folder.framing,
        "seed": p.seed,
        "repeatability": {"size": [p.rep_side, p.rep_side], "nms": p.rep_nms, "k": p.rep_k},
        "M_c": {"size": [p.match_side, p.match_side], "nms": p.match_nms, "k": p.match_k},
        "sides_reduced": reduced.as_ref().map(|note| serde_json::json!({
            "note": note,
            "frame_square": frame_square,
            "requested": {"repeatability": protocol.rep_side, "M_c": protocol.match_side},
        })),
    });
    let threads = pool.current_num_threads();
    let parts = vec![rep, mc];
    Ok(session.report("eval-robotcar", data.sample, used, &opening, config, parts, threads, robotcar_tables))
}

/// The opening of the report: what data (by its own name, the images used), what pairs (the
/// synthetic copies and how they are made), what each table measures and where its name comes from.
fn robotcar_opening(
    used: &DataUsed,
    summary: &datasets::fisheye_set::DataSummary,
    data: &RobotcarData,
    p: &RobotcarProtocol,
) -> String {
    let name = &used.name;
    let what = if let Some(split) = data.split.filter(|_| summary.manifest_sha256.is_some()) {
        let role = match split {
            datasets::fisheye_set::Split::Test => {
                ": evaluated for every shipped version and so no longer held out".to_string()
            }
            datasets::fisheye_set::Split::Sealed => format!(
                ": the test split's photographs in scenes of a seed stream no other split uses, evaluated \
                 once per shipped model, every use logged in `{}`",
                crate::sealed::DEFAULT_LOG
            ),
            _ => String::new(),
        };
        format!(
            " (the {} of the project's generated fisheye set{role}; scenes textured with photographs, \
             rendered through a fisheye camera)",
            split.description()
        )
    } else if summary.manifest_sha256.is_some() {
        " (the project's generated fisheye set: scenes textured with photographs, rendered through a \
         fisheye camera)"
            .to_string()
    } else if data.folder.fit.is_some() {
        " (RobotCar raw Bayer frames; the camera model fitted to the SDK's distortion LUT)".to_string()
    } else {
        String::new()
    };
    let warps = match &data.inputs.test_bank {
        Some(path) => {
            format!("one of the {} warps of the test bank {}", data.test_bank.len(), shown_path(path))
        }
        None => {
            let w = WarpSampling::default();
            format!(
                "one of {} warps drawn from seed {}: rotations of {}° to {}° about each axis and \
                 translations of {} to {} (unit sphere) along each",
                data.test_bank.len(),
                p.seed,
                w.rotation_deg[0],
                w.rotation_deg[1],
                w.translation[0],
                w.translation[1]
            )
        }
    };
    let (g0, g1) = datasets::pairs::GAMMA_RANGE;
    let n = p.pairs_per_image;
    let (illumination, viewpoint, per_image_note) = if n == 1 {
        ("an *illumination* pair".to_string(), "a *viewpoint* pair".to_string(), String::new())
    } else {
        (
            format!("{n} *illumination* pairs"),
            format!("{n} *viewpoint* pairs"),
            format!(
                "\n\n**Note — {n} pairs per image.** Each image gives {n} pairs of each subset, {n} distinct \
                 warps and gammas of one photograph (`--pairs-per-image {n}`): they are not independent \
                 evidence, so n counts draws, not photographs, and intervals over pairs understate the \
                 variance between photographs."
            ),
        )
    };
    let manifest =
        summary.manifest_sha256.as_ref().map(|h| format!("; manifest sha256 {h}")).unwrap_or_default();
    format!(
        "**What was measured.** Every pair is one image of `{name}`{what} against a synthetic copy of \
         itself, so the true position of every pixel is known: each image gives {illumination} \
         (the copy under a random gamma curve, γ drawn from U[{g0}, {g1}]; nothing moves) and \
         {viewpoint} (the copy seen by the camera after a random 6-DoF motion, {warps}, \
         re-projected through the fisheye camera model). Table 1 measures *repeatability* — how many of \
         a detector's points it finds again in the copy — and Table 2 *matching*: M_c, the share of \
         descriptor matches that land within ε of the true point, and RMSE, how far they land. The \
         tables are numbered as in the FisheyeSuperPoint paper (Konrad et al.), whose fisheye benchmark \
         this is; the paper ran it on RobotCar frames, hence the command's name.\n\n\
         Images used: {} of the {} in `{name}` ({}{manifest}): {}.{per_image_note}",
        used.images.len(),
        used.available,
        shown_path(&data.images),
        crate::data_used::image_list(&used.images)
    )
}

fn robotcar_tables(results: &[ResultRecord], config: &serde_json::Value) -> String {
    let size = size_of(results, "M_c");
    let label = crate::engine::fisheye_data_label(config);
    let paper = markdown_table(
        &format!(
            "Table 2 in the paper's layout — M_c and RMSE (px) over the viewpoint pairs, {label} ({size}, \
             NMS = 8, k = 300)"
        ),
        results,
        &[col("robotcar", "M_c", "viewpoint", "M_c", 8), col("robotcar", "RMSE", "viewpoint", "RMSE", 8)],
    );
    let t2 = markdown_table(
        &format!(
            "Table 2 by subset — matching correctness M_c and RMSE (px), {label} ({size}, NMS = 8, k = 300)"
        ),
        results,
        &[
            col("robotcar", "M_c illum.", "illumination", "M_c", 8),
            col("robotcar", "M_c viewp.", "viewpoint", "M_c", 8),
            col("robotcar", "RMSE illum.", "illumination", "RMSE", 8),
            col("robotcar", "RMSE viewp.", "viewpoint", "RMSE", 8),
            col("robotcar", "inlier RMSE illum.", "illumination", "RMSE_inliers", 8),
            col("robotcar", "inlier RMSE viewp.", "viewpoint", "RMSE_inliers", 8),
        ],
    );
    let reduced =
        config["sides_reduced"]["note"].as_str().map(|n| format!("**Note.** {n}\n\n")).unwrap_or_default();
    format!(
        "{reduced}{}\n{}\n{}\n{paper}\n{t2}\n{}\n",
        repeatability_table("robotcar", &label, results),
        field_angle_table(&label, results),
        crate::report::REPEATABILITY_DEFINITION,
        crate::report::MATCHING_DEFINITION
    )
}

/// Viewpoint repeatability in rings of field angle θ (each point by its position in its own image;
/// per pair the ring's repeated / counted points, averaged over the pairs with points there).
fn field_angle_table(label: &str, results: &[ResultRecord]) -> String {
    let edges = FIELD_ANGLE_EDGES_DEG;
    let rings = FieldAngleZones::metric_names(&edges).into_iter().zip(FieldAngleZones::headers(&edges));
    let columns: Vec<crate::report::Column> = rings
        .flat_map(|(metric, header)| {
            [4, 8].map(|nms| col("robotcar", &format!("{header} NMS={nms}"), "viewpoint", &metric, nms))
        })
        .collect();
    let title = format!(
        "Viewpoint repeatability by field angle θ, {label} ({}, k = 300)",
        size_of(results, "repeatability")
    );
    markdown_table(&title, results, &columns)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(subset: &str, metric: &str, value: f64, pairs: usize) -> ResultRecord {
        ResultRecord {
            method: "m".into(),
            dataset: "robotcar".into(),
            subset: subset.into(),
            metric: metric.into(),
            nms: 8,
            k: 300,
            size: [512, 512],
            pairs,
            value,
        }
    }

    #[test]
    fn small_frames_get_the_largest_square_of_eight_that_fits() {
        let p = RobotcarProtocol::default();
        assert_eq!(p.fitted_to(966).unwrap(), (p.clone(), None));
        let (q, note) = p.fitted_to(480).unwrap();
        assert_eq!((q.rep_side, q.match_side), (256, 480));
        assert!(note.unwrap().contains("480²"));
        let (q, _) = p.fitted_to(250).unwrap();
        assert_eq!((q.rep_side, q.match_side), (248, 248));
        assert!(p.fitted_to(5).unwrap_err().to_string().contains("8 px cell"));
        let md = robotcar_tables(&[], &serde_json::json!({"sides_reduced": {"note": "measured at 248²"}}));
        assert!(md.starts_with("**Note.** measured at 248²"), "{md}");
    }

    #[test]
    fn table_2_is_laid_out_as_the_paper_with_n_and_definitions() {
        let r = vec![
            rec("viewpoint", "M_c", 0.6, 300),
            rec("viewpoint", "RMSE", 70.0, 300),
            rec("viewpoint", "RMSE_inliers", 1.0, 300),
            rec("illumination", "M_c", 0.8, 300),
        ];
        let md = robotcar_tables(&r, &serde_json::json!({"data": {"name": "woodscape"}, "camera_fit": null}));
        assert!(md.contains("Table 1 — detector repeatability, fisheye pairs of woodscape"), "{md}");
        let paper =
            md.split("### ").find(|t| t.starts_with("Table 2 in the paper's layout")).expect("paper layout");
        assert!(
            paper.contains("| method | M_c | RMSE |") && paper.contains("| m | **0.600** | **70.000** |"),
            "{paper}"
        );
        assert!(paper.contains("n = 300 pairs per value."), "{paper}");
        assert!(md.contains("inlier RMSE viewp.") && md.contains("outliers included"), "{md}");
        assert!(md.contains("*Repeatability*") && md.contains("*M_c*"), "{md}");
        assert!(md.contains("| method | θ < 30° NMS=4 | θ < 30° NMS=8 | 30–60° NMS=4 |"), "{md}");
    }

    /// Features computed elsewhere on the exported pairs (here SIFT's own points after its NMS of
    /// side 8, written in the imported-features format under each exported PNG's stem) evaluate
    /// exactly like the method that made them, at that NMS: the export's keys, the file format and
    /// the pixel positions all round-trip. Three photographs, two pairs of each subset per image.
    #[test]
    fn features_written_for_the_exported_pairs_evaluate_like_their_detector() {
        let tmp = tempfile::tempdir().unwrap();
        let images = tmp.path().join("frames");
        std::fs::create_dir_all(&images).unwrap();
        for k in 0..3u32 {
            let img = image::GrayImage::from_fn(96, 96, |x, y| {
                let v = ((x / (6 + k) + y / 7) % 2) * 150 + ((x * y + 17 * k) % 23) * 3 + 30;
                image::Luma([v as u8])
            });
            img.save(images.join(format!("{k}.png"))).unwrap();
        }
        let camera = tmp.path().join("camera.json");
        std::fs::write(
            &camera,
            r#"{"model": "radial_poly", "coefficients": [40.0, 0.0, -2.0, 0.0], "principal_point": [47.5, 47.5],
                "aspect_ratio": 1.0, "size": [96, 96]}"#,
        )
        .unwrap();
        let export = tmp.path().join("export");
        let inputs = RobotcarInputs {
            source: FisheyeSource::Images { images, camera },
            test_bank: None,
            train_bank: None,
            export_pairs: Some(export.clone()),
            mask: None,
            framing: Default::default(),
        };
        let protocol = RobotcarProtocol {
            rep_side: 64,
            match_side: 96,
            pairs_per_image: 2,
            figures: 0,
            test_warps: 4,
            ..Default::default()
        };
        let data = RobotcarData::open(&inputs, &protocol).unwrap();
        let sift = Methods::parse(&["sift".into()], Default::default()).unwrap();
        eval_robotcar(&protocol, &sift, &data, &Execution::default()).unwrap();

        let feats = tmp.path().join("sift-elsewhere");
        std::fs::create_dir_all(&feats).unwrap();
        let detector = cv_baselines::baseline("sift").unwrap();
        let exported = datasets::pairs::read_export(&export).unwrap();
        assert_eq!(exported.len(), 3 * 2 * 2 * 2, "3 images × 2 pairs × 2 subsets × 2 sides");
        for pair in &exported {
            let loaded = pair.load().unwrap();
            for (file, img) in [(&pair.image_a, &loaded.image_a), (&pair.image_b, &loaded.image_b)] {
                let stem = file.file_stem().unwrap().to_str().unwrap();
                let det = detector.detect(img, 8, usize::MAX).unwrap();
                det.write_npz(&keypoints::feature_file::key_path(&feats, stem)).unwrap();
            }
        }
        let specs = ["sift".to_string(), format!("features={}", feats.display())];
        // SIFT on its pixels, as the features written above
        let pixels = crate::MethodOptions { subpixel: false, ..Default::default() };
        let both = Methods::parse(&specs, pixels).unwrap();
        let data = RobotcarData { inputs: RobotcarInputs { export_pairs: None, ..inputs }, ..data };
        let report = eval_robotcar(&protocol, &both, &data, &Execution::default()).unwrap();
        let results = &report.report.results;
        let at_8: Vec<&ResultRecord> = results.iter().filter(|r| r.method == "sift" && r.nms == 8).collect();
        assert!(at_8.iter().any(|r| r.metric == "M_c") && at_8.iter().any(|r| r.metric == "repeatability"));
        for r in at_8 {
            let f = results
                .iter()
                .find(|x| {
                    x.method == "sift-elsewhere"
                        && (x.subset.as_str(), x.metric.as_str(), x.nms)
                            == (r.subset.as_str(), r.metric.as_str(), 8)
                })
                .unwrap();
            assert_eq!((f.value, f.pairs), (r.value, r.pairs), "{} {}", r.subset, r.metric);
            assert_eq!(r.pairs, 6, "3 images × 2 pairs per image");
        }
        let viewpoint = results
            .iter()
            .find(|r| {
                r.method == "sift" && r.subset == "viewpoint" && r.metric == "repeatability" && r.nms == 8
            })
            .unwrap();
        assert!(viewpoint.value > 0.0 && viewpoint.value < 1.0, "real warps: {}", viewpoint.value);
        assert!(
            report.markdown.contains("2 *viewpoint* pairs") && report.markdown.contains("not independent")
        );
        assert!(report.figures.is_empty(), "figures 0: no figure, not even the warp figure");
    }

    #[test]
    fn a_split_of_the_fisheye_set_is_named_with_its_role() {
        let split = datasets::fisheye_set::Split::Test.description();
        let config = serde_json::json!({"data": {"name": "fisheye-set/test"}, "data_split": split});
        let md = robotcar_tables(&[rec("viewpoint", "M_c", 0.6, 300)], &config);
        assert!(
            md.contains("Table 1 — detector repeatability, fisheye pairs of fisheye-set/test, the development split (the former test split)"),
            "{md}"
        );
        let sealed =
            serde_json::json!({"data": {"name": "fisheye-set/sealed"}, "data_split": "sealed test split"});
        assert!(robotcar_tables(&[], &sealed)
            .contains("fisheye pairs of fisheye-set/sealed, the sealed test split"));
    }

    /// A user's own folder, one frame copied: the report opens with the folder's name, the images
    /// used and a warning on the copy, cautions at n = 4, and names the data in pairs.csv.
    #[test]
    fn a_users_folder_is_named_listed_and_its_copies_flagged() {
        let tmp = tempfile::tempdir().unwrap();
        let images = tmp.path().join("my-frames");
        std::fs::create_dir_all(&images).unwrap();
        for k in 0..3u32 {
            let img = image::GrayImage::from_fn(96, 64, |x, y| {
                image::Luma([(((x / 7 + y / 6 + k) % 2) * 170 + 40 + 3 * k) as u8])
            });
            img.save(images.join(format!("{k}.png"))).unwrap();
        }
        std::fs::copy(images.join("0.png"), images.join("3.png")).unwrap();
        let camera = tmp.path().join("camera.json");
        std::fs::write(
            &camera,
            r#"{"model": "radial_poly", "coefficients": [40.0, 0.0, -2.0, 0.0], "principal_point": [47.5, 31.5],
                "aspect_ratio": 1.0, "size": [96, 64]}"#,
        )
        .unwrap();
        let bank = tmp.path().join("identity_bank.json");
        std::fs::write(
            &bank,
            r#"{"seed": 0, "warps": [{"rotation_deg": [0, 0, 0], "translation": [0, 0, 0]}]}"#,
        )
        .unwrap();
        let inputs = RobotcarInputs {
            source: FisheyeSource::Images { images: images.clone(), camera },
            test_bank: Some(bank),
            train_bank: None,
            export_pairs: None,
            mask: None,
            framing: Default::default(),
        };
        let protocol = RobotcarProtocol { rep_side: 64, match_side: 64, figures: 1, ..Default::default() };
        let data = RobotcarData::open(&inputs, &protocol).unwrap();
        let methods = Methods::parse(&["harris".into(), "sift".into()], Default::default()).unwrap();
        let mut report = eval_robotcar(&protocol, &methods, &data, &Execution::default()).unwrap();
        report.add_comparison("harris", "sift").unwrap();
        let md = &report.markdown;
        assert!(md.starts_with("# eval-robotcar — my-frames\n\n**What was measured.** Every pair is one image of `my-frames`"), "{md}");
        assert!(
            md.contains("synthetic copy") && md.contains("γ drawn from U[0.1, 2]") && md.contains("6-DoF"),
            "{md}"
        );
        assert!(md.contains("FisheyeSuperPoint paper (Konrad et al.)"), "the paper's names explained: {md}");
        assert!(md.contains("Images used: 4 of the 4 in `my-frames`"), "{md}");
        assert!(md.contains("): `0.png`, `1.png`, `2.png`, `3.png`."), "{md}");
        assert!(
            md.contains(
                "**Warning — duplicate images.** 1 of the 4 images used is a copy of another: \
                         0.png = 3.png (identical file contents)."
            ),
            "{md}"
        );
        assert!(
            md.contains("n = 4 pairs per value. **Caution:** n = 4 < 30: intervals are unreliable"),
            "{md}"
        );
        assert!(md.contains("| my-frames | viewpoint | repeatability |"), "comparisons name the data: {md}");
        assert!(md.contains("— n = 4 < 30: unreliable |"), "{md}");
        assert!(md.contains("wall clock") && md.contains("Summed over those threads"), "{md}");
        assert!(md.contains("Detection per image") && md.contains("harris ") && md.contains(" ms"), "{md}");
        let json = serde_json::to_value(&report.report).unwrap();
        let used = &json["data_used"];
        assert_eq!(used["name"], "my-frames");
        assert_eq!(used["images"], serde_json::json!(["0.png", "1.png", "2.png", "3.png"]));
        assert_eq!(used["duplicates"][0]["identical"], "file contents");
        assert!(used["warning"].as_str().unwrap().contains("0.png = 3.png"), "{used}");
        assert!(report.report.results.iter().all(|r| r.dataset == "robotcar"), "the JSON key stays");
        let csv = crate::report::pairs_csv(&report.report.per_pair, &report.report.data_used.name);
        assert!(csv.lines().skip(1).all(|l| l.split(',').nth(1) == Some("my-frames")), "{csv}");
        assert!(report.timing["threads"] >= 1.0 && report.timing.contains_key("detection_ms_per_image.sift"));
        assert!(
            report.figures.iter().any(|(f, _)| f.starts_with("matches_sift_")),
            "the M_c figure is drawn"
        );
    }
}
