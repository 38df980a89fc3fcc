//! Non-maximum suppression and top-k selection (`docs/conventions.md` §5, §8).
//!
//! The benchmarks' NMS (`docs/conventions.md` §5) is [`box_nms`]: the greedy box suppression of the SuperPoint reference code
//! (rpautrat/SuperPoint `box_nms`, i.e. `tf.image.non_max_suppression` on boxes of side `nms` px).
//! [`maxpool_nms`] is a faster, different approximation for training-time decoding only.
//!
//! All coordinates are pixels `[x, y]` (`docs/conventions.md` §1); score maps are row-major `height × width`.

use crate::{Descriptors, Detections};
use rayon::slice::ParallelSliceMut;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Default IoU threshold of the box NMS (`docs/conventions.md` §5): a box is suppressed when its IoU with a kept box
/// exceeds this.
pub const NMS_IOU: f32 = 0.1;

/// Order of candidates: descending score, ties by input order; NaN scores sort last.
fn descending_order(scores: &[f32]) -> Vec<usize> {
    let key = |s: f32| if s.is_nan() { f32::NEG_INFINITY } else { s };
    let mut order: Vec<usize> = (0..scores.len()).collect();
    // Stable sort: equal scores keep their input order.
    order.sort_by(|&a, &b| key(scores[b]).total_cmp(&key(scores[a])));
    order
}

/// IoU of two axis-aligned squares of side `s` whose centres differ by `(dx, dy)`.
fn square_iou(dx: f64, dy: f64, s: f64) -> f64 {
    let wx = (s - dx.abs()).max(0.0);
    let wy = (s - dy.abs()).max(0.0);
    let inter = wx * wy;
    inter / (2.0 * s * s - inter)
}

/// Uniform grid of kept box centres, cell side ≥ box side, so only the 3×3 cells around a point can
/// hold boxes that overlap its own.
struct KeptGrid {
    origin: [f64; 2],
    cell: f64,
    cols: usize,
    rows: usize,
    cells: Vec<Vec<[f64; 2]>>,
}

impl KeptGrid {
    /// A grid over `[lo, hi]` (pixels) for boxes of side `side`, about `n` points.
    fn new(lo: [f64; 2], hi: [f64; 2], side: f64, n: usize) -> Self {
        // Cap the grid at ~4 cells per point: with sparse far-apart points the cells just get coarser.
        let budget = (4 * n).max(16) as f64;
        let mut cell = side;
        let extent =
            |cell: f64| ((hi[0] - lo[0]) / cell + 1.0).floor() * ((hi[1] - lo[1]) / cell + 1.0).floor();
        while extent(cell) > budget {
            cell *= 2.0;
        }
        let cols = ((hi[0] - lo[0]) / cell) as usize + 1;
        let rows = ((hi[1] - lo[1]) / cell) as usize + 1;
        KeptGrid { origin: lo, cell, cols, rows, cells: vec![Vec::new(); cols * rows] }
    }

    /// A grid over the bounding box of the finite points.
    fn around(points: &[[f32; 2]], side: f64) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c] as f64);
                hi[c] = hi[c].max(p[c] as f64);
            }
        }
        if lo[0] > hi[0] {
            (lo, hi) = ([0.0; 2], [0.0; 2]);
        }
        KeptGrid::new(lo, hi, side, points.len())
    }

    fn cell_of(&self, p: [f64; 2]) -> (usize, usize) {
        let cx = ((p[0] - self.origin[0]) / self.cell).floor().clamp(0.0, (self.cols - 1) as f64) as usize;
        let cy = ((p[1] - self.origin[1]) / self.cell).floor().clamp(0.0, (self.rows - 1) as f64) as usize;
        (cx, cy)
    }

    fn insert(&mut self, p: [f64; 2]) {
        let (cx, cy) = self.cell_of(p);
        self.cells[cy * self.cols + cx].push(p);
    }

    /// Whether any kept box within one cell of `p` satisfies `pred(kept)`.
    fn any_near(&self, p: [f64; 2], mut pred: impl FnMut([f64; 2]) -> bool) -> bool {
        let (cx, cy) = self.cell_of(p);
        for y in cy.saturating_sub(1)..=(cy + 1).min(self.rows - 1) {
            for x in cx.saturating_sub(1)..=(cx + 1).min(self.cols - 1) {
                if self.cells[y * self.cols + x].iter().any(|&q| pred(q)) {
                    return true;
                }
            }
        }
        false
    }
}

