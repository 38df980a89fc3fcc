//! Training losses (`docs/conventions.md` §7), independent of where correspondences come from.
//!
//! - Detector: cross-entropy over the 65 classes of every 8×8 cell, cells weighted by a validity
//!   mask, averaged over valid cells (TensorFlow's `SUM_BY_NONZERO_WEIGHTS`, as rpautrat).
//! - Descriptor: hinge loss `λ_d·s·max(0, m_p − d·d') + (1 − s)·max(0, d·d' − m_n)` over all cell
//!   pairs, averaged over valid pairs. `s = 1` when the centre of cell `(i, j)` of image A, mapped to
//!   B by any [`ImageMapping`] (homography or fisheye warp), lies within `8 − 0.5` px of the centre of
//!   cell `(i', j')` of B. Cell centres follow `docs/conventions.md` §1: cell `(i, j)` is centred on pixel
//!   `(8j + 3.5, 8i + 3.5)` (rpautrat uses `8j + 4`, the same cell under a 0.5-px shifted convention).

use crate::arch::CELL;
use crate::dense::l2_normalize;
use crate::precision::Precision;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};
use warp_lut::ImageMapping;

/// Loss weights. Two presets: [`LossConfig::rpautrat`] (default) and [`LossConfig::paper`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LossConfig {
    /// Weight of positive pairs `λ_d`.
    pub lambda_d: f64,
    /// Weight of the descriptor loss in the total `L_det + L_det' + λ·L_desc`.
    pub lambda: f64,
    /// `m_p`.
    pub positive_margin: f64,
    /// `m_n`.
    pub negative_margin: f64,
    /// rpautrat's normalisation of the dot-product tensor `[Hc, Wc, Hc', Wc']`: ReLU, then L2
    /// normalisation over the B cells for each A cell, then over the A cells for each B cell.
    pub normalize_dot: bool,
    /// Detector labels when a cell holds several keypoints: `false` = the one with the smallest
    /// in-cell index `dy·8 + dx` (top-most, then left-most); `true` = uniformly at random, as
    /// rpautrat — drawn from a seed of the training step ([`LabelTies::Random`]), so that resumed
    /// runs draw the same.
    pub random_label_ties: bool,
}

impl LossConfig {
    /// The code base FisheyeSuperPoint was trained with: `λ_d = 0.05`, `λ = 10000`, normalised dot products.
    pub fn rpautrat() -> Self {
        LossConfig {
            lambda_d: 0.05,
            lambda: 10000.0,
            positive_margin: 1.0,
            negative_margin: 0.2,
            normalize_dot: true,
            random_label_ties: true,
        }
    }
    /// The SuperPoint paper: `λ_d = 250`, `λ = 1e-4`, raw dot products.
    pub fn paper() -> Self {
        LossConfig { lambda_d: 250.0, lambda: 1e-4, normalize_dot: false, ..Self::rpautrat() }
    }
}

impl Default for LossConfig {
    fn default() -> Self {
        Self::rpautrat()
    }
}

/// `[N, H, W]` → `[N, Hc, Wc, 64]` with in-cell index `dy·8 + dx`.
fn space_to_depth(x: &Tensor) -> Tensor {
    let (n, h, w) = x.size3().expect("map must be [N, H, W]");
    let (hc, wc) = (h / CELL, w / CELL);
    x.reshape([n, hc, CELL, wc, CELL]).permute([0, 1, 3, 2, 4]).reshape([n, hc, wc, CELL * CELL])
}

/// A binary `[H, W]` keypoint map from points `[x, y]` (pixels, rounded with `floor(v + 0.5)`);
/// points outside the image are ignored.
pub fn keypoint_map(points: &[[f32; 2]], width: usize, height: usize) -> Tensor {
    let mut m = vec![0f32; width * height];
    for p in points {
        let (x, y) = ((p[0] + 0.5).floor(), (p[1] + 0.5).floor());
        if x >= 0.0 && y >= 0.0 && (x as usize) < width && (y as usize) < height {
            m[y as usize * width + x as usize] = 1.0;
        }
    }
    Tensor::from_slice(&m).view([height as i64, width as i64])
}

