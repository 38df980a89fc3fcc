//! Sparse decoding: probability map → threshold → NMS (box NMS of `docs/conventions.md` §5, or max-pool NMS) →
//! border removal → top-k → optional sub-pixel refinement on the probability map
//! (`keypoints::subpixel`), and bilinear descriptor sampling at the kept (refined) points.
//!
//! ## Descriptor sampling convention
//! Descriptor cell `(i, j)` of the `Hc × Wc` grid covers pixels `8j … 8j+7` × `8i … 8i+7`; with `docs/conventions.md` §1
//! pixel centres its centre is pixel `(8j + 3.5, 8i + 3.5)`, i.e. grid coordinate
//! `u = (x + 0.5)/8 − 0.5` (`docs/conventions.md` §1 resize with `s = 1/8`). PyTorch's
//! `grid_sample(align_corners=False)` maps normalised `g ∈ [−1, 1]` to `u = ((g + 1)·Wc − 1)/2`, so
//! `g = 2·(x + 0.5)/(8·Wc) − 1` — exactly rpautrat's `sample_descriptors`. We call libtorch's
//! grid sampler with that grid (bilinear, zero padding), then L2-normalise each sampled vector.

use crate::dense::l2_normalize;
use keypoints::Detections;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

/// How candidates are suppressed and kept.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecodeConfig {
    /// Probabilities below this are discarded before NMS (`0` keeps every pixel with `p > 0`).
    pub threshold: f32,
    /// Drop points closer than this many pixels to the image edge (rpautrat's `remove_borders`).
    pub border: u32,
    /// `false`: box NMS of side `nms` (`docs/conventions.md` §5). `true`: the fast max-pool NMS with radius `nms/2`
    /// (a pixel survives when it is the maximum of its `(2·⌊nms/2⌋+1)²` window).
    pub maxpool_nms: bool,
    /// Refine every kept point on the probability map (`keypoints::subpixel`: a quadratic fit on its
    /// 3×3 neighbourhood, at most ±0.5 px per axis) before the descriptors are sampled there.
    /// `false`: points stay on integer pixels.
    #[serde(default)]
    pub subpixel: bool,
}

impl Default for DecodeConfig {
    fn default() -> Self {
        DecodeConfig { threshold: 0.001, border: 4, maxpool_nms: false, subpixel: false }
    }
}

/// Keypoints of a `width × height` probability map (row-major), best first, at most `k`.
/// Points are `[x, y]` pixels of the map: integers, or with `cfg.subpixel` refined on `prob` within
/// ±0.5 px of them (the selection — threshold, NMS, border, top k — is taken on the integer pixels).
pub fn select(
    prob: &[f32],
    width: usize,
    height: usize,
    nms: u32,
    k: usize,
    cfg: &DecodeConfig,
) -> Detections {
    let mut map: Vec<f32> = prob.iter().map(|&p| if p >= cfg.threshold { p } else { 0.0 }).collect();
    let mut side = nms;
    if cfg.maxpool_nms {
        map = keypoints::maxpool_nms(&map, width, height, (nms / 2) as usize);
        side = 0;
    }
    let mut det = keypoints::select_from_score_map(&map, width, height, side, k, cfg.border);
    if cfg.subpixel {
        keypoints::refine_on_score_map(&mut det, prob, width, height);
    }
    det
}

/// Sample L2-normalised descriptors at `points` (`[x, y]` pixels of the network input) from one
/// dense map `[1, D, Hc, Wc]` (or `[D, Hc, Wc]`); returns `[n, D]`.
pub fn sample_descriptors(desc: &Tensor, points: &[[f32; 2]]) -> Tensor {
    let desc = if desc.dim() == 3 { desc.unsqueeze(0) } else { desc.shallow_clone() };
    let (_, d, hc, wc) = desc.size4().expect("descriptor map must be [1, D, Hc, Wc]");
    if points.is_empty() {
        return Tensor::zeros([0, d], (Kind::Float, desc.device()));
    }
    let (sx, sy) = (2.0 / (8.0 * wc as f32), 2.0 / (8.0 * hc as f32));
    let g: Vec<f32> =
        points.iter().flat_map(|p| [(p[0] + 0.5) * sx - 1.0, (p[1] + 0.5) * sy - 1.0]).collect();
    let grid = Tensor::from_slice(&g).view([1, 1, -1, 2]).to_device(desc.device());
    let s = desc.to_kind(Kind::Float).grid_sampler(&grid, 0, 0, false); // [1, D, 1, n]
    l2_normalize(&s.view([d, -1]).transpose(0, 1), 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    #[test]
    fn sampling_at_cell_centres_returns_cell_vectors_and_interpolates_between() {
        let (hc, wc) = (3i64, 4i64);
        let desc = l2_normalize(&Tensor::randn([1, 16, hc, wc], (Kind::Float, Device::Cpu)), 1);
        // centre of cell (i=2, j=1) is pixel (8·1 + 3.5, 8·2 + 3.5)
        let s = sample_descriptors(&desc, &[[11.5, 19.5]]);
        let cell = desc.select(2, 2).select(2, 1).view([1, 16]);
        assert!(s.allclose(&cell, 1e-5, 1e-6, false));
        // halfway between cells (0,0) and (0,1) horizontally: x = 7.5
        let s = sample_descriptors(&desc, &[[7.5, 3.5]]);
        let mid = l2_normalize(
            &((desc.select(2, 0).select(2, 0) + desc.select(2, 0).select(2, 1)) / 2.0).view([1, 16]),
            1,
        );
        assert!(s.allclose(&mid, 1e-5, 1e-6, false));
        // outside the outermost centres: zero padding (align_corners=False) blends with 0,
        // which the normalisation undoes → still the edge cell's direction
        let s = sample_descriptors(&desc, &[[0.0, 3.5]]);
        let edge = desc.select(2, 0).select(2, 0).view([1, 16]);
        assert!(s.allclose(&edge, 1e-5, 1e-6, false));
        assert_eq!(sample_descriptors(&desc, &[]).size(), vec![0, 16]);
    }

    #[test]
    fn select_thresholds_borders_and_topk() {
        let (w, h) = (20usize, 16usize);
        let mut m = vec![0f32; w * h];
        m[5 * w + 6] = 0.9; // kept
        m[5 * w + 7] = 0.8; // suppressed by box NMS (IoU of two 4-px boxes 1 px apart = 0.6)
        m[10 * w + 12] = 0.5; // kept
        m[2 * w + 10] = 0.7; // inside the 4-px border → dropped
        m[12 * w + 3] = 0.0005; // below the threshold
        let d = select(&m, w, h, 4, 10, &DecodeConfig::default());
        assert_eq!(d.points, vec![[6.0, 5.0], [12.0, 10.0]]);
        assert_eq!(d.scores, vec![0.9, 0.5]);
        let d = select(&m, w, h, 4, 1, &DecodeConfig::default());
        assert_eq!(d.points, vec![[6.0, 5.0]]);
        let cfg = DecodeConfig { maxpool_nms: true, border: 0, threshold: 0.0, subpixel: false };
        let d = select(&m, w, h, 4, 10, &cfg);
        assert_eq!(d.points, vec![[6.0, 5.0], [10.0, 2.0], [12.0, 10.0], [3.0, 12.0]]);
    }
}
