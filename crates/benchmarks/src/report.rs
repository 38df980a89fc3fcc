//! The report model (`docs/formats.md` §4): `report.json` (flat result records + per-pair values +
//! configuration), `report.md` (the paper's Tables 1 and 2, best value in bold), `pairs.csv`,
//! `timing.json`, and figures.
//!
//! Everything is assembled in memory and written at the end, each file atomically, so a run that fails
//! halfway leaves no partial report.

use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Component, Path, PathBuf};

/// `path` as reports and summary lines print it: absolute, with no `.` or `..` and symbolic links
/// resolved for the part that exists (a path that does not exist yet keeps its remaining
/// components as given, `..` folded).
pub fn canonical_path(path: &Path) -> PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let absolute = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(path)).unwrap_or_else(|_| path.to_path_buf())
    };
    // fold `.` and `..` lexically, then resolve the longest prefix that exists
    let mut folded = PathBuf::new();
    for c in absolute.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                folded.pop();
            }
            other => folded.push(other),
        }
    }
    let mut rest = Vec::new();
    let mut head = folded.as_path();
    while let Some(parent) = head.parent() {
        rest.push(head.file_name().map(|n| n.to_os_string()).unwrap_or_default());
        if let Ok(mut p) = std::fs::canonicalize(parent) {
            p.extend(rest.iter().rev());
            return p;
        }
        head = parent;
    }
    folded
}

/// [`canonical_path`] as text: the one way a path is printed in a report or a summary line.
pub fn shown_path(path: &Path) -> String {
    canonical_path(path).display().to_string()
}

/// Below this many pairs a mean, a table's ranking or a bootstrap interval is flagged as unreliable.
pub const SMALL_SAMPLE: usize = 30;

/// The caution printed beside a value, a table or an interval over `n` pairs, when `n` is small.
pub fn small_sample_caution(n: usize) -> Option<String> {
    (n < SMALL_SAMPLE).then(|| {
        format!(
            "n = {n} < {SMALL_SAMPLE}: intervals are unreliable and differences between methods \
             may be chance"
        )
    })
}

/// One cell of the paper's tables.
#[derive(Clone, Debug, Serialize)]
pub struct ResultRecord {
    pub method: String,
    pub dataset: String,
    /// `illumination` or `viewpoint`.
    pub subset: String,
    /// `repeatability`, `H_c`, `M_c` or `RMSE`.
    pub metric: String,
    pub nms: u32,
    pub k: usize,
    /// `[width, height]` of the evaluated images.
    pub size: [u32; 2],
    /// Number of pairs the value averages (pairs skipped by the metric's rules excluded).
    pub pairs: usize,
    pub value: f64,
}

/// One pair's value of one metric.
#[derive(Clone, Debug, Serialize)]
pub struct PairRecord {
    pub method: String,
    pub dataset: String,
    pub subset: String,
    pub pair: String,
    pub metric: String,
    pub nms: u32,
    pub k: usize,
    /// `None` where the metric skips the pair (e.g. repeatability with N1 + N2 = 0).
    pub value: Option<f64>,
}

/// A whole report.
#[derive(Debug, Serialize)]
pub struct Report {
    pub command: String,
    pub version: String,
    /// True when the run used the embedded sample data rather than a real dataset.
    pub sample_data: bool,
    /// The data in words: its name, the images used, copies among them.
    pub data_used: crate::data_used::DataUsed,
    pub config: serde_json::Value,
    pub results: Vec<ResultRecord>,
    pub per_pair: Vec<PairRecord>,
    /// Pair name → what it was made from (source photographs, base frame, sequence): the clusters
    /// the comparisons resample.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub pair_clusters: BTreeMap<String, Vec<String>>,
    /// Seed studies asked for (`--compare-seeds A1:B1,A2:B2,…`); absent when none were.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub seed_studies: Vec<SeedStudy>,
    /// Paired comparisons asked for (`--compare A:B`); absent when none were.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub comparisons: Vec<Comparison>,
}

/// Bootstrap resamples and seed of every comparison (fixed, so a report is reproducible).
pub const COMPARISON_RESAMPLES: usize = 10_000;
pub const COMPARISON_SEED: u64 = 0x5eed_b007;

