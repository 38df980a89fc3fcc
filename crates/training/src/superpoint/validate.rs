//! Periodic validation on held-out fisheye pairs (`docs/conventions.md` §6 protocol at the training size): for each
//! held-out base image an illumination pair and a viewpoint pair through a warp of a bank disjoint
//! from the training bank; repeatability (NMS `nms`, top `k`) and M_c of the current network.

use super::config::ValidationConfig;
use anyhow::{Context, Result};
use datasets::pairs::{make_pairs, plan, TestPair};
use datasets::robotcar::BaseImage;
use datasets::Subset;
use fisheye_camera::{FisheyeCamera, SquareFraming};
use image::GrayImage;
use keypoints::{Detector, KeypointMask};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use superpoint_net::{InferenceNet, SuperPointDetector, SuperPointNet};
use warp_lut::{derive_seed, WarpBank, WarpSampling};

/// Metric values of one validation (means over the pairs that count; `None` when none did).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ValidationScores {
    pub repeatability_illumination: Option<f64>,
    pub repeatability_viewpoint: Option<f64>,
    pub matching_score_illumination: Option<f64>,
    pub matching_score_viewpoint: Option<f64>,
    pub pairs: usize,
}

/// The held-out pairs and the protocol.
pub struct Validator {
    pairs: Vec<TestPair>,
    mask: Option<Arc<KeypointMask>>,
    cfg: ValidationConfig,
}

impl Validator {
    /// Pairs of the `side`-square `bases` (camera of the full-size images, made square by
    /// `framing`), warps from a bank of `bases.len()` warps drawn from `cfg.seed`, checked disjoint
    /// from `train_bank`. Keypoints are kept, and counted as shared, only where `mask` (the frame's
    /// mask at `side`, `datasets::robotcar::square_mask`) allows them.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        bases: &[BaseImage],
        camera: &FisheyeCamera,
        framing: SquareFraming,
        mask: Option<GrayImage>,
        side: u32,
        sampling: &WarpSampling,
        train_bank: Option<&WarpBank>,
        cfg: &ValidationConfig,
    ) -> Result<Validator> {
        let bank = WarpBank::sample(derive_seed(cfg.seed, 1), bases.len().max(1), sampling)?;
        if let Some(train) = train_bank {
            bank.ensure_disjoint(train).context("validation warps overlap the training bank")?;
        }
        let plans = plan(bases.len(), &bank, cfg.seed)?;
        let pairs = make_pairs(bases, &[side], camera, framing, &plans)?;
        let mask = mask.map(|m| Arc::new(KeypointMask::new(m)));
        Ok(Validator { pairs, mask, cfg: cfg.clone() })
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Scores of `net` (evaluated with batch-norm folded, as at inference).
    pub fn run(&self, net: &SuperPointNet) -> Result<ValidationScores> {
        let det = SuperPointDetector::new("validation", InferenceNet::new(net, true));
        let (nms, k, eps) = (self.cfg.nms, self.cfg.k, self.cfg.eps);
        let mut rep = [Vec::new(), Vec::new()];
        let mut mc = [Vec::new(), Vec::new()];
        let mask = self.mask.as_deref();
        // every allowed point: the metrics keep the top k of the shared view (the protocol's order)
        let detect = |img: &GrayImage| KeypointMask::allowed(mask, |n| det.detect(img, nms, n));
        for p in &self.pairs {
            let (a, b) = (detect(&p.image_a)?, detect(&p.image_b)?);
            let m = metrics::WithinMask::restrict(p.mapping()?, self.mask.as_ref());
            let s = (p.kind == Subset::Viewpoint) as usize;
            rep[s].push(metrics::repeatability(&a, &b, m.as_ref(), k, eps));
            // a detector without descriptor head (detector-only rounds) has no M_c
            if net.arch.descriptor {
                mc[s].push(metrics::matching_score(&a, &b, m.as_ref(), k, eps)?);
            }
        }
        Ok(ValidationScores {
            repeatability_illumination: metrics::mean_repeatability(&rep[0]),
            repeatability_viewpoint: metrics::mean_repeatability(&rep[1]),
            matching_score_illumination: metrics::mean_matching_score(&mc[0]),
            matching_score_viewpoint: metrics::mean_matching_score(&mc[1]),
            pairs: self.pairs.len(),
        })
    }
}