/// The greedy core of box NMS: visit candidates in `order` (best first), keep each unless its box
/// overlaps a kept box with IoU `> iou`. Kept candidates for which `wanted` holds are returned,
/// at most `limit` of them; unwanted kept ones still suppress their neighbours.
fn greedy_nms(
    order: impl Iterator<Item = usize>,
    pos: impl Fn(usize) -> [f64; 2],
    mut grid: KeptGrid,
    side: f64,
    iou: f64,
    wanted: impl Fn(usize) -> bool,
    limit: usize,
) -> Vec<usize> {
    let mut out = Vec::new();
    if limit == 0 {
        return out;
    }
    for i in order {
        let p = pos(i);
        if side > 0.0 && grid.any_near(p, |q| square_iou(p[0] - q[0], p[1] - q[1], side) > iou) {
            continue;
        }
        if side > 0.0 {
            grid.insert(p);
        }
        if wanted(i) {
            out.push(i);
            if out.len() == limit {
                break;
            }
        }
    }
    out
}

/// Box NMS of `docs/conventions.md` §5 (rpautrat/SuperPoint `box_nms`).
///
/// Each point `[x, y]` (pixels) gets a square box of side `nms` px centred on it. Points are
/// visited by descending score (ties in input order, NaN last); a point is kept unless its box has
/// an IoU strictly greater than `iou` with an already kept box. Returns the kept indices, best
/// first. With `nms = 0` boxes have no area and nothing is suppressed (as in TensorFlow's NMS).
/// Points with non-finite coordinates are dropped.
///
/// Runs in `O(n log n)`: kept boxes are bucketed in a grid, so each point checks only neighbours.
pub fn box_nms(points: &[[f32; 2]], scores: &[f32], nms: u32, iou: f32) -> Vec<usize> {
    assert_eq!(points.len(), scores.len(), "box_nms: one score per point");
    let finite = |i: usize| points[i][0].is_finite() && points[i][1].is_finite();
    let order = descending_order(scores).into_iter().filter(|&i| finite(i));
    let grid = KeptGrid::around(points, nms.max(1) as f64);
    let pos = |i: usize| [points[i][0] as f64, points[i][1] as f64];
    greedy_nms(order, pos, grid, nms as f64, iou as f64, |_| true, usize::MAX)
}

/// Sort key of a dense candidate: ascending key = descending score (positive floats order like
/// their bit patterns), then ascending row-major index.
fn dense_key(score: f32, index: usize) -> u64 {
    ((!score.to_bits()) as u64) << 32 | index as u64
}

/// NMS candidates of a dense score map (`docs/conventions.md` §8): every pixel with score `> 0` (NaN excluded), as
/// `[x, y]` = (column, row) and its score, sorted by descending score, ties in row-major order.
pub fn dense_candidates(map: &[f32], width: usize, height: usize) -> (Vec<[f32; 2]>, Vec<f32>) {
    assert_eq!(map.len(), width * height, "dense_candidates: map is not width × height");
    assert!(map.len() <= u32::MAX as usize, "dense_candidates: map too large");
    let mut keys: Vec<u64> = (0..map.len()).filter(|&i| map[i] > 0.0).map(|i| dense_key(map[i], i)).collect();
    keys.par_sort_unstable();
    let idx = keys.iter().map(|&k| (k & 0xffff_ffff) as usize);
    let points = idx.clone().map(|i| [(i % width) as f32, (i / width) as f32]).collect();
    let scores = idx.map(|i| map[i]).collect();
    (points, scores)
}

/// Whether `p` lies at least `border` px inside a `width × height` image, i.e.
/// `border ≤ x < width − border` and likewise for `y`.
fn inside_border(p: [f32; 2], width: usize, height: usize, border: u32) -> bool {
    let b = border as f32;
    p[0] >= b && p[1] >= b && p[0] < width as f32 - b && p[1] < height as f32 - b
}