/// `a − b` for one metric column over the pairs both methods define, with its 95 % bootstrap
/// interval over the pairs' clusters ([`metrics::clustered_difference`]: source photographs,
/// sequences; a pair without clusters is its own).
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub a: String,
    pub b: String,
    pub dataset: String,
    pub subset: String,
    pub metric: String,
    pub nms: u32,
    pub k: usize,
    #[serde(flatten)]
    pub difference: metrics::DifferenceInterval,
    /// [`small_sample_caution`] of the pairs compared; absent at 30 pairs and more.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub caution: Option<String>,
}

/// Per-pair values that `pairs.csv` lists but comparisons leave out: eval-pose's errors, undefined
/// (infinite) where an estimate failed, so that a mean over the pairs both methods estimated would
/// drop each method's failures (their AUC columns compare the errors, failures included).
pub const NOT_COMPARED: [&str; 3] = ["pose_error_deg", "rotation_error_deg", "translation_error_deg"];

/// Every metric column of `a` that `b` has too, compared pair by pair (pairs matched by name),
/// resampling the clusters `clusters` gives each pair (absent: the pair alone).
pub fn compare(
    per_pair: &[PairRecord],
    clusters: &BTreeMap<String, Vec<String>>,
    a: &str,
    b: &str,
) -> Vec<Comparison> {
    type Column = (String, String, String, u32, usize);
    let key =
        |p: &PairRecord| -> Column { (p.dataset.clone(), p.subset.clone(), p.metric.clone(), p.nms, p.k) };
    let mut columns: Vec<Column> = Vec::new();
    let mut values: BTreeMap<(Column, String), [Option<f64>; 2]> = BTreeMap::new();
    for p in per_pair.iter().filter(|p| !NOT_COMPARED.contains(&p.metric.as_str())) {
        let side = if p.method == a {
            0
        } else if p.method == b {
            1
        } else {
            continue;
        };
        let k = key(p);
        if side == 0 && !columns.contains(&k) {
            columns.push(k.clone());
        }
        values.entry((k, p.pair.clone())).or_default()[side] = p.value;
    }
    columns
        .into_iter()
        .filter_map(|c| {
            let column: Vec<_> = values.iter().filter(|((k, _), _)| *k == c).collect();
            let va: Vec<_> = column.iter().map(|(_, v)| v[0]).collect();
            let vb: Vec<_> = column.iter().map(|(_, v)| v[1]).collect();
            let cl: Vec<Vec<String>> =
                column.iter().map(|((_, pair), _)| clusters.get(pair).cloned().unwrap_or_default()).collect();
            let d =
                metrics::clustered_difference(&va, &vb, &cl, COMPARISON_RESAMPLES, 0.95, COMPARISON_SEED)?;
            let caution = small_sample_caution(d.pairs);
            Some(Comparison {
                a: a.into(),
                b: b.into(),
                dataset: c.0,
                subset: c.1,
                metric: c.2,
                nms: c.3,
                k: c.4,
                difference: d,
                caution,
            })
        })
        .collect()
}

/// One metric column of a seed study: `A_s − B_s` for each training seed `s` (each with its
/// clustered interval, [`compare`]), and their mean and spread over the seeds.
#[derive(Clone, Debug, Serialize)]
pub struct SeedStudyColumn {
    pub dataset: String,
    pub subset: String,
    pub metric: String,
    pub nms: u32,
    pub k: usize,
    /// Per seed, in the order given: the comparison of that seed's two networks.
    pub seeds: Vec<Comparison>,
    /// Mean over the seeds of the per-seed mean differences.
    pub mean: f64,
    /// Sample standard deviation of the per-seed mean differences (n − 1; 0 for one seed).
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    /// `higher`: every seed's interval lies above 0 (A better, for a metric where higher is
    /// better — below 0 for the RMSEs); `lower`: every seed's lies on the other side; `no`:
    /// otherwise. What a claim of "A beats B" needs ([`SeedStudy`]).
    pub holds: String,
}

