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
    /// Paired comparisons asked for (`--compare A:B`); absent when none were.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub comparisons: Vec<Comparison>,
}

/// Bootstrap resamples and seed of every comparison (fixed, so a report is reproducible).
pub const COMPARISON_RESAMPLES: usize = 10_000;
pub const COMPARISON_SEED: u64 = 0x5eed_b007;

/// `a − b` for one metric column over the pairs both methods define, with its 95 % paired
/// bootstrap interval ([`metrics::paired_difference`]).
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

/// Every metric column of `a` that `b` has too, compared pair by pair (pairs matched by name).
pub fn compare(per_pair: &[PairRecord], a: &str, b: &str) -> Vec<Comparison> {
    type Column = (String, String, String, u32, usize);
    let key =
        |p: &PairRecord| -> Column { (p.dataset.clone(), p.subset.clone(), p.metric.clone(), p.nms, p.k) };
    let mut columns: Vec<Column> = Vec::new();
    let mut values: BTreeMap<(Column, String), [Option<f64>; 2]> = BTreeMap::new();
    for p in per_pair {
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
            let (va, vb): (Vec<_>, Vec<_>) =
                values.iter().filter(|((k, _), _)| *k == c).map(|(_, v)| (v[0], v[1])).unzip();
            let d = metrics::paired_difference(&va, &vb, COMPARISON_RESAMPLES, 0.95, COMPARISON_SEED)?;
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
                "\n### {} − {} (mean over pairs, 95 % paired bootstrap interval)\n\n\
                 | data | subset | metric | NMS | mean difference | interval | pairs |\n|---|---|---|---|---|---|---|\n",
                c.a, c.b
            ));
            last = Some(pair);
        }
        let d = &c.difference;
        let verdict = if d.low > 0.0 {
            " (above 0)"
        } else if d.high < 0.0 {
            " (below 0)"
        } else {
            ""
        };
        let caution = match &c.caution {
            Some(_) => format!(" — n = {} < {SMALL_SAMPLE}: unreliable", d.pairs),
            None => String::new(),
        };
        smallest = Some(smallest.map_or(d.pairs, |s| s.min(d.pairs)));
        md.push_str(&format!(
            "| {data} | {} | {} | {} | {:+.4} | [{:+.4}, {:+.4}]{verdict}{caution} | {} |\n",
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

/// Lower is better for the RMSEs, higher for every other metric.
fn higher_is_better(metric: &str) -> bool {
    !metric.starts_with("RMSE")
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
    format!("{v:.3}")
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
    pub fn add_comparison(&mut self, a: &str, b: &str) -> Result<()> {
        for m in [a, b] {
            anyhow::ensure!(
                self.report.results.iter().any(|r| r.method == m),
                "--compare {a}:{b}: no method named {m} in this run (its --methods)"
            );
        }
        let new = compare(&self.report.per_pair, a, b);
        self.markdown.push_str(&comparisons_markdown(&new, &self.report.data_used.name));
        self.report.comparisons.extend(new);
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
    std::fs::create_dir_all(dir).with_context(|| format!("creating report directory {}", dir.display()))?;
    let mut encoded = Vec::new();
    for (name, img) in figures {
        let mut bytes = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
            .with_context(|| format!("encoding figure {name}"))?;
        encoded.push((name, bytes));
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
        let c = compare(&per_pair, "a", "b");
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
        assert!(compare(&per_pair, "a", "nobody").is_empty());
    }
}