/// Detections of a dense score map: [`dense_candidates`] → [`box_nms`] (side `nms`, IoU 0.1) →
/// drop points within `border` px of the image edge (`0` keeps all; dropped points still suppress
/// their neighbours) → the best `k`, best first. No descriptors are attached.
///
/// Candidates are drawn lazily from a heap, so only as many are ordered as the first `k` survivors
/// need.
pub fn select_from_score_map(
    map: &[f32],
    width: usize,
    height: usize,
    nms: u32,
    k: usize,
    border: u32,
) -> Detections {
    assert_eq!(map.len(), width * height, "select_from_score_map: map is not width × height");
    assert!(map.len() <= u32::MAX as usize, "select_from_score_map: map too large");
    let keys: Vec<Reverse<u64>> =
        (0..map.len()).filter(|&i| map[i] > 0.0).map(|i| Reverse(dense_key(map[i], i))).collect();
    let mut heap = BinaryHeap::from(keys);
    let order = std::iter::from_fn(move || heap.pop().map(|Reverse(key)| (key & 0xffff_ffff) as usize));
    let point = |i: usize| [(i % width) as f32, (i / width) as f32];
    let pos = |i: usize| [(i % width) as f64, (i / width) as f64];
    let hi = [width.saturating_sub(1) as f64, height.saturating_sub(1) as f64];
    let grid = KeptGrid::new([0.0; 2], hi, nms.max(1) as f64, width * height);
    let wanted = |i: usize| inside_border(point(i), width, height, border);
    let chosen = greedy_nms(order, pos, grid, nms as f64, NMS_IOU as f64, wanted, k);
    Detections {
        points: chosen.iter().map(|&i| point(i)).collect(),
        scores: chosen.iter().map(|&i| map[i]).collect(),
        descriptors: None,
    }
}

/// Rows `idx` of `desc`, in that order.
pub fn gather_descriptors(desc: &Descriptors, idx: &[usize]) -> Descriptors {
    match desc {
        Descriptors::Float { dim, data } => Descriptors::Float {
            dim: *dim,
            data: idx.iter().flat_map(|&i| data[i * dim..(i + 1) * dim].iter().copied()).collect(),
        },
        Descriptors::Binary { bytes, data } => Descriptors::Binary {
            bytes: *bytes,
            data: idx.iter().flat_map(|&i| data[i * bytes..(i + 1) * bytes].iter().copied()).collect(),
        },
    }
}

/// Subset of `det` given by `idx` (in that order), descriptors kept aligned.
pub fn gather_detections(det: &Detections, idx: &[usize]) -> Detections {
    Detections {
        points: idx.iter().map(|&i| det.points[i]).collect(),
        scores: idx.iter().map(|&i| det.scores[i]).collect(),
        descriptors: det.descriptors.as_ref().map(|d| gather_descriptors(d, idx)),
    }
}

/// The first `k` points of `det` (best first) at least `border` px inside a `size = [W, H]` image,
/// in their order, descriptors kept aligned.
pub fn keep_inside_border(det: &Detections, size: [u32; 2], border: u32, k: usize) -> Detections {
    let (w, h) = (size[0] as usize, size[1] as usize);
    let kept: Vec<usize> =
        (0..det.len()).filter(|&i| inside_border(det.points[i], w, h, border)).take(k).collect();
    gather_detections(det, &kept)
}

/// The indices of the points that box NMS (side `nms`, IoU 0.1) keeps, then the first `k` of them
/// at least `border` px inside a `size = [W, H]` image, best first: what [`select_points`] followed
/// by [`keep_inside_border`] keeps, for a detector that reports other positions for the chosen
/// points than it selected them at (SIFT's sub-pixel positions, chosen at their pixels).
pub fn select_indices(
    points: &[[f32; 2]],
    scores: &[f32],
    nms: u32,
    k: usize,
    size: [u32; 2],
    border: u32,
) -> Vec<usize> {
    let (w, h) = (size[0] as usize, size[1] as usize);
    box_nms(points, scores, nms, NMS_IOU)
        .into_iter()
        .filter(|&i| inside_border(points[i], w, h, border))
        .take(k)
        .collect()
}

/// Box NMS (side `nms`, IoU 0.1) and top-`k` for sparse detectors (SIFT, ORB, imported features):
/// returns the kept points best first, their descriptors kept aligned.
pub fn select_points(det: Detections, nms: u32, k: usize) -> Detections {
    let mut kept = box_nms(&det.points, &det.scores, nms, NMS_IOU);
    kept.truncate(k);
    gather_detections(&det, &kept)
}

