//! `bench-hpatches`: repeatability (Table 1) and homography correctness H_c (Table 2) on HPatches or
//! the embedded sample set in its layout (`docs/conventions.md` §6).

use crate::data_used::DataUsed;
use crate::engine::{
    col, evaluate, repeatability_table, sample_paths, size_of, EvalPair, Measure, Outcome, Session, Task,
    DEFAULT_BORDER,
};
use crate::method::Methods;
use crate::progress::{Execution, Progress};
use crate::report::{markdown_table, shown_path, BenchReport, ResultRecord};
use anyhow::{Context, Result};
use datasets::hpatches::{ResizeMode, Sequence};
use datasets::Subset;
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

impl HpatchesProtocol {
    /// Every value the metrics can use: ε finite and > 0, NMS sides ≥ 1, k ≥ 1, sizes of at least
    /// 16 px, and a border that leaves pixels inside both sizes. Errors name the value.
    pub fn validate(&self) -> Result<()> {
        crate::engine::check_protocol(
            self.eps,
            self.border,
            &[
                ("repeatability", self.rep_size, &self.rep_nms, self.rep_k),
                ("H_c", self.hc_size, &[self.hc_nms], self.hc_k),
            ],
        )
    }
}

/// The sequences to evaluate.
pub struct HpatchesData {
    pub root: PathBuf,
    /// Whether they are the embedded sample data.
    pub sample: bool,
    pub sequences: Vec<Sequence>,
    /// Sequences in the folder (more than `sequences` with `max_sequences`).
    pub available: usize,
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
        let available = sequences.len();
        if let Some(m) = max_sequences {
            let mut kept = Vec::new();
            for prefix in ["i_", "v_"] {
                kept.extend(sequences.iter().filter(|s| s.name.starts_with(prefix)).take(m).cloned());
            }
            sequences = kept;
        }
        Ok(HpatchesData { root, sample, sequences, available })
    }

    /// The data's own name: `HPatches` for the official release folder, for the embedded sample set
    /// what it is ("HPatches-layout sample from N test-split photographs",
    /// [`datasets::samples::hpatches_sample_name`]), else the folder's name.
    pub fn name(&self) -> String {
        let folder = self.root.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if self.sample {
            datasets::samples::hpatches_sample_name(&self.root)
                .unwrap_or_else(|| "HPatches-layout sample".into())
        } else if folder == "hpatches-sequences-release" || folder.is_empty() {
            "HPatches".into()
        } else {
            folder
        }
    }
}

/// Imported features for HPatches are `DIR/<sequence>_<n>_<W>x<H>.npz` (`…_<W>x<H>_stretch.npz` with
/// stretch resizing), computed on image n of the sequence brought to W×H (320×240 for repeatability,
/// 640×480 for H_c).
///
/// `photos`: the photograph each sequence of the embedded sample shows (its pairs' cluster, as
/// several sequences may show one photograph); any other sequence is its own cluster.
fn hpatches_pairs(
    seqs: &[Sequence],
    size: [u32; 2],
    resize: ResizeMode,
    photos: Option<&std::collections::BTreeMap<String, String>>,
) -> Result<Vec<EvalPair>> {
    let pairs = datasets::hpatches::load_pairs(seqs, size, resize)?;
    pairs
        .into_iter()
        .map(|p| {
            let key = |n: usize| feature_key(&p.sequence, n, size, resize);
            let h = [
                [p.h[(0, 0)], p.h[(0, 1)], p.h[(0, 2)]],
                [p.h[(1, 0)], p.h[(1, 1)], p.h[(1, 2)]],
                [p.h[(2, 0)], p.h[(2, 1)], p.h[(2, 2)]],
            ];
            let sa = [p.image_a.width(), p.image_a.height()];
            let sb = [p.image_b.width(), p.image_b.height()];
            let mapping =
                Homography::new(h, sa, sb).with_context(|| format!("ground truth of {}", p.name()))?;
            ensure_shared_view(&mapping, &p)?;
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
                // the five pairs of a sequence share its first image and its scene (and the sample's
                // sequences of one photograph share that)
                clusters: vec![photos.and_then(|m| m.get(&p.sequence)).unwrap_or(&p.sequence).clone()],
            })
        })
        .collect()
}

/// A pair whose ground truth sends no pixel of image 1 (sampled on a 33 × 33 grid) into image n
/// shares no view: no metric has a point to count there, so its homography file is refused
/// rather than the pair silently dropped from every mean.
fn ensure_shared_view(mapping: &Homography, p: &datasets::hpatches::Pair) -> Result<()> {
    use warp_lut::ImageMapping;
    let ([wa, ha], [wb, hb]) = (mapping.size_a(), mapping.size_b());
    let inside =
        |q: [f64; 2]| q[0] >= -0.5 && q[1] >= -0.5 && q[0] < wb as f64 - 0.5 && q[1] < hb as f64 - 0.5;
    let grid = (0..=32).flat_map(|i| (0..=32).map(move |j| [i as f64 / 32.0, j as f64 / 32.0]));
    let shared = grid
        .map(|[u, v]| [u * (wa as f64 - 1.0), v * (ha as f64 - 1.0)])
        .any(|a| mapping.forward(a).is_some_and(inside));
    anyhow::ensure!(
        shared,
        "pair {}: its homography (H_1_{} of sequence {}) sends every pixel of image 1 outside image {}: \
         the images share no view, so the pair cannot be measured",
        p.name(),
        p.index,
        p.sequence,
        p.index
    );
    Ok(())
}