/// How a cell holding several keypoints chooses its label.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelTies {
    /// The smallest in-cell index `dy·8 + dx` (top-most, then left-most).
    First,
    /// Uniformly at random among the cell's keypoints, drawn from `seed` alone (a hash of the seed
    /// and the element's index: the same labels for the same seed, on any machine).
    Random { seed: u64 },
}

/// Cell classes `[N, Hc, Wc]` (int64) of keypoint maps `[N, H, W]`: the in-cell index of a keypoint,
/// or 64 (dustbin) when the cell has none; several keypoints in a cell: [`LabelTies`].
pub fn cell_labels(keypoint_map: &Tensor, ties: LabelTies) -> Tensor {
    let k = space_to_depth(&keypoint_map.to_kind(Kind::Float).gt(0.0).to_kind(Kind::Float));
    let dust = k.narrow(3, 0, 1).ones_like();
    // keypoints score 2, the dustbin 1: any keypoint beats the dustbin, noise < 1 only breaks ties
    let mut scores = Tensor::cat(&[&k * 2.0, dust], 3);
    if let LabelTies::Random { seed } = ties {
        let noise: Vec<f32> = (0..scores.numel() as u64)
            .map(|i| {
                (splitmix64(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15)) >> 40) as f32 / (1u64 << 24) as f32
            })
            .collect();
        scores += Tensor::from_slice(&noise).view(scores.size().as_slice()).to_device(scores.device()) * 0.1;
    }
    scores.argmax(3, false)
}

/// SplitMix64's output function: a well-mixed 64-bit hash of `x`.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Cell validity `[N, Hc, Wc]` (0/1 float) of pixel validity `[N, H, W]`: a cell is valid when all
/// 64 of its pixels are.
pub fn cell_valid(valid: &Tensor) -> Tensor {
    space_to_depth(&valid.to_kind(Kind::Float).gt(0.5).to_kind(Kind::Float)).amin([3], false)
}

/// Detector loss: `Σ valid·CE(logits, label) / Σ valid` (0 when no cell is valid).
/// `logits [N, 65, Hc, Wc]`, `labels [N, Hc, Wc]` int64, `valid [N, Hc, Wc]` float.
pub fn detector_loss(logits: &Tensor, labels: &Tensor, valid: &Tensor) -> Tensor {
    let ce = -logits.log_softmax(1, Kind::Float).gather(1, &labels.unsqueeze(1), false).squeeze_dim(1);
    let valid = valid.to_kind(Kind::Float);
    (ce * &valid).sum(Kind::Float) / valid.sum(Kind::Float).clamp_min(1.0)
}

/// Cell correspondences of one image pair.
#[derive(Debug)]
pub struct CellCorrespondence {
    /// `s`: `[Hc·Wc, Hc'·Wc']` (A cells × B cells, row-major cells), 1 for positive pairs.
    pub positive: Tensor,
    /// `[Hc·Wc]`: 1 where the mapping of the A cell centre is defined (it may still fall outside B:
    /// then all its pairs are negatives, as in rpautrat).
    pub valid_a: Tensor,
}

/// Pixel centre of cell `(i, j)`: `(8j + 3.5, 8i + 3.5)`.
pub fn cell_centre(i: usize, j: usize) -> [f64; 2] {
    let c = CELL as f64;
    [c * j as f64 + (c - 1.0) / 2.0, c * i as f64 + (c - 1.0) / 2.0]
}

