//! `bench-hpatches`: repeatability (Table 1) and homography correctness H_c (Table 2) on HPatches or
//! the embedded sample set in its layout (`docs/conventions.md` §6).

use crate::engine::{
    col, evaluate, repeatability_table, sample_paths, size_of, EvalPair, Measure, Outcome, Session, Task,
    DEFAULT_BORDER,
};
use crate::method::Methods;
use crate::progress::{Execution, Progress};
use crate::report::{markdown_table, BenchReport, ResultRecord};
use anyhow::{Context, Result};
use datasets::hpatches::{ResizeMode, Sequence};
use std::path::{Path, PathBuf};
use warp_lut::Homography;

/// The HPatches protocol: image sizes, NMS sides, k and ε of each table.
#[derive(Clone, Debug, PartialEq)]
pub struct HpatchesProtocol {
    /// `[W, H]` for repeatability (the paper: 320×240).
    pub rep_size: [u32; 2],
    /// `[W, H]` for H_c (the paper: 640×480).
    pub hc_size: [u32; 2],
    /// How images are brought to those sizes (the SuperPoint evaluation: crop).
    pub resize: ResizeMode,
    pub rep_nms: Vec<u32>,
    pub rep_k: usize,
    pub hc_nms: u32,
    pub hc_k: usize,
    /// Points within this many pixels of the image edge are dropped, for every method alike, before
    /// the top k (the SuperPoint evaluation's `remove_borders`: 4).
    pub border: u32,
    /// Correct distance ε, pixels.
    pub eps: f64,
    /// Seed of the sample data (recorded in the report).
    pub seed: u64,
    /// Match figures per method and subset.
    pub figures: usize,
}

impl Default for HpatchesProtocol {
    fn default() -> Self {
        HpatchesProtocol {
            rep_size: [320, 240],
            hc_size: [640, 480],
            resize: ResizeMode::Crop,
            rep_nms: vec![4, 8],
            rep_k: 300,
            hc_nms: 8,
            hc_k: 1000,
            border: DEFAULT_BORDER,
            eps: metrics::DEFAULT_EPS,
            seed: 0,
            figures: 2,
        }
    }
}

/// The sequences to evaluate.
pub struct HpatchesData {
    pub root: PathBuf,
    /// Whether they are the embedded sample data.
    pub sample: bool,
    pub sequences: Vec<Sequence>,
}

impl HpatchesData {
    /// The HPatches root `root` (the official `hpatches-sequences-release` layout), or without one the
    /// embedded sample set (built into the cache with `seed`); at most `max_sequences` sequences of
    /// each subset.
    pub fn open(
        root: Option<&Path>,
        max_sequences: Option<usize>,
        seed: u64,
        progress: &dyn Progress,
    ) -> Result<Self> {
        let (root, sample) = match root {
            Some(r) => (r.to_path_buf(), datasets::samples::is_sample_data(r)),
            None => (sample_paths(seed, progress)?.hpatches, true),
        };
        let mut sequences = datasets::hpatches::load_sequences(&root)?;
        if let Some(m) = max_sequences {
            let mut kept = Vec::new();
            for prefix in ["i_", "v_"] {
                kept.extend(sequences.iter().filter(|s| s.name.starts_with(prefix)).take(m).cloned());
            }
            sequences = kept;
        }
        Ok(HpatchesData { root, sample, sequences })
    }
}

/// Imported features for HPatches are `DIR/<sequence>_<n>_<W>x<H>.npz` (`…_<W>x<H>_stretch.npz` with
/// stretch resizing), computed on image n of the sequence brought to W×H (320×240 for repeatability,
/// 640×480 for H_c).
fn hpatches_pairs(seqs: &[Sequence], size: [u32; 2], resize: ResizeMode) -> Result<Vec<EvalPair>> {
    let pairs = datasets::hpatches::load_pairs(seqs, size, resize)?;
    let suffix = match resize {
        ResizeMode::Crop => "",
        ResizeMode::Stretch => "_stretch",
    };
    pairs
        .into_iter()
        .map(|p| {
            let key = |n: usize| format!("{}_{}_{}x{}{suffix}", p.sequence, n, size[0], size[1]);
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
                mask: None,
                zones: None,
            })
        })
        .collect()
}