/// The key of image `n` of `sequence` brought to `size` by `resize` (see [`hpatches_pairs`]).
fn feature_key(sequence: &str, n: usize, size: [u32; 2], resize: ResizeMode) -> String {
    let suffix = match resize {
        ResizeMode::Crop => "",
        ResizeMode::Stretch => "_stretch",
    };
    format!("{sequence}_{n}_{}x{}{suffix}", size[0], size[1])
}

/// Before anything is evaluated: the protocol's values ([`HpatchesProtocol::validate`]), every
/// image large enough for both sizes, and every imported feature file both tables read.
fn check_inputs(p: &HpatchesProtocol, methods: &Methods, data: &HpatchesData) -> Result<()> {
    p.validate()?;
    for (size, what) in
        [(p.rep_size, "the repeatability size, --rep-size"), (p.hc_size, "the H_c size, --hc-size")]
    {
        datasets::hpatches::check_image_sizes(&data.sequences, size, what)?;
        let keys: Vec<(String, [u32; 2])> = data
            .sequences
            .iter()
            .flat_map(|s| {
                (1..=datasets::hpatches::IMAGES_PER_SEQUENCE)
                    .map(move |n| (feature_key(&s.name, n, size, p.resize), size))
            })
            .collect();
        methods.check_features(&keys)?;
    }
    Ok(())
}

/// Run the HPatches benchmark: every method, repeatability then H_c.
pub fn bench_hpatches(
    protocol: &HpatchesProtocol,
    methods: &Methods,
    data: &HpatchesData,
    exec: &Execution,
) -> Result<BenchReport> {
    check_inputs(protocol, methods, data)?;
    let session = Session::start();
    let pool = exec.pool()?;
    let p = protocol;
    let name = data.name();
    let rep_task = Task {
        dataset: "hpatches",
        label: &name,
        measure: Measure::Repeatability,
        nms: &p.rep_nms,
        k: p.rep_k,
        border: p.border,
        eps: p.eps,
        figures: p.figures,
    };
    let hc_nms = [p.hc_nms];
    let hc_task = Task { measure: Measure::Homography, nms: &hc_nms, k: p.hc_k, ..rep_task };
    let (rep, hc, used) = pool.install(|| -> Result<(Outcome, Outcome, DataUsed)> {
        let photos = datasets::samples::hpatches_sequence_photos(&data.root);
        let rep_pairs = hpatches_pairs(&data.sequences, p.rep_size, p.resize, photos.as_ref())?;
        let files: Vec<PathBuf> = data
            .sequences
            .iter()
            .flat_map(|s| (1..=datasets::hpatches::IMAGES_PER_SEQUENCE).map(|n| s.image_path(n)))
            .collect();
        let used = DataUsed::scan(&name, &data.root, data.available, &files);
        if let Some(w) = &used.warning {
            exec.progress.note(&format!("warning: {w}"));
        }
        let rep = evaluate(methods, &rep_pairs, &rep_task, &session.clock, exec.progress)?;
        drop(rep_pairs);
        let hc_pairs = hpatches_pairs(&data.sequences, p.hc_size, p.resize, photos.as_ref())?;
        let hc = evaluate(methods, &hc_pairs, &hc_task, &session.clock, exec.progress)?;
        Ok((rep, hc, used))
    })?;
    let opening = hpatches_opening(&used, data);
    let config = serde_json::json!({
        "hpatches": data.root,
        "data_name": name,
        "sequences": data.sequences.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "methods": methods.specs(),
        "networks": methods.networks(),
        "subpixel": methods.subpixel_record(),
        "eps": p.eps,
        "border": p.border,
        "seed": p.seed,
        "resize": p.resize.as_str(),
        "repeatability": {"size": p.rep_size, "nms": p.rep_nms, "k": p.rep_k},
        "H_c": {"size": p.hc_size, "nms": p.hc_nms, "k": p.hc_k, "ransac": "OpenCV-style RANSAC, 3 px"},
    });
    let threads = pool.current_num_threads();
    let parts = vec![rep, hc];
    Ok(session.report("bench-hpatches", data.sample, used, &opening, config, parts, threads, hpatches_tables))
}