/// A seed study: the same comparison for networks trained with different seeds. A difference
/// between two recipes is claimed only when it holds for every seed, each interval resampling the
/// pairs' clusters (`docs/protocol.md`).
#[derive(Clone, Debug, Serialize)]
pub struct SeedStudy {
    /// `(A_s, B_s)` per seed.
    pub pairs: Vec<(String, String)>,
    pub columns: Vec<SeedStudyColumn>,
}

/// The seed study of `pairs` (`(A_s, B_s)`, one per seed) over every metric column all of them have.
pub fn seed_study(
    per_pair: &[PairRecord],
    clusters: &BTreeMap<String, Vec<String>>,
    pairs: &[(String, String)],
) -> SeedStudy {
    let per_seed: Vec<Vec<Comparison>> =
        pairs.iter().map(|(a, b)| compare(per_pair, clusters, a, b)).collect();
    let mut columns = Vec::new();
    if let Some(first) = per_seed.first() {
        for c in first {
            let same = |x: &&Comparison| {
                x.dataset == c.dataset
                    && x.subset == c.subset
                    && x.metric == c.metric
                    && x.nms == c.nms
                    && x.k == c.k
            };
            let seeds: Vec<Comparison> =
                per_seed.iter().filter_map(|list| list.iter().find(same).cloned()).collect();
            if seeds.len() != per_seed.len() {
                continue;
            }
            let means: Vec<f64> = seeds.iter().map(|s| s.difference.mean).collect();
            let n = means.len() as f64;
            let mean = means.iter().sum::<f64>() / n;
            let sd = if means.len() > 1 {
                (means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                0.0
            };
            let better = |s: &Comparison| {
                let d = &s.difference;
                d.clusters >= 2 && if higher_is_better(&s.metric) { d.low > 0.0 } else { d.high < 0.0 }
            };
            let worse = |s: &Comparison| {
                let d = &s.difference;
                d.clusters >= 2 && if higher_is_better(&s.metric) { d.high < 0.0 } else { d.low > 0.0 }
            };
            let holds = if seeds.iter().all(better) {
                "higher"
            } else if seeds.iter().all(worse) {
                "lower"
            } else {
                "no"
            };
            columns.push(SeedStudyColumn {
                dataset: c.dataset.clone(),
                subset: c.subset.clone(),
                metric: c.metric.clone(),
                nms: c.nms,
                k: c.k,
                mean,
                sd,
                min: means.iter().copied().fold(f64::INFINITY, f64::min),
                max: means.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                holds: holds.into(),
                seeds,
            });
        }
    }
    SeedStudy { pairs: pairs.to_vec(), columns }
}

/// A seed study as a Markdown table: per metric, each seed's difference with its interval, the mean
/// and spread over seeds, and whether the difference holds for every seed.
pub fn seed_study_markdown(study: &SeedStudy, data: &str) -> String {
    let names: Vec<String> = study.pairs.iter().map(|(a, b)| format!("{a} − {b}")).collect();
    let mut md = format!(
        "\n### Seed study: {} (per seed: mean difference [95 % clustered bootstrap]; over seeds: mean ± sd)\n\n\
         | data | subset | metric | NMS | {} | mean ± sd over {} seeds | holds for every seed |\n|---|---|---|---|{}---|---|\n",
        names.join(", "),
        names.join(" | "),
        study.pairs.len(),
        "---|".repeat(names.len()),
    );
    for c in &study.columns {
        let cells: Vec<String> = c
            .seeds
            .iter()
            .map(|s| {
                format!("{:+.4} [{:+.4}, {:+.4}]", s.difference.mean, s.difference.low, s.difference.high)
            })
            .collect();
        let holds = match c.holds.as_str() {
            "higher" => "yes: A better on every seed",
            "lower" => "reversed: B better on every seed",
            _ => "no",
        };
        md.push_str(&format!(
            "| {data} | {} | {} | {} | {} | {:+.4} ± {:.4} | {holds} |\n",
            c.subset,
            c.metric,
            c.nms,
            cells.join(" | "),
            c.mean,
            c.sd
        ));
    }
    md
}

/// The comparisons as Markdown tables, one per pair of methods; `data` names the data in the
/// table (the records' `dataset` is the benchmark's key). Rows over fewer than [`SMALL_SAMPLE`]
/// pairs carry the small-sample caution beside their interval, and a line under the table repeats it.
pub fn comparisons_markdown(comparisons: &[Comparison], data: &str) -> String {
    let mut md = String::new();
    let mut last = None;
    let mut smallest = None::<usize>;
    let close = |md: &mut String, smallest: Option<usize>| {
        if let Some(caution) = smallest.and_then(small_sample_caution) {
            md.push_str(&format!(
                "\n**Caution.** {caution}. With so few pairs a bootstrap interval is itself too narrow, \
                 so \"above 0\" or \"below 0\" is no evidence of a difference.\n"
            ));
        }
    };
    for c in comparisons {
        let pair = (c.a.as_str(), c.b.as_str());
        if last != Some(pair) {
            close(&mut md, smallest.take());
            md.push_str(&format!(
                "\n### {} − {} (mean over pairs, 95 % bootstrap interval over what the pairs were made from)\n\n\
                 | data | subset | metric | NMS | mean difference | interval | pairs | resampled |\n|---|---|---|---|---|---|---|---|\n",
                c.a, c.b
            ));
            last = Some(pair);
        }
        let d = &c.difference;
        let verdict = if d.clusters < 2 {
            " (one cluster: no interval)"
        } else if d.low > 0.0 {
            " (above 0)"
        } else if d.high < 0.0 {
            " (below 0)"
        } else {
            ""
        };
        let resampled = match d.resampled {
            "pairs" => "pairs".to_string(),
            how => format!("{} {how}", d.clusters),
        };
        let caution = match &c.caution {
            Some(_) => format!(" — n = {} < {SMALL_SAMPLE}: unreliable", d.pairs),
            None => String::new(),
        };
        smallest = Some(smallest.map_or(d.pairs, |s| s.min(d.pairs)));
        md.push_str(&format!(
            "| {data} | {} | {} | {} | {:+.4} | [{:+.4}, {:+.4}]{verdict}{caution} | {} | {resampled} |\n",
            c.subset, c.metric, c.nms, d.mean, d.low, d.high, d.pairs
        ));
    }
    close(&mut md, smallest);
    md
}

/// A column of a Markdown table: which records it shows.
pub struct Column {
    pub header: String,
    pub dataset: String,
    pub subset: String,
    pub metric: String,
    pub nms: u32,
}

/// The definitions printed under the tables of `report.md` (`docs/protocol.md` has the long form).
pub const REPEATABILITY_DEFINITION: &str = "*Repeatability*: each image keeps its k most confident points \
(after NMS) that the ground-truth mapping sends inside the other image; a point is repeated when a point of \
the other image lies within ε of its mapped position (both directions counted); the value is the repeated \
count over the points of both images, averaged over the n pairs.";
/// See [`REPEATABILITY_DEFINITION`].
pub const MATCHING_DEFINITION: &str = "*M_c* (matching correctness): each of the k first-image points is \
matched to the second-image point nearest in descriptor space; M_c is the fraction of matches within ε \
(d < ε) of the true position, averaged over the n pairs. *RMSE* is the paper's: √(mean d²) pooled over all \
n × k matches, outliers included — which is why values of 100 px and more occur; *inlier RMSE* pools only \
the matches with d < ε, the localisation error of the correct ones.";
/// See [`REPEATABILITY_DEFINITION`].
pub const HOMOGRAPHY_DEFINITION: &str = "*H_c* (homography correctness): mutual nearest-neighbour \
descriptor matches of the k points, a RANSAC homography (3 px), and the four image corners mapped by the \
estimated and the true homography; the pair is correct when their mean distance is ≤ ε; H_c is the \
fraction of correct pairs among the n.";

/// Lower is better for the RMSEs, errors and failure shares, higher for every other metric.
fn higher_is_better(metric: &str) -> bool {
    !(metric.starts_with("RMSE") || metric.contains("error") || metric == "failures")
}

/// A Markdown table: one row per method (in first-seen order), one column per [`Column`], the best
/// value of each column in bold, `–` where no record exists.
pub fn markdown_table(title: &str, results: &[ResultRecord], columns: &[Column]) -> String {
    let record = |m: &str, c: &Column| {
        results.iter().find(|r| {
            r.method == m
                && r.dataset == c.dataset
                && r.subset == c.subset
                && r.metric == c.metric
                && r.nms == c.nms
        })
    };
    let find = |m: &str, c: &Column| record(m, c).map(|r| r.value);
    // Methods with at least one cell in this table, in first-seen order.
    let mut methods: Vec<&str> = Vec::new();
    for r in results {
        if !methods.contains(&r.method.as_str()) && columns.iter().any(|c| find(&r.method, c).is_some()) {
            methods.push(&r.method);
        }
    }
    let mut s = format!("### {title}\n\n| method |");
    for c in columns {
        s.push_str(&format!(" {} |", c.header));
    }
    s.push_str("\n|---|");
    s.push_str(&"---:|".repeat(columns.len()));
    s.push('\n');
    let best: Vec<Option<f64>> = columns
        .iter()
        .map(|c| {
            let vals = methods.iter().filter_map(|m| find(m, c)).filter(|v| v.is_finite());
            if higher_is_better(&c.metric) {
                vals.fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.max(v))))
            } else {
                vals.fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.min(v))))
            }
        })
        .collect();
    for m in &methods {
        s.push_str(&format!("| {m} |"));
        for (c, b) in columns.iter().zip(&best) {
            match find(m, c) {
                Some(v) if Some(v) == *b => s.push_str(&format!(" **{}** |", fmt_value(v))),
                Some(v) => s.push_str(&format!(" {} |", fmt_value(v))),
                None => s.push_str(" – |"),
            }
        }
        s.push('\n');
    }
    s.push_str(&pair_count_line(columns, |c| {
        methods.iter().filter_map(|m| record(m, c)).map(|r| r.pairs).collect()
    }));
    s
}

