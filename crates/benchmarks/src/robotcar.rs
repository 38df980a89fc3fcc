//! `eval-robotcar`: repeatability (Table 1), matching correctness M_c and RMSE (Table 2) on fisheye
//! test pairs made from RobotCar, any fisheye image folder, or the embedded sample set
//! (`docs/conventions.md` §6, pairs as in §7).

use crate::engine::{
    col, evaluate, repeatability_table, size_of, EvalPair, Measure, Outcome, Session, Task, DEFAULT_BORDER,
};
use crate::method::Methods;
use crate::progress::Execution;
use crate::report::{markdown_table, BenchReport, ResultRecord};
use crate::zones::{FieldAngleZones, FIELD_ANGLE_EDGES_DEG};
use anyhow::{Context, Result};
use datasets::pairs::{make_pairs, plan, TestPair};
use datasets::robotcar::{even_sample, FisheyeFolder};
use fisheye_camera::SquareFraming;
use std::path::PathBuf;
use warp_lut::{WarpBank, WarpSampling};

/// The RobotCar protocol: square sides, NMS sides, k and ε of each table, the number of base images.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotcarProtocol {
    /// Base test images, sampled evenly (all images when fewer).
    pub count: usize,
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
    /// Match figures per method and subset.
    pub figures: usize,
}

impl Default for RobotcarProtocol {
    fn default() -> Self {
        RobotcarProtocol {
            count: 300,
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

/// Where the fisheye images come from.
#[derive(Clone, Debug)]
pub enum FisheyeSource {
    /// RobotCar raw Bayer PNGs of one camera, the camera fitted to the SDK `models/` folder.
    Robotcar { images: PathBuf, models: PathBuf, camera: String },
    /// Any folder of fisheye images with a camera file (ours or WoodScape's).
    Images { images: PathBuf, camera: PathBuf },
    /// The test split of the fisheye set in the cache (built on first use): the default.
    FisheyeSet,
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
    pub mask: Option<PathBuf>,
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
    pub test_bank: WarpBank,
    /// `inputs.mask`, read and checked against the camera's frame size.
    pub mask: Option<image::GrayImage>,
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
        };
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
        let mask = match &inputs.mask {
            Some(path) => {
                use fisheye_camera::Camera;
                Some(datasets::image_file::open_mask(path, folder.camera.size())?)
            }
            None => None,
        };
        Ok(RobotcarData { inputs: inputs.clone(), folder, images, sample, test_bank, mask })
    }
}

fn robotcar_pairs(pairs: Vec<TestPair>, side: u32, data: &RobotcarData) -> Result<Vec<EvalPair>> {
    // the mask of the frame (and the padding), framed and scaled like the pairs' images
    let frame = fisheye_camera::Camera::size(&data.folder.camera);
    let mask = datasets::robotcar::square_mask(data.mask.as_ref(), frame, data.folder.framing, side)?;
    let mask = mask.map(|m| std::sync::Arc::new(keypoints::KeypointMask::new(m)));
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
    let p = protocol;
    let paths = even_sample(&data.folder.images, p.count);
    let pool = exec.pool()?;
    let rep_task = Task {
        dataset: "robotcar",
        measure: Measure::Repeatability,
        nms: &p.rep_nms,
        k: p.rep_k,
        border: p.border,
        eps: p.eps,
        figures: p.figures,
    };
    let match_nms = [p.match_nms];
    let match_task = Task { measure: Measure::Matching, nms: &match_nms, k: p.match_k, ..rep_task };
    let (rep, mc) = pool.install(|| -> Result<(Outcome, Outcome)> {
        // one size for both measures is one set of pairs, not the same pairs twice
        let sides: Vec<u32> =
            if p.rep_side == p.match_side { vec![p.rep_side] } else { vec![p.rep_side, p.match_side] };
        let bases = data.folder.load(&paths, &sides)?;
        let plans = plan(bases.len(), &data.test_bank, p.seed)?;
        let pairs = make_pairs(&bases, &sides, &data.folder.camera, data.folder.framing, &plans)?;
        if let Some(dir) = &data.inputs.export_pairs {
            datasets::pairs::export(dir, &pairs)?;
            exec.progress.note(&format!("exported {} pairs to {}", pairs.len(), dir.display()));
        }
        let warp_figure = pairs.iter().find(|q| q.warp.is_some() && q.size() == [p.rep_side; 2]).map(|q| {
            let warp = warp_lut::FisheyeWarp::new(q.camera.clone(), q.warp.expect("viewpoint pair"))?;
            let (fig, mean) = warp_lut::figure::figure3(&q.image_a, &warp)?;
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
        Ok((rep, mc))
    })?;
    let config = serde_json::json!({
        "images": data.images,
        "data": datasets::fisheye_set::DataSummary::of_folder(&data.images)?,
        "base_images": paths.len(),
        "camera": fisheye_camera::io::camera_to_json(&data.folder.camera, &Default::default())?,
        "camera_fit": data.folder.fit,
        "test_bank": {"path": data.inputs.test_bank, "seed": data.test_bank.seed, "warps": data.test_bank.len()},
        "train_bank": data.inputs.train_bank,
        "methods": methods.specs(),
        "networks": methods.networks(),
        "eps": p.eps,
        "border": p.border,
        "mask": data.inputs.mask,
        "framing": data.folder.framing,
        "seed": p.seed,
        "repeatability": {"size": [p.rep_side, p.rep_side], "nms": p.rep_nms, "k": p.rep_k},
        "M_c": {"size": [p.match_side, p.match_side], "nms": p.match_nms, "k": p.match_k},
    });
    Ok(session.report("eval-robotcar", data.sample, config, vec![rep, mc], robotcar_tables))
}

fn robotcar_tables(results: &[ResultRecord], config: &serde_json::Value) -> String {
    let size = size_of(results, "M_c");
    let label = crate::engine::fisheye_data_label(config);
    let paper = markdown_table(
        &format!("Table 2 as the paper reports it — viewpoint pairs, {label} ({size}, NMS = 8, k = 300)"),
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
    format!(
        "{}\n{}\n{}\n{paper}\n{t2}\n{}\n",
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
    fn table_2_is_laid_out_as_the_paper_with_n_and_definitions() {
        let r = vec![
            rec("viewpoint", "M_c", 0.6, 300),
            rec("viewpoint", "RMSE", 70.0, 300),
            rec("viewpoint", "RMSE_inliers", 1.0, 300),
            rec("illumination", "M_c", 0.8, 300),
        ];
        let md = robotcar_tables(&r, &serde_json::json!({"data": {"name": "woodscape"}, "camera_fit": null}));
        assert!(md.contains("Table 1 — detector repeatability, fisheye pairs of woodscape"), "{md}");
        let paper = md
            .split("### ")
            .find(|t| t.starts_with("Table 2 as the paper reports it"))
            .expect("paper layout");
        assert!(
            paper.contains("| method | M_c | RMSE |") && paper.contains("| m | **0.600** | **70.000** |"),
            "{paper}"
        );
        assert!(paper.contains("n = 300 pairs per value."), "{paper}");
        assert!(md.contains("inlier RMSE viewp.") && md.contains("outliers included"), "{md}");
        assert!(md.contains("*Repeatability*") && md.contains("*M_c*"), "{md}");
        assert!(md.contains("| method | θ < 30° NMS=4 | θ < 30° NMS=8 | 30–60° NMS=4 |"), "{md}");
    }
}