/// Map every cell centre of A to B with `mapping.forward` and mark B cells whose centre is within
/// `8 − 0.5` px. Grids are `⌊size/8⌋` of [`ImageMapping::size_a`] and [`ImageMapping::size_b`].
pub fn cell_correspondence(mapping: &dyn ImageMapping) -> CellCorrespondence {
    let [wa, ha] = mapping.size_a().map(|v| v as usize / CELL as usize);
    let [wb, hb] = mapping.size_b().map(|v| v as usize / CELL as usize);
    let radius = CELL as f64 - 0.5;
    let mut pos = vec![0f32; wa * ha * wb * hb];
    let mut valid = vec![0f32; wa * ha];
    for i in 0..ha {
        for j in 0..wa {
            let a = i * wa + j;
            let Some(p) = mapping.forward(cell_centre(i, j)) else { continue };
            if !(p[0].is_finite() && p[1].is_finite()) {
                continue;
            }
            valid[a] = 1.0;
            for ib in 0..hb {
                for jb in 0..wb {
                    let c = cell_centre(ib, jb);
                    if (p[0] - c[0]).hypot(p[1] - c[1]) <= radius {
                        pos[a * wb * hb + ib * wb + jb] = 1.0;
                    }
                }
            }
        }
    }
    CellCorrespondence {
        positive: Tensor::from_slice(&pos).view([(ha * wa) as i64, (hb * wb) as i64]),
        valid_a: Tensor::from_slice(&valid),
    }
}

/// Descriptor hinge loss over all cell pairs.
///
/// `desc_a [N, D, Hc, Wc]`, `desc_b [N, D, Hc', Wc']` (raw; normalised here), `positive [N, P, Q]`
/// with `P = Hc·Wc`, `Q = Hc'·Wc'`, `pair_mask [N, P, Q]` (1 = counted). Returns
/// `Σ mask·l / Σ mask` — with rpautrat's mask (valid B cells for every A cell) this is its
/// normalisation `Σ valid_B · Hc·Wc`, and with everything valid the paper's `1/(Hc·Wc)²`.
pub fn descriptor_loss(
    desc_a: &Tensor,
    desc_b: &Tensor,
    positive: &Tensor,
    pair_mask: &Tensor,
    cfg: &LossConfig,
) -> Tensor {
    descriptor_loss_in(desc_a, desc_b, positive, pair_mask, cfg, Precision::Fp32)
}

/// [`descriptor_loss`] with the `[N, P, Q]` matrix of dot products computed in `p` (bf16 halves the
/// cost of the largest product of a training step; the unit vectors' dot products lie in [−1, 1],
/// where bf16 is within 0.004, against margins of 0.2 and 1). Everything else stays fp32.
pub fn descriptor_loss_in(
    desc_a: &Tensor,
    desc_b: &Tensor,
    positive: &Tensor,
    pair_mask: &Tensor,
    cfg: &LossConfig,
    p: Precision,
) -> Tensor {
    let a = l2_normalize(&desc_a.flatten(2, 3), 1); // [N, D, P]
    let b = l2_normalize(&desc_b.flatten(2, 3), 1); // [N, D, Q]
    let mut dot = p.cast(&a).transpose(1, 2).matmul(&p.cast(&b)).to_kind(Kind::Float); // [N, P, Q]
    if cfg.normalize_dot {
        dot = l2_normalize(&l2_normalize(&dot.relu(), 2), 1);
    }
    let s = positive.to_kind(Kind::Float);
    let pos = (-&dot + cfg.positive_margin).relu();
    let neg = (&dot - cfg.negative_margin).relu();
    let l: Tensor = &s * pos * cfg.lambda_d + (1.0 - &s) * neg;
    let m = pair_mask.to_kind(Kind::Float);
    let num: Tensor = (l * &m).sum(Kind::Float);
    num / m.sum(Kind::Float).clamp_min(1.0)
}

/// Pair mask `[N, P, Q]` from A-cell validity `[N, P]` and B-cell validity `[N, Q]`.
pub fn pair_mask(valid_a: &Tensor, valid_b: &Tensor) -> Tensor {
    valid_a.to_kind(Kind::Float).unsqueeze(2) * valid_b.to_kind(Kind::Float).unsqueeze(1)
}