/// The line under a table giving the number of pairs n each value averages: one number when every
/// cell shares it, else each column's (a range where the methods differ).
fn pair_count_line(columns: &[Column], counts: impl Fn(&Column) -> Vec<usize>) -> String {
    let ranges: Vec<Option<(usize, usize)>> = columns
        .iter()
        .map(|c| {
            let n = counts(c);
            Some((*n.iter().min()?, *n.iter().max()?))
        })
        .collect();
    let shown = |r: (usize, usize)| if r.0 == r.1 { r.0.to_string() } else { format!("{}–{}", r.0, r.1) };
    let present: Vec<(usize, usize)> = ranges.iter().flatten().copied().collect();
    // the caution follows the smallest n of the table (columns without pairs show no value)
    let caution = present
        .iter()
        .map(|r| r.0)
        .filter(|&n| n > 0)
        .min()
        .and_then(small_sample_caution)
        .map(|c| format!(" **Caution:** {c}."))
        .unwrap_or_default();
    match present.first() {
        None => String::new(),
        Some(&first) if present.iter().all(|&r| r == first) && first.0 == first.1 => {
            format!("\nn = {} pair{} per value.{caution}\n", first.0, if first.0 == 1 { "" } else { "s" })
        }
        Some(_) => {
            let parts: Vec<String> = columns
                .iter()
                .zip(&ranges)
                .filter_map(|(c, r)| r.map(|r| format!("{} {}", c.header, shown(r))))
                .collect();
            format!("\nn (pairs per value): {}.{caution}\n", parts.join(", "))
        }
    }
}