/// Max-pool NMS for training-time decoding (NOT the box NMS of `docs/conventions.md` §5, which is [`box_nms`]): a pixel
/// survives when its score is `> 0` and equal to the maximum of the `(2·radius+1)²` window around it
/// (clipped at the image border); every other pixel is set to 0. Plateaus keep all their pixels.
/// Separable: `O(width·height·radius)`.
pub fn maxpool_nms(map: &[f32], width: usize, height: usize, radius: usize) -> Vec<f32> {
    assert_eq!(map.len(), width * height, "maxpool_nms: map is not width × height");
    let mut rows = vec![0f32; map.len()];
    for y in 0..height {
        let line = &map[y * width..(y + 1) * width];
        for x in 0..width {
            let lo = x.saturating_sub(radius);
            let hi = (x + radius).min(width - 1);
            rows[y * width + x] = line[lo..=hi].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        }
    }
    let mut out = vec![0f32; map.len()];
    for y in 0..height {
        let lo = y.saturating_sub(radius);
        let hi = (y + radius).min(height - 1);
        for x in 0..width {
            let m = (lo..=hi).map(|yy| rows[yy * width + x]).fold(f32::NEG_INFINITY, f32::max);
            let v = map[y * width + x];
            if v > 0.0 && v >= m {
                out[y * width + x] = v;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keep_inside_border_keeps_order_and_descriptors_and_counts_k_after_the_border() {
        let det = Detections {
            points: vec![[1.0, 5.0], [5.0, 5.0], [6.0, 8.5], [5.0, 9.0], [9.0, 9.0]],
            scores: vec![0.9, 0.8, 0.7, 0.6, 0.5],
            descriptors: Some(Descriptors::Float { dim: 1, data: vec![0.0, 1.0, 2.0, 3.0, 4.0] }),
        };
        // 12×10 image, border 2: x in [2, 10), y in [2, 8) — (1, 5), (6, 8.5), (5, 9) are outside
        let got = keep_inside_border(&det, [12, 10], 2, 5);
        assert_eq!(got.points, vec![[5.0, 5.0]]);
        let got = keep_inside_border(&det, [12, 10], 1, 2);
        assert_eq!(got.points, vec![[1.0, 5.0], [5.0, 5.0]]);
        assert_eq!(got.descriptors, Some(Descriptors::Float { dim: 1, data: vec![0.0, 1.0] }));
        assert_eq!(keep_inside_border(&det, [12, 10], 0, 9), det);
    }
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Reference O(n²) greedy NMS written directly from the definition.
    fn naive_box_nms(points: &[[f32; 2]], scores: &[f32], nms: u32, iou: f32) -> Vec<usize> {
        let order = descending_order(scores);
        let s = nms as f64;
        let mut kept: Vec<usize> = Vec::new();
        for i in order {
            let ok = kept.iter().all(|&j| {
                let dx = (points[i][0] - points[j][0]).abs() as f64;
                let dy = (points[i][1] - points[j][1]).abs() as f64;
                let inter = (s - dx).max(0.0) * (s - dy).max(0.0);
                let union = 2.0 * s * s - inter;
                union <= 0.0 || inter / union <= iou as f64
            });
            if ok {
                kept.push(i);
            }
        }
        kept
    }

    #[test]
    fn select_indices_keeps_what_select_points_and_the_border_rule_keep() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..50 {
            let n = rng.random_range(0..300);
            let pts: Vec<[f32; 2]> =
                (0..n).map(|_| [rng.random_range(0..64) as f32, rng.random_range(0..48) as f32]).collect();
            let det = Detections {
                scores: (0..n).map(|_| rng.random_range(0.0..1.0f32)).collect(),
                points: pts,
                descriptors: None,
            };
            let (k, border) = (rng.random_range(0..100), rng.random_range(0..6));
            let idx = select_indices(&det.points, &det.scores, 4, k, [64, 48], border);
            let want = keep_inside_border(&select_points(det.clone(), 4, usize::MAX), [64, 48], border, k);
            assert_eq!(gather_detections(&det, &idx), want);
            if border == 0 {
                assert_eq!(gather_detections(&det, &idx), select_points(det.clone(), 4, k));
            }
        }
    }

    #[test]
    fn iou_hand_values() {
        // Side 4, shift (1, 0): inter 3·4 = 12, union 32 − 12 = 20.
        assert!((square_iou(1.0, 0.0, 4.0) - 0.6).abs() < 1e-12);
        // Shift (3, 3): inter 1, union 31.
        assert!((square_iou(3.0, 3.0, 4.0) - 1.0 / 31.0).abs() < 1e-12);
        assert_eq!(square_iou(4.0, 0.0, 4.0), 0.0);
    }

    #[test]
    fn known_survivors() {
        // nms 4: (0,0) best; (1,0) IoU 0.6 → suppressed; (3,0): inter 4, union 28, IoU 1/7 > 0.1 →
        // suppressed; (3,3): IoU 1/31 → kept; (10,10) far → kept.
        let pts = [[1.0, 0.0], [0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [10.0, 10.0]];
        let sc = [0.8, 0.9, 0.7, 0.6, 0.1];
        assert_eq!(box_nms(&pts, &sc, 4, 0.1), vec![1, 3, 4]);
        // Box side 8: (3,3) now overlaps (0,0): inter 25, union 103, IoU 0.243 → suppressed.
        assert_eq!(box_nms(&pts, &sc, 8, 0.1), vec![1, 4]);
        // nms 0: nothing suppressed, order by score.
        assert_eq!(box_nms(&pts, &sc, 0, 0.1), vec![1, 0, 2, 3, 4]);
    }

    #[test]
    fn ties_keep_input_order() {
        let pts = [[5.0, 5.0], [6.0, 5.0], [20.0, 5.0]];
        let sc = [0.5, 0.5, 0.5];
        assert_eq!(box_nms(&pts, &sc, 4, 0.1), vec![0, 2]);
        let pts = [[6.0, 5.0], [5.0, 5.0], [20.0, 5.0]];
        assert_eq!(box_nms(&pts, &sc, 4, 0.1), vec![0, 2]);
    }

    #[test]
    fn iou_exactly_at_threshold_is_kept() {
        // Side 10: shift (9, 0) gives inter 10, union 190, IoU 1/19 ≤ 0.1 → kept; shift (8, 0) gives
        // inter 20, union 180, IoU 1/9 > 0.1 → suppressed. Side 4, shift (1, 0) gives IoU 0.6: kept
        // at threshold 0.6 (not strictly greater), suppressed at 0.59.
        let pts = [[0.0, 0.0], [9.0, 0.0], [0.0, 30.0], [8.0, 30.0]];
        let sc = [1.0, 0.9, 0.8, 0.7];
        assert_eq!(box_nms(&pts, &sc, 10, 0.1), vec![0, 1, 2]);
        let pts = [[0.0, 0.0], [1.0, 0.0]];
        assert_eq!(box_nms(&pts, &[1.0, 0.5], 4, 0.6), vec![0, 1]);
        assert_eq!(box_nms(&pts, &[1.0, 0.5], 4, 0.59), vec![0]);
    }

    #[test]
    fn dense_map_borders_and_ties() {
        // 5×4 map; two equal maxima at (0,0) and (4,3) (corners), a tie pair at (1,0)/(0,1).
        let (w, h) = (5, 4);
        let mut map = vec![0f32; w * h];
        map[0] = 1.0; // (0,0)
        map[w * 3 + 4] = 1.0; // (4,3)
        map[1] = 0.5; // (1,0)
        map[w] = 0.5; // (0,1)
        map[w * 2 + 2] = -1.0; // negative: never a candidate
        let (pts, sc) = dense_candidates(&map, w, h);
        assert_eq!(pts, vec![[0.0, 0.0], [4.0, 3.0], [1.0, 0.0], [0.0, 1.0]]);
        assert_eq!(sc, vec![1.0, 1.0, 0.5, 0.5]);
        let d = select_from_score_map(&map, w, h, 2, 10, 0);
        // Side 2: (1,0) vs (0,0): inter 1·2 = 2, union 6 → 1/3 > 0.1 → suppressed, same for (0,1).
        assert_eq!(d.points, vec![[0.0, 0.0], [4.0, 3.0]]);
        // Border 1 removes both corners; the suppressed points do not come back.
        assert!(select_from_score_map(&map, w, h, 2, 10, 1).is_empty());
        // k = 1 keeps the row-major first of the tie.
        assert_eq!(select_from_score_map(&map, w, h, 2, 1, 0).points, vec![[0.0, 0.0]]);
    }

    #[test]
    fn property_no_two_kept_overlap_and_matches_naive() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..200 {
            let n = rng.random_range(0..400);
            let span = rng.random_range(5.0..200.0f32);
            let integer = trial % 2 == 0;
            let pts: Vec<[f32; 2]> = (0..n)
                .map(|_| {
                    let p = [rng.random_range(0.0..span), rng.random_range(0.0..span)];
                    if integer {
                        [p[0].floor(), p[1].floor()]
                    } else {
                        p
                    }
                })
                .collect();
            // Coarse scores so ties happen.
            let sc: Vec<f32> = (0..n).map(|_| (rng.random_range(0..20) as f32) / 20.0).collect();
            let nms = rng.random_range(1..12);
            let kept = box_nms(&pts, &sc, nms, NMS_IOU);
            assert_eq!(kept, naive_box_nms(&pts, &sc, nms, NMS_IOU), "trial {trial}");
            for (a, &i) in kept.iter().enumerate() {
                for &j in &kept[a + 1..] {
                    let dx = (pts[i][0] - pts[j][0]) as f64;
                    let dy = (pts[i][1] - pts[j][1]) as f64;
                    assert!(square_iou(dx, dy, nms as f64) <= 0.1 + 1e-12);
                }
                if a > 0 {
                    assert!(sc[kept[a - 1]] >= sc[i], "best first");
                }
            }
        }
    }

    #[test]
    fn lazy_dense_selection_equals_full_pipeline() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for trial in 0..60 {
            let (w, h) = (rng.random_range(1..40), rng.random_range(1..40));
            // Coarse values (ties), zeros, negatives and NaN.
            let map: Vec<f32> = (0..w * h)
                .map(|_| match rng.random_range(0..10) {
                    0 => f32::NAN,
                    1 => -0.5,
                    2 => 0.0,
                    _ => rng.random_range(1..8) as f32 / 8.0,
                })
                .collect();
            let (nms, k, border) = (rng.random_range(0..9), rng.random_range(0..50), rng.random_range(0..4));
            let (pts, sc) = dense_candidates(&map, w, h);
            let full: Vec<usize> = box_nms(&pts, &sc, nms, NMS_IOU)
                .into_iter()
                .filter(|&i| inside_border(pts[i], w, h, border))
                .take(k)
                .collect();
            let got = select_from_score_map(&map, w, h, nms, k, border);
            assert_eq!(got.points, full.iter().map(|&i| pts[i]).collect::<Vec<_>>(), "trial {trial}");
            assert_eq!(got.scores, full.iter().map(|&i| sc[i]).collect::<Vec<_>>(), "trial {trial}");
        }
    }

    #[test]
    fn select_points_keeps_descriptors_aligned() {
        let det = Detections {
            points: vec![[0.0, 0.0], [1.0, 0.0], [50.0, 50.0]],
            scores: vec![0.2, 0.9, 0.5],
            descriptors: Some(Descriptors::Binary { bytes: 2, data: vec![0, 0, 1, 1, 2, 2] }),
        };
        let out = select_points(det, 4, 10);
        assert_eq!(out.points, vec![[1.0, 0.0], [50.0, 50.0]]);
        assert_eq!(out.scores, vec![0.9, 0.5]);
        assert_eq!(out.descriptors, Some(Descriptors::Binary { bytes: 2, data: vec![1, 1, 2, 2] }));
    }

    #[test]
    fn maxpool_keeps_local_maxima_only() {
        let (w, h) = (4, 3);
        #[rustfmt::skip]
        let map = vec![
            0.1, 0.5, 0.2, 0.0,
            0.3, 0.4, 0.2, 0.9,
            0.0, 0.0, 0.0, 0.0,
        ];
        let out = maxpool_nms(&map, w, h, 1);
        let nz: Vec<usize> = (0..out.len()).filter(|&i| out[i] > 0.0).collect();
        assert_eq!(nz, vec![1, 7]);
    }
}