/// Run the HPatches benchmark: every method, repeatability then H_c.
pub fn bench_hpatches(
    protocol: &HpatchesProtocol,
    methods: &Methods,
    data: &HpatchesData,
    exec: &Execution,
) -> Result<BenchReport> {
    let session = Session::start();
    let pool = exec.pool()?;
    let p = protocol;
    let rep_task = Task {
        dataset: "hpatches",
        measure: Measure::Repeatability,
        nms: &p.rep_nms,
        k: p.rep_k,
        border: p.border,
        eps: p.eps,
        figures: p.figures,
    };
    let hc_nms = [p.hc_nms];
    let hc_task = Task { measure: Measure::Homography, nms: &hc_nms, k: p.hc_k, ..rep_task };
    let (rep, hc) = pool.install(|| -> Result<(Outcome, Outcome)> {
        let rep_pairs = hpatches_pairs(&data.sequences, p.rep_size, p.resize)?;
        let rep = evaluate(methods, &rep_pairs, &rep_task, &session.clock, exec.progress)?;
        drop(rep_pairs);
        let hc_pairs = hpatches_pairs(&data.sequences, p.hc_size, p.resize)?;
        let hc = evaluate(methods, &hc_pairs, &hc_task, &session.clock, exec.progress)?;
        Ok((rep, hc))
    })?;
    let config = serde_json::json!({
        "hpatches": data.root,
        "sequences": data.sequences.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "methods": methods.specs(),
        "networks": methods.networks(),
        "eps": p.eps,
        "border": p.border,
        "seed": p.seed,
        "resize": p.resize.as_str(),
        "repeatability": {"size": p.rep_size, "nms": p.rep_nms, "k": p.rep_k},
        "H_c": {"size": p.hc_size, "nms": p.hc_nms, "k": p.hc_k, "ransac": "OpenCV-style RANSAC, 3 px"},
    });
    Ok(session.report("bench-hpatches", data.sample, config, vec![rep, hc], hpatches_tables))
}

fn hpatches_tables(results: &[ResultRecord], _config: &serde_json::Value) -> String {
    let size = size_of(results, "H_c");
    let paper = markdown_table(
        &format!(
            "Table 2 as the paper reports it — H_c, HPatches viewpoint pairs ({size}, NMS = 8, k = 1000)"
        ),
        results,
        &[col("hpatches", "H_c", "viewpoint", "H_c", 8)],
    );
    let t2 = markdown_table(
        &format!(
            "Table 2 by subset — homography estimation correctness H_c, HPatches ({size}, NMS = 8, k = 1000)"
        ),
        results,
        &[
            col("hpatches", "illumination", "illumination", "H_c", 8),
            col("hpatches", "viewpoint", "viewpoint", "H_c", 8),
        ],
    );
    format!(
        "{}\n{}\n{paper}\n{t2}\n{}\n",
        repeatability_table("hpatches", "HPatches", results),
        crate::report::REPEATABILITY_DEFINITION,
        crate::report::HOMOGRAPHY_DEFINITION
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_2_gives_one_h_c_over_the_viewpoint_pairs() {
        let rec = |subset: &str, value: f64, pairs: usize| ResultRecord {
            method: "m".into(),
            dataset: "hpatches".into(),
            subset: subset.into(),
            metric: "H_c".into(),
            nms: 8,
            k: 1000,
            size: [640, 480],
            pairs,
            value,
        };
        let md = hpatches_tables(
            &[rec("viewpoint", 0.7, 295), rec("illumination", 0.9, 285)],
            &serde_json::Value::Null,
        );
        let paper = md
            .split("### ")
            .find(|t| t.starts_with("Table 2 as the paper reports it"))
            .expect("paper layout");
        assert!(paper.contains("| m | **0.700** |") && paper.contains("n = 295 pairs per value."), "{paper}");
        assert!(md.contains("n (pairs per value): illumination 285, viewpoint 295."), "{md}");
        assert!(md.contains("*H_c*"), "{md}");
    }
}