fn fmt_value(v: f64) -> String {
    if v == f64::INFINITY {
        "∞".into()
    } else {
        format!("{v:.3}")
    }
}

/// `pairs.csv`: one line per pair record, its `dataset` column naming the data (`data`: the
/// folder's own name, the fisheye set's split, HPatches) rather than the benchmark's key.
pub fn pairs_csv(per_pair: &[PairRecord], data: &str) -> String {
    let mut s = String::from("method,dataset,subset,pair,metric,nms,k,value\n");
    for p in per_pair {
        let v = p.value.map(|v| format!("{v}")).unwrap_or_default();
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            csv_field(&p.method),
            csv_field(data),
            p.subset,
            csv_field(&p.pair),
            p.metric,
            p.nms,
            p.k,
            v
        ));
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A finished benchmark: everything its report directory will hold.
pub struct BenchReport {
    pub report: Report,
    /// `report.md`.
    pub markdown: String,
    /// `timing.json`: the wall clock of the run, and the time summed over the worker threads in the
    /// methods' own detection (in all and per image, by method) and in the metrics (kept out of
    /// `report.json` so that the same inputs and seed give an identical `report.json`).
    pub timing: BTreeMap<String, f64>,
    /// PNG figures, by file name.
    pub figures: Vec<(String, image::RgbImage)>,
}