/// Stack per-pair correspondences into `([N, P, Q] positives, [N, P] A validity)` on `device`.
pub fn stack_correspondences(c: &[CellCorrespondence], device: Device) -> (Tensor, Tensor) {
    let pos: Vec<&Tensor> = c.iter().map(|c| &c.positive).collect();
    let val: Vec<&Tensor> = c.iter().map(|c| &c.valid_a).collect();
    (Tensor::stack(&pos, 0).to_device(device), Tensor::stack(&val, 0).to_device(device))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `B = A + (dx, dy)` pixels, `None` for points left of `x < undefined_below_x`.
    struct Shift {
        d: [f64; 2],
        size: [u32; 2],
        undefined_below_x: f64,
    }
    impl ImageMapping for Shift {
        fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
            (a[0] >= self.undefined_below_x).then(|| [a[0] + self.d[0], a[1] + self.d[1]])
        }
        fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
            Some([b[0] - self.d[0], b[1] - self.d[1]])
        }
        fn size_a(&self) -> [u32; 2] {
            self.size
        }
        fn size_b(&self) -> [u32; 2] {
            self.size
        }
    }

    fn f(t: &Tensor) -> f64 {
        t.double_value(&[])
    }

    #[test]
    fn labels_from_keypoints() {
        // 16×8 image = two cells; cell 0 has keypoints at (5,1) and (2,3); cell 1 has none
        let m = keypoint_map(&[[5.0, 1.0], [2.2, 2.6], [99.0, 0.0]], 16, 8).unsqueeze(0);
        let l = cell_labels(&m, LabelTies::First);
        assert_eq!(Vec::<i64>::try_from(l.view([-1])).unwrap(), vec![13, 64]); // min(1·8+5, 3·8+2)
        let pick = |seed| {
            let l = Vec::<i64>::try_from(cell_labels(&m, LabelTies::Random { seed }).view([-1])).unwrap();
            assert_eq!(l[1], 64, "an empty cell stays the dustbin");
            l[0]
        };
        let picks: Vec<i64> = (0..40).map(pick).collect();
        // both keypoints are chosen, never anything else, about half the time each
        assert!(picks.iter().all(|p| [13, 26].contains(p)), "{picks:?}");
        let n13 = picks.iter().filter(|&&p| p == 13).count();
        assert!((10..=30).contains(&n13), "{n13} of 40 picks are keypoint 13");
        // the same seed gives the same labels (exact resume)
        assert_eq!((0..40).map(pick).collect::<Vec<_>>(), picks);
    }

    #[test]
    fn detector_loss_by_hand() {
        // two cells: cell 0 logits all 0 except class 5 = 2, label 5; cell 1 invalid
        let mut v = vec![0f32; 65 * 2];
        v[5 * 2] = 2.0;
        v[64 * 2 + 1] = 9.0;
        let logits = Tensor::from_slice(&v).view([1, 65, 1, 2]);
        let labels = Tensor::from_slice(&[5i64, 0]).view([1, 1, 2]);
        let valid = Tensor::from_slice(&[1f32, 0.0]).view([1, 1, 2]);
        let want = -2.0 + (2f64.exp() + 64.0).ln();
        assert!((f(&detector_loss(&logits, &labels, &valid)) - want).abs() < 1e-5);
        // both valid: cell 1 (label 0, logit 0, dustbin 9) adds −0 + ln(e⁹ + 64)
        let both = Tensor::from_slice(&[1f32, 1.0]).view([1, 1, 2]);
        let want2 = (want + (9f64.exp() + 64.0).ln()) / 2.0;
        assert!((f(&detector_loss(&logits, &labels, &both)) - want2).abs() < 1e-4);
        // pixel validity → cell validity: one invalid pixel invalidates its cell
        let pv = Tensor::ones([1, 8, 16], (Kind::Float, Device::Cpu));
        let _ = pv.get(0).get(7).get(9).fill_(0.0);
        assert_eq!(Vec::<f32>::try_from(cell_valid(&pv).view([-1])).unwrap(), vec![1.0, 0.0]);
    }

    #[test]
    fn correspondences_from_a_mapping() {
        // 24×16 → 3×2 cells; shift by one cell right: A(i,j) ↔ B(i,j+1); last column falls outside
        let m = Shift { d: [8.0, 0.0], size: [24, 16], undefined_below_x: -1.0 };
        let c = cell_correspondence(&m);
        assert_eq!(c.positive.size(), vec![6, 6]);
        let p: Vec<f32> = Vec::try_from(c.positive.view([-1])).unwrap();
        let on: Vec<(usize, usize)> = (0..36).filter(|&k| p[k] > 0.0).map(|k| (k / 6, k % 6)).collect();
        assert_eq!(on, vec![(0, 1), (1, 2), (3, 4), (4, 5)]);
        // a 7.4-px shift is still within 7.5 px of the same cell; 7.6 px is beyond it and 0.4 px from nothing
        let near = cell_correspondence(&Shift { d: [7.4, 0.0], size: [24, 16], undefined_below_x: -1.0 });
        assert_eq!(f(&near.positive.sum(Kind::Float)), 6.0 + 4.0); // own cell + next cell (0.6 px away)
        let undefined = cell_correspondence(&Shift { d: [0.0, 0.0], size: [24, 16], undefined_below_x: 5.0 });
        assert_eq!(Vec::<f32>::try_from(undefined.valid_a).unwrap(), vec![0.0, 1.0, 1.0, 0.0, 1.0, 1.0]);
    }

    /// Identity mapping on a 3×2-cell image, orthogonal one-hot descriptors.
    fn perfect() -> (Tensor, Tensor, Tensor) {
        let c = cell_correspondence(&Shift { d: [0.0, 0.0], size: [24, 16], undefined_below_x: -1.0 });
        let eye = Tensor::eye(6, (Kind::Float, Device::Cpu)).view([1, 6, 2, 3]);
        let mask = pair_mask(&c.valid_a.unsqueeze(0), &Tensor::ones([1, 6], (Kind::Float, Device::Cpu)));
        (eye, c.positive.unsqueeze(0), mask)
    }

    #[test]
    fn descriptor_loss_zero_for_perfect_descriptors_and_grows_when_broken() {
        let (eye, pos, mask) = perfect();
        assert_eq!(f(&pos.sum(Kind::Float)), 6.0, "identity: only the diagonal is positive");
        for cfg in [LossConfig::rpautrat(), LossConfig::paper()] {
            assert!(f(&descriptor_loss(&(&eye * 3.0), &eye, &pos, &mask, &cfg)).abs() < 1e-7);
            // break the positive pair of cell 0: its B descriptor becomes cell 1's
            let broken = eye.copy();
            let _ = broken.get(0).select(1, 0).select(1, 0).fill_(0.0);
            let _ = broken.get(0).get(1).get(0).get(0).fill_(1.0);
            let l = f(&descriptor_loss(&eye, &broken, &pos, &mask, &cfg));
            // by hand: pair (0,0) loses its match → λ_d·(1 − 0); pair (1,0) now has dot 1 → 1 − 0.2;
            // with rpautrat's normalisation the column of B cell 0 is [0,1,0…] → unchanged values
            let want = (cfg.lambda_d * 1.0 + 0.8) / 36.0;
            assert!((l - want).abs() < 1e-6, "{cfg:?}: {l} vs {want}");
        }
    }

    #[test]
    fn descriptor_loss_respects_the_mask() {
        let (eye, pos, _) = perfect();
        let bad = eye.flip([1]);
        let cfg = LossConfig::paper();
        // only pair (A0, B0) counted: dot of cell 0 with flipped cell 0 is 0 → λ_d·1
        let m = Tensor::zeros([1, 6, 6], (Kind::Float, Device::Cpu));
        let _ = m.get(0).get(0).get(0).fill_(1.0);
        assert!((f(&descriptor_loss(&eye, &bad, &pos, &m, &cfg)) - 250.0).abs() < 1e-4);
        assert_eq!(f(&descriptor_loss(&eye, &bad, &pos, &m.zeros_like(), &cfg)), 0.0);
    }
}