/// The opening of the report: what data (by its own name, the sequences used), what pairs, what
/// each table measures and where its name comes from.
fn hpatches_opening(used: &DataUsed, data: &HpatchesData) -> String {
    let name = &used.name;
    let of = |subset: Subset| -> Vec<String> {
        data.sequences.iter().filter(|s| s.subset == subset).map(|s| s.name.clone()).collect()
    };
    let (illum, view) = (of(Subset::Illumination), of(Subset::Viewpoint));
    let list = |names: &[String]| crate::data_used::image_list(names);
    // the sample set by its name alone (it says what it is), a folder by its name in code style
    let name = if data.sample { format!("the {name}") } else { format!("`{name}`") };
    let sample = if let Some(how) = datasets::samples::hpatches_sample_description(&data.root) {
        format!(" (the embedded sample set in HPatches' layout, not HPatches itself: {how})")
    } else if data.sample {
        " (the embedded sample set in HPatches' layout, not HPatches itself)".to_string()
    } else {
        String::new()
    };
    format!(
        "**What was measured.** Every pair is image 1 of a sequence of {name}{sample} against one of \
         its images 2 to 6 (five pairs per sequence), with the sequence's homography as the true \
         correspondence: `i_*` sequences keep the camera still and change the illumination, `v_*` \
         sequences change the viewpoint of a planar scene. Table 1 measures *repeatability* — how many \
         of a detector's points it finds again in the other image — and Table 2 *homography \
         correctness* H_c — on how many pairs its descriptor matches give a homography within ε of the \
         true one. The tables are numbered as in the FisheyeSuperPoint paper (Konrad et al.), whose \
         HPatches benchmark this is.\n\n\
         Images used: {} sequences of the {} in {name} ({}), {} images each ({} images): {} illumination \
         ({}) and {} viewpoint ({}).",
        data.sequences.len(),
        used.available,
        shown_path(&data.root),
        datasets::hpatches::IMAGES_PER_SEQUENCE,
        used.images.len(),
        illum.len(),
        list(&illum),
        view.len(),
        list(&view),
    )
}

fn hpatches_tables(results: &[ResultRecord], config: &serde_json::Value) -> String {
    let size = size_of(results, "H_c");
    let label = config["data_name"].as_str().unwrap_or("HPatches");
    let paper = markdown_table(
        &format!(
            "Table 2 in the paper's layout — H_c over the viewpoint pairs, {label} ({size}, NMS = 8, \
             k = 1000)"
        ),
        results,
        &[col("hpatches", "H_c", "viewpoint", "H_c", 8)],
    );
    let t2 = markdown_table(
        &format!(
            "Table 2 by subset — homography estimation correctness H_c, {label} ({size}, NMS = 8, k = 1000)"
        ),
        results,
        &[
            col("hpatches", "illumination", "illumination", "H_c", 8),
            col("hpatches", "viewpoint", "viewpoint", "H_c", 8),
        ],
    );
    format!(
        "{}\n{}\n{paper}\n{t2}\n{}\n",
        repeatability_table("hpatches", label, results),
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
        let paper =
            md.split("### ").find(|t| t.starts_with("Table 2 in the paper's layout")).expect("paper layout");
        assert!(paper.contains("| m | **0.700** |") && paper.contains("n = 295 pairs per value."), "{paper}");
        assert!(md.contains("n (pairs per value): illumination 285, viewpoint 295."), "{md}");
        assert!(md.contains("*H_c*"), "{md}");
    }

    #[test]
    fn the_opening_names_the_folder_its_sequences_and_the_pairs() {
        let seq = |name: &str, subset| Sequence {
            name: name.into(),
            subset,
            dir: format!("/data/my-planar/{name}").into(),
            homographies: [nalgebra::Matrix3::identity(); 5],
        };
        let data = |root: &str, sample: bool| HpatchesData {
            root: root.into(),
            sample,
            sequences: vec![seq("i_a", Subset::Illumination), seq("v_b", Subset::Viewpoint)],
            available: 3,
        };
        assert_eq!(data("/d/hpatches-sequences-release", false).name(), "HPatches");
        assert_eq!(data("/d/hpatches-sequences-release", true).name(), "HPatches-layout sample");
        let mine = data("/data/my-planar", false);
        assert_eq!(mine.name(), "my-planar");
        let used =
            DataUsed { name: mine.name(), available: 3, images: vec!["x".into(); 12], ..Default::default() };
        let text = hpatches_opening(&used, &mine);
        assert!(
            text.starts_with("**What was measured.** Every pair is image 1 of a sequence of `my-planar`"),
            "{text}"
        );
        assert!(
            text.contains("homography as the true correspondence") && text.contains("Konrad et al."),
            "{text}"
        );
        assert!(text.contains("Images used: 2 sequences of the 3 in `my-planar`"), "{text}");
        assert!(
            text.contains("6 images each (12 images): 1 illumination (`i_a`) and 1 viewpoint (`v_b`)."),
            "{text}"
        );
    }
}