impl BenchReport {
    /// Add the paired comparison `a − b` of every metric column to the report and its Markdown;
    /// both methods must be in the report.
    /// A comparison that cannot be made is an error: a method with itself, a method not in the
    /// run, or two methods with no metric that both have on one pair (a method that produced no
    /// keypoint).
    pub fn add_comparison(&mut self, a: &str, b: &str) -> Result<()> {
        anyhow::ensure!(
            a != b,
            "--compare {a}:{b}: a method compared with itself; expected two different methods"
        );
        for m in [a, b] {
            anyhow::ensure!(
                self.report.results.iter().any(|r| r.method == m),
                "--compare {a}:{b}: no method named {m} in this run (its --methods)"
            );
        }
        let new = compare(&self.report.per_pair, &self.report.pair_clusters, a, b);
        if new.is_empty() {
            let valued = |m: &str| self.report.per_pair.iter().any(|p| p.method == m && p.value.is_some());
            let why = match (valued(a), valued(b)) {
                (false, _) => format!("{a} has no value on any pair (no keypoints?)"),
                (_, false) => format!("{b} has no value on any pair (no keypoints?)"),
                _ => "no metric has a value of both on one pair".to_string(),
            };
            anyhow::bail!("--compare {a}:{b} cannot be made: {why}");
        }
        self.markdown.push_str(&comparisons_markdown(&new, &self.report.data_used.name));
        self.report.comparisons.extend(new);
        Ok(())
    }

    /// Add a seed study ([`seed_study`]) of `pairs` (`(A_s, B_s)` per seed) to the report and its
    /// Markdown; every method must be in the report, and at least two seeds are needed.
    pub fn add_seed_study(&mut self, pairs: &[(String, String)]) -> Result<()> {
        anyhow::ensure!(pairs.len() >= 2, "--compare-seeds needs at least two A:B pairs (one per seed)");
        for (a, b) in pairs {
            for m in [a, b] {
                anyhow::ensure!(
                    self.report.results.iter().any(|r| &r.method == m),
                    "--compare-seeds {a}:{b}: no method named {m} in this run (its --methods)"
                );
            }
            anyhow::ensure!(a != b, "--compare-seeds {a}:{b}: a network compared with itself");
        }
        let study = seed_study(&self.report.per_pair, &self.report.pair_clusters, pairs);
        self.markdown.push_str(&seed_study_markdown(&study, &self.report.data_used.name));
        self.report.seed_studies.push(study);
        Ok(())
    }

    /// Write `report.json`, `report.md`, `pairs.csv`, `timing.json` and the figures into `dir`, each
    /// atomically (figures are encoded first, so a failing encoder writes nothing).
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_report(dir, &self.report, &self.markdown, &self.timing, &self.figures)
    }
}

