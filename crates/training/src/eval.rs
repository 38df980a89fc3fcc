//! Detector evaluation on a held-out synthetic set: precision–recall over all detections of all
//! images ranked by score, and average precision (rpautrat's `compute_ap`:
//! `AP = Σ (rᵢ − rᵢ₋₁)·pᵢ`). A detection is correct when an as yet unmatched ground-truth point lies
//! within the correct distance (px); detections of an image are matched greedily, best score first.
//! Reported for the whole set and per shape type.

use anyhow::Result;
use keypoints::Detector;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use synthetic_shapes::{Sample, ShapeKind};

/// `(score, correct)` of every detection of one image, and the image's ground-truth count.
pub fn match_image(points: &[[f32; 2]], scores: &[f32], gt: &[[f32; 2]], dist: f32) -> Vec<(f32, bool)> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    let mut used = vec![false; gt.len()];
    order
        .into_iter()
        .map(|i| {
            let p = points[i];
            let best = gt
                .iter()
                .enumerate()
                .filter(|(j, _)| !used[*j])
                .map(|(j, g)| (j, (g[0] - p[0]).hypot(g[1] - p[1])))
                .filter(|&(_, d)| d <= dist)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((j, _)) = best {
                used[j] = true;
            }
            (scores[i], best.is_some())
        })
        .collect()
}

/// Precision–recall summary of a set of scored detections against `n_gt` ground-truth points.
#[derive(Clone, Debug, Serialize)]
pub struct PrSummary {
    /// Average precision; `None` when there is no ground truth.
    pub ap: Option<f64>,
    pub ground_truth: usize,
    pub detections: usize,
    /// Precision and recall when every detection is kept.
    pub precision: f64,
    pub recall: f64,
    /// The curve, subsampled to at most 101 points `(recall, precision)`.
    pub curve: Vec<(f64, f64)>,
}

pub fn pr_summary(mut dets: Vec<(f32, bool)>, n_gt: usize) -> PrSummary {
    dets.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut tp, mut ap, mut prev_r) = (0usize, 0.0f64, 0.0f64);
    let mut curve = Vec::with_capacity(dets.len());
    for (i, &(_, ok)) in dets.iter().enumerate() {
        tp += ok as usize;
        let p = tp as f64 / (i + 1) as f64;
        let r = if n_gt > 0 { tp as f64 / n_gt as f64 } else { 0.0 };
        ap += (r - prev_r) * p;
        prev_r = r;
        curve.push((r, p));
    }
    let stride = (curve.len() / 100).max(1);
    let sub: Vec<(f64, f64)> = curve.iter().step_by(stride).copied().chain(curve.last().copied()).collect();
    PrSummary {
        ap: (n_gt > 0).then_some(ap),
        ground_truth: n_gt,
        detections: dets.len(),
        precision: if dets.is_empty() { 0.0 } else { tp as f64 / dets.len() as f64 },
        recall: if n_gt > 0 { tp as f64 / n_gt as f64 } else { 0.0 },
        curve: sub,
    }
}

/// One method's results.
#[derive(Clone, Debug, Serialize)]
pub struct MethodResult {
    pub method: String,
    pub all: PrSummary,
    pub per_type: BTreeMap<ShapeKind, PrSummary>,
}

/// Evaluate `detector` on `samples` (8-bit images, as every detector sees them).
pub fn evaluate(
    detector: &dyn Detector,
    samples: &[Sample],
    nms: u32,
    k: usize,
    dist: f32,
) -> Result<MethodResult> {
    let per_image: Vec<Vec<(f32, bool)>> = samples
        .par_iter()
        .map(|s| {
            let det = detector.detect(&s.to_gray8(), nms, k)?;
            Ok(match_image(&det.points, &det.scores, &s.keypoints, dist))
        })
        .collect::<Result<_>>()?;
    let mut by_type: BTreeMap<ShapeKind, (Vec<(f32, bool)>, usize)> = BTreeMap::new();
    for (s, d) in samples.iter().zip(&per_image) {
        let e = by_type.entry(s.kind).or_default();
        e.0.extend_from_slice(d);
        e.1 += s.keypoints.len();
    }
    let n_gt = samples.iter().map(|s| s.keypoints.len()).sum();
    Ok(MethodResult {
        method: detector.name().to_string(),
        all: pr_summary(per_image.into_iter().flatten().collect(), n_gt),
        per_type: by_type.into_iter().map(|(k, (d, n))| (k, pr_summary(d, n))).collect(),
    })
}

/// A Markdown table: one row per method, AP of the whole set then per shape type (`–` where a type
/// has no ground truth), then precision/recall with every detection kept.
pub fn markdown_table(results: &[MethodResult]) -> String {
    let kinds: Vec<ShapeKind> = ShapeKind::ALL
        .into_iter()
        .filter(|k| results.iter().any(|r| r.per_type.get(k).is_some_and(|s| s.ground_truth > 0)))
        .collect();
    let fmt =
        |s: Option<&PrSummary>| s.and_then(|s| s.ap).map(|v| format!("{v:.3}")).unwrap_or_else(|| "–".into());
    let mut out = String::from("| method | mAP (all) |");
    for k in &kinds {
        out.push_str(&format!(" {k} |"));
    }
    out.push_str(" precision | recall |\n|---|---|");
    out.push_str(&"---|".repeat(kinds.len() + 2));
    out.push('\n');
    for r in results {
        out.push_str(&format!("| {} | {} |", r.method, fmt(Some(&r.all))));
        for k in &kinds {
            out.push_str(&format!(" {} |", fmt(r.per_type.get(k))));
        }
        out.push_str(&format!(" {:.3} | {:.3} |\n", r.all.precision, r.all.recall));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_matching_by_score_uses_each_ground_truth_once() {
        let gt = [[10.0, 10.0], [30.0, 30.0]];
        // Two detections near the first point: only the better-scored one is correct.
        let pts = [[10.5, 10.0], [11.0, 11.0], [30.0, 32.5], [50.0, 50.0]];
        let scores = [0.5, 0.9, 0.4, 0.8];
        let m = match_image(&pts, &scores, &gt, 2.0);
        assert_eq!(m, vec![(0.9, true), (0.8, false), (0.5, false), (0.4, false)]);
    }

    #[test]
    fn average_precision_hand_computed() {
        // Ranked: T, F, T with 4 ground-truth points: recall steps 0.25 at p = 1 and 0.25 at p = 2/3.
        let s = pr_summary(vec![(0.9, true), (0.5, true), (0.7, false)], 4);
        assert!((s.ap.unwrap() - (0.25 + 0.25 * 2.0 / 3.0)).abs() < 1e-12);
        assert!((s.precision - 2.0 / 3.0).abs() < 1e-12 && (s.recall - 0.5).abs() < 1e-12);
        let perfect = pr_summary(vec![(0.3, true), (0.2, true)], 2);
        assert_eq!(perfect.ap, Some(1.0));
        assert_eq!(pr_summary(vec![(0.3, false)], 0).ap, None);
    }
}