fn write_report(
    dir: &Path,
    report: &Report,
    markdown: &str,
    timing: &BTreeMap<String, f64>,
    figures: &[(String, image::RgbImage)],
) -> Result<()> {
    atomic_file::create_folder(dir).context("writing the report")?;
    let mut encoded = Vec::new();
    for (name, img) in figures {
        encoded.push((name, atomic_file::png_bytes(img).with_context(|| format!("encoding figure {name}"))?));
    }
    let json = serde_json::to_vec_pretty(report).context("serialising report.json")?;
    atomic_file::write_bytes(&dir.join("report.json"), &json)?;
    atomic_file::write_bytes(&dir.join("report.md"), markdown.as_bytes())?;
    atomic_file::write_bytes(&dir.join("timing.json"), &serde_json::to_vec_pretty(timing)?)?;
    atomic_file::write_with(&dir.join("pairs.csv"), |w| {
        w.write_all(pairs_csv(&report.per_pair, &report.data_used.name).as_bytes()).map_err(Into::into)
    })?;
    for (name, bytes) in encoded {
        atomic_file::write_bytes(&dir.join(name), &bytes)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(method: &str, metric: &str, value: f64) -> ResultRecord {
        ResultRecord {
            method: method.into(),
            dataset: "d".into(),
            subset: "viewpoint".into(),
            metric: metric.into(),
            nms: 8,
            k: 300,
            size: [256, 256],
            pairs: 3,
            value,
        }
    }

    fn col(metric: &str) -> Column {
        Column {
            header: metric.into(),
            dataset: "d".into(),
            subset: "viewpoint".into(),
            metric: metric.into(),
            nms: 8,
        }
    }

    #[test]
    fn best_value_is_bold_max_for_scores_min_for_rmse() {
        let r =
            vec![rec("a", "M_c", 0.5), rec("b", "M_c", 0.7), rec("a", "RMSE", 1.2), rec("b", "RMSE", 1.5)];
        let md = markdown_table("T", &r, &[col("M_c"), col("RMSE")]);
        assert!(md.contains("| a | 0.500 | **1.200** |"), "{md}");
        assert!(md.contains("| b | **0.700** | 1.500 |"), "{md}");
        assert!(
            md.trim_end().ends_with(
                "n = 3 pairs per value. **Caution:** n = 3 < 30: intervals are unreliable and \
                 differences between methods may be chance."
            ),
            "{md}"
        );
        let many: Vec<ResultRecord> = r.into_iter().map(|x| ResultRecord { pairs: 30, ..x }).collect();
        let md = markdown_table("T", &many, &[col("M_c"), col("RMSE")]);
        assert!(md.trim_end().ends_with("n = 30 pairs per value."), "no caution from 30 pairs: {md}");
    }

    #[test]
    fn pair_counts_that_differ_are_given_per_column() {
        let mut r = vec![rec("a", "M_c", 0.5), rec("b", "M_c", 0.7), rec("a", "RMSE", 1.2)];
        r[1].pairs = 5;
        let md = markdown_table("T", &r, &[col("M_c"), col("RMSE")]);
        assert!(md.contains("n (pairs per value): M_c 3–5, RMSE 3."), "{md}");
        r.truncate(1);
        r[0].pairs = 1;
        assert!(markdown_table("T", &r, &[col("M_c")]).contains("n = 1 pair per value."));
    }

    #[test]
    fn missing_cells_are_dashes_and_csv_quotes() {
        let md = markdown_table("T", &[rec("a", "M_c", 0.5)], &[col("M_c"), col("H_c")]);
        assert!(md.contains("| a | **0.500** | – |"), "{md}");
        let csv = pairs_csv(
            &[PairRecord {
                method: "x,y".into(),
                dataset: "robotcar".into(),
                subset: "viewpoint".into(),
                pair: "p".into(),
                metric: "M_c".into(),
                nms: 8,
                k: 300,
                value: None,
            }],
            "my frames",
        );
        assert_eq!(
            csv.lines().nth(1).unwrap(),
            "\"x,y\",my frames,viewpoint,p,M_c,8,300,",
            "the data's name"
        );
    }

    #[test]
    fn a_seed_study_reports_each_seed_and_holds_only_when_every_seed_agrees() {
        // 40 pairs in 8 clusters of 5; per seed s the difference a_s − b_s on pair i is
        // offset_s + 0.01·(i mod 8 − 3.5)/3.5 (cluster-level spread only)
        let mut per_pair = Vec::new();
        let mut clusters = BTreeMap::new();
        let offsets = [("a1", "b1", 0.10), ("a2", "b2", 0.06), ("a3", "b3", -0.04)];
        for i in 0..40 {
            let name = format!("p{i}");
            clusters.insert(name.clone(), vec![format!("photo {}", i % 8)]);
            let wiggle = 0.01 * ((i % 8) as f64 - 3.5) / 3.5;
            for (a, b, off) in offsets {
                per_pair.push(pair(a, "viewpoint", &name, Some(0.5 + off + wiggle)));
                per_pair.push(pair(b, "viewpoint", &name, Some(0.5)));
            }
        }
        let two: Vec<(String, String)> = vec![("a1".into(), "b1".into()), ("a2".into(), "b2".into())];
        let study = seed_study(&per_pair, &clusters, &two);
        assert_eq!(study.columns.len(), 1);
        let c = &study.columns[0];
        assert_eq!(c.seeds.len(), 2);
        assert_eq!((c.seeds[0].difference.resampled, c.seeds[0].difference.clusters), ("clusters", 8));
        assert!((c.mean - 0.08).abs() < 1e-12, "mean of 0.10 and 0.06: {}", c.mean);
        assert!((c.sd - 0.02 * 2f64.sqrt()).abs() < 1e-12, "sd of two values 0.04 apart: {}", c.sd);
        assert!((c.min - 0.06).abs() < 1e-12 && (c.max - 0.10).abs() < 1e-12);
        assert_eq!(c.holds, "higher");
        let md = seed_study_markdown(&study, "frames");
        assert!(
            md.contains("a1 − b1, a2 − b2") && md.contains("+0.0800 ± 0.0283") && md.contains("yes"),
            "{md}"
        );
        // a third seed that reverses: the difference no longer holds
        let three: Vec<(String, String)> =
            offsets.iter().map(|(a, b, _)| (a.to_string(), b.to_string())).collect();
        assert_eq!(seed_study(&per_pair, &clusters, &three).columns[0].holds, "no");
    }

    fn pair(method: &str, subset: &str, name: &str, value: Option<f64>) -> PairRecord {
        PairRecord {
            method: method.into(),
            dataset: "d".into(),
            subset: subset.into(),
            pair: name.into(),
            metric: "M_c".into(),
            nms: 4,
            k: 300,
            value,
        }
    }

    #[test]
    fn comparisons_match_pairs_by_name_within_each_column() {
        // viewpoint: a − b = 0.1 on p0, 0.3 on p1 (listed in another order), p2 undefined for b
        let mut per_pair = vec![
            pair("a", "viewpoint", "p0", Some(0.5)),
            pair("a", "viewpoint", "p1", Some(0.6)),
            pair("a", "viewpoint", "p2", Some(0.9)),
            pair("b", "viewpoint", "p1", Some(0.3)),
            pair("b", "viewpoint", "p0", Some(0.4)),
            pair("b", "viewpoint", "p2", None),
            pair("c", "viewpoint", "p0", Some(0.0)),
        ];
        // illumination: a always 0.2 below b
        for i in 0..5 {
            per_pair.push(pair("a", "illumination", &format!("q{i}"), Some(0.1 * i as f64)));
            per_pair.push(pair("b", "illumination", &format!("q{i}"), Some(0.1 * i as f64 + 0.2)));
        }
        let c = compare(&per_pair, &BTreeMap::new(), "a", "b");
        assert_eq!(c.len(), 2);
        let (v, il) = (&c[0], &c[1]);
        assert_eq!((v.subset.as_str(), v.difference.pairs), ("viewpoint", 2));
        assert!((v.difference.mean - 0.2).abs() < 1e-12);
        assert!(v.difference.low >= 0.1 - 1e-12 && v.difference.high <= 0.3 + 1e-12);
        assert_eq!((il.subset.as_str(), il.difference.pairs), ("illumination", 5));
        assert!((il.difference.mean + 0.2).abs() < 1e-12 && il.difference.high < 0.0);
        let md = comparisons_markdown(&c, "frames");
        assert!(md.contains("a − b") && md.contains("(below 0)"), "{md}");
        assert!(md.contains("| frames | viewpoint |"), "the data by its name: {md}");
        // n = 2 and 5 pairs: every interval carries the caution, and the table says why
        assert!(md.contains("(below 0) — n = 5 < 30: unreliable"), "{md}");
        assert!(md.contains("n = 2 < 30: intervals are unreliable"), "{md}");
        assert_eq!(c[0].caution.as_deref(), small_sample_caution(2).as_deref());
        let json = serde_json::to_value(&c[0]).unwrap();
        assert!(json["caution"].as_str().unwrap().contains("unreliable"), "{json}");
        assert!(compare(&per_pair, &BTreeMap::new(), "a", "nobody").is_empty());
    }
}
