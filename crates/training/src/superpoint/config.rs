//! The SuperPoint stage's hyperparameters (JSON, every field optional; defaults = the paper's run
//! with rpautrat's SuperPoint recipe: 256×256 pairs, 600 000 steps, lr 1e-4, rpautrat weighting).

use anyhow::{ensure, Context, Result};
use serde::{Deserialize, Serialize};
use superpoint_net::{LossConfig, PrecisionChoice};
use synthetic_shapes::PhotometricConfig;
use warp_lut::{HomographyConfig, WarpSampling};

/// How the second image of a pair is made from the first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WarpMode {
    /// A random Euclidean camera motion of the training bank through the fisheye model (`docs/conventions.md` §4):
    /// FisheyeSuperPoint.
    Fisheye,
    /// A random homography: the SuperPoint baseline.
    Homographic,
}

impl WarpMode {
    pub fn as_str(self) -> &'static str {
        match self {
            WarpMode::Fisheye => "fisheye",
            WarpMode::Homographic => "homographic",
        }
    }
}

/// Periodic validation on held-out fisheye pairs (`docs/conventions.md` §6 protocol, at the training size).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ValidationConfig {
    /// Validate every this many steps (and after the last step); 0 = never.
    pub every: u64,
    /// Held-out base images (each gives one illumination and one viewpoint pair).
    pub images: usize,
    /// Seed of the held-out warps (a bank disjoint from the training bank) and gammas.
    pub seed: u64,
    /// Box-NMS side (px).
    pub nms: u32,
    /// Points per image.
    pub k: usize,
    /// Correct distance ε (px).
    pub eps: f64,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        ValidationConfig { every: 5000, images: 20, seed: 7, nms: 4, k: 300, eps: metrics::DEFAULT_EPS }
    }
}

/// One step of a learning-rate schedule: steps `from_step, from_step + 1, …` (0-based, the count of
/// steps taken before) use `lr`, up to the next milestone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LrMilestone {
    pub from_step: u64,
    pub lr: f64,
}

/// Everything the SuperPoint stage depends on. Saved with each checkpoint; `--resume` refuses a
/// different one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SuperPointConfig {
    pub mode: WarpMode,
    /// Side of the square training images (pixels, a multiple of 8).
    pub size: u32,
    /// Optimisation steps in total.
    pub steps: u64,
    /// Image pairs per step.
    pub batch: usize,
    /// Adam learning rate (rpautrat SuperPoint: 1e-4), until the first milestone of `lr_schedule`.
    pub lr: f64,
    /// Step decay: from each milestone's step on, its learning rate (milestones in increasing
    /// step order; empty = `lr` throughout, rpautrat's recipe). A resumed run may change the
    /// schedule only from its checkpoint's step on.
    pub lr_schedule: Vec<LrMilestone>,
    /// Seed of the network initialisation and of every batch (step `s` draws only from `(seed, s)`).
    pub seed: u64,
    /// Write a checkpoint every this many steps (and at the end).
    pub checkpoint_every: u64,
    /// Batches prepared ahead of the training step by the data thread.
    pub prefetch: usize,
    /// libtorch intra-op threads (0 = libtorch's default). Fixed so that resumed runs compute the same.
    pub threads: usize,
    /// Convolution kernels and inputs in channels-last memory (oneDNN's fast layout on CPU).
    pub channels_last: bool,
    /// Compute precision (`auto` = bf16 where the hardware runs it natively): mixed precision with
    /// fp32 master weights and Adam state. A run records the precision it resolved to here.
    pub precision: PrecisionChoice,
    /// Loss weights (default: rpautrat's, `docs/conventions.md` §7).
    pub loss: LossConfig,
    /// Batch-norm on the 65 detector logits (the rpautrat layout has it).
    pub logits_bn: bool,
    /// Start the encoder and detector head from the detector that made the labels (otherwise from
    /// scratch, as rpautrat). The descriptor head always starts fresh.
    pub init_from_detector: bool,
    /// Train the descriptor head too (SuperPoint). `false`: the detector only, in the labelling
    /// detector's architecture (MagicPoint: no descriptor head), on the detector losses of both
    /// images of each pair — the paper's first round. Needs `init_from_detector`.
    pub descriptor: bool,
    /// Fisheye mode: warps in the training bank (`docs/conventions.md` §4: 2000) and their sampling ranges.
    pub bank_warps: usize,
    /// Seed of the training bank (the same bank `adapt` uses with this seed).
    pub bank_seed: u64,
    pub sampling: WarpSampling,
    /// Homographic mode: the random homographies (rpautrat's SuperPoint `warped_pair` settings).
    pub homography: HomographyConfig,
    /// Photometric augmentation, drawn independently for both images of a pair.
    pub photometric: PhotometricConfig,
    /// Zoom augmentation `[min, max]` (both ≥ 1; `[1, 1]` = off, the paper's recipe): each image of a
    /// pair is, independently, the square crop of side `size / z` at a uniform random position scaled
    /// back to `size × size`, `z` uniform in the range. It shows the network content up to `max` times
    /// larger in pixels than the training images have it — what images at `max` times the training
    /// resolution look like — and breaks the fixed place of the fisheye image circle in the frame.
    pub zoom: [f64; 2],
    /// Erosion radius (px) of the warped image's valid mask (rpautrat `valid_border_margin`).
    pub valid_border_margin: u32,
    pub validation: ValidationConfig,
}

/// rpautrat `superpoint_coco.yaml` `warped_pair` homographies.
pub fn rpautrat_warped_pair() -> HomographyConfig {
    HomographyConfig {
        scaling_amplitude: 0.2,
        perspective_amplitude_x: 0.2,
        perspective_amplitude_y: 0.2,
        patch_ratio: 0.85,
        max_angle: 1.57,
        allow_artifacts: true,
        ..HomographyConfig::default()
    }
}

/// rpautrat `superpoint_coco.yaml` photometric augmentation, in `[0, 1]` grey levels.
pub fn rpautrat_photometric() -> PhotometricConfig {
    PhotometricConfig {
        enable: true,
        random_order: true,
        brightness_max_abs_change: Some(50.0 / 255.0),
        contrast_range: Some([0.5, 1.5]),
        gaussian_noise_stddev: Some([0.0, 10.0 / 255.0]),
        speckle_prob: Some([0.0, 0.0035]),
        shade_transparency: Some([-0.5, 0.5]),
        shade_kernel_size: [100, 150],
        motion_blur_max_kernel: Some(3),
    }
}

impl Default for SuperPointConfig {
    fn default() -> Self {
        SuperPointConfig {
            mode: WarpMode::Fisheye,
            size: 256,
            steps: 600_000,
            batch: 2,
            lr: 1e-4,
            lr_schedule: Vec::new(),
            seed: 0,
            checkpoint_every: 5000,
            prefetch: 4,
            threads: 0,
            channels_last: true,
            precision: PrecisionChoice::Auto,
            loss: LossConfig::rpautrat(),
            logits_bn: true,
            init_from_detector: false,
            descriptor: true,
            bank_warps: 2000,
            bank_seed: 0,
            sampling: WarpSampling::default(),
            homography: rpautrat_warped_pair(),
            photometric: rpautrat_photometric(),
            zoom: [1.0, 1.0],
            valid_border_margin: 3,
            validation: ValidationConfig::default(),
        }
    }
}

impl SuperPointConfig {
    /// File name of the stage's final weights: `superpoint.safetensors`, or `detector.safetensors`
    /// for detector-only training.
    pub fn weights_name(&self) -> &'static str {
        if self.descriptor {
            "superpoint.safetensors"
        } else {
            "detector.safetensors"
        }
    }

    /// Title of the stage's `loss_curve.png`: what was trained, on which pairs, at what size.
    pub fn figure_title(&self) -> String {
        let what = if self.descriptor { "SuperPoint" } else { "detector" };
        let decay: String =
            self.lr_schedule.iter().map(|m| format!(", lr {:e} from step {}", m.lr, m.from_step)).collect();
        format!(
            "{what}, {} pairs at {}×{}: {} steps of {} pairs{}",
            self.mode.as_str(),
            self.size,
            self.size,
            self.steps,
            self.batch,
            if decay.is_empty() { String::new() } else { format!(" (lr {:e}{decay})", self.lr) }
        )
    }

    /// Learning rate of step `step` (0-based): `lr`, or that of the last milestone at or before it.
    pub fn lr_at(&self, step: u64) -> f64 {
        self.lr_schedule.iter().rev().find(|m| m.from_step <= step).map_or(self.lr, |m| m.lr)
    }

    /// Whether a run made with `old` and checkpointed after `done` steps may continue under `self`:
    /// everything equal but the step budget and the learning rate of the steps not yet taken.
    pub fn continues(&self, old: &SuperPointConfig, done: u64) -> bool {
        let same_rest =
            SuperPointConfig { steps: old.steps, lr_schedule: old.lr_schedule.clone(), ..self.clone() }
                == *old;
        same_rest && (0..done).all(|s| self.lr_at(s) == old.lr_at(s))
    }

    pub fn validate(&self) -> Result<()> {
        ensure!(
            self.size >= 16 && self.size.is_multiple_of(8),
            "size {} must be a multiple of 8 (≥ 16)",
            self.size
        );
        ensure!(self.steps >= 1, "steps must be at least 1");
        ensure!(self.batch >= 1, "batch must be at least 1");
        ensure!(self.lr.is_finite() && self.lr > 0.0, "lr = {} must be positive", self.lr);
        for (i, m) in self.lr_schedule.iter().enumerate() {
            ensure!(m.lr.is_finite() && m.lr > 0.0, "lr_schedule[{i}].lr = {} must be positive", m.lr);
            if i > 0 {
                let prev = self.lr_schedule[i - 1].from_step;
                ensure!(
                    m.from_step > prev,
                    "lr_schedule[{i}].from_step = {} must come after the previous milestone's {prev}",
                    m.from_step
                );
            }
        }
        ensure!(self.checkpoint_every >= 1, "checkpoint_every must be at least 1");
        ensure!(self.prefetch >= 1, "prefetch must be at least 1");
        ensure!(self.bank_warps >= 1, "bank_warps must be at least 1");
        ensure!(
            self.descriptor || self.init_from_detector,
            "descriptor = false (detector-only training) needs init_from_detector: the architecture is the labelling detector's"
        );
        let l = &self.loss;
        ensure!(
            [l.lambda, l.lambda_d, l.positive_margin, l.negative_margin].iter().all(|v| v.is_finite()),
            "loss weights must be finite"
        );
        let [z0, z1] = self.zoom;
        ensure!(
            z0.is_finite() && z1.is_finite() && 1.0 <= z0 && z0 <= z1 && z1 <= 8.0,
            "zoom = {:?} must be a range within [1, 8]",
            self.zoom
        );
        self.sampling.validate().context("sampling")?;
        self.homography.validate().context("homography")?;
        ensure!(self.validation.eps > 0.0, "validation.eps must be positive");
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trip_and_unknown_fields_refused() {
        let mut c = SuperPointConfig { mode: WarpMode::Homographic, steps: 17, ..Default::default() };
        c.loss = LossConfig::paper();
        c.validation.every = 3;
        let text = serde_json::to_string_pretty(&c).unwrap();
        let back: SuperPointConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(back, c);
        // a partial file keeps the other defaults
        let partial: SuperPointConfig = serde_json::from_str(r#"{"steps": 5, "mode": "fisheye"}"#).unwrap();
        assert_eq!(partial, SuperPointConfig { steps: 5, ..Default::default() });
        let err = serde_json::from_str::<SuperPointConfig>(r#"{"stepz": 5}"#).unwrap_err().to_string();
        assert!(err.contains("stepz"), "{err}");
        let err = serde_json::from_str::<SuperPointConfig>(r#"{"validation": {"evry": 5}}"#).unwrap_err();
        assert!(err.to_string().contains("evry"), "{err}");
        assert!(SuperPointConfig { size: 100, ..Default::default() }.validate().is_err());
        SuperPointConfig::default().validate().unwrap();
    }

    fn milestones(m: &[(u64, f64)]) -> Vec<LrMilestone> {
        m.iter().map(|&(from_step, lr)| LrMilestone { from_step, lr }).collect()
    }

    #[test]
    fn step_decay_schedule() {
        let c = SuperPointConfig {
            lr: 1e-3,
            lr_schedule: milestones(&[(8, 1e-4), (10, 1e-5)]),
            ..Default::default()
        };
        c.validate().unwrap();
        let lrs: Vec<f64> = [0, 7, 8, 9, 10, 1000].iter().map(|&s| c.lr_at(s)).collect();
        assert!(
            c.figure_title().ends_with("(lr 1e-3, lr 1e-4 from step 8, lr 1e-5 from step 10)"),
            "{}",
            c.figure_title()
        );
        assert!(!SuperPointConfig::default().figure_title().contains("lr"));
        assert_eq!(lrs, [1e-3, 1e-3, 1e-4, 1e-4, 1e-5, 1e-5]);
        assert_eq!(SuperPointConfig { lr: 3e-4, ..Default::default() }.lr_at(12345), 3e-4);
        // the JSON form, and bad schedules refused by name
        let text = r#"{"lr": 0.001, "lr_schedule": [{"from_step": 8, "lr": 0.0001}]}"#;
        let parsed: SuperPointConfig = serde_json::from_str(text).unwrap();
        assert_eq!(parsed.lr_at(8), 1e-4);
        for bad in [
            milestones(&[(8, 1e-4), (8, 1e-5)]),
            milestones(&[(8, 1e-4), (4, 1e-5)]),
            milestones(&[(8, 0.0)]),
        ] {
            let err = SuperPointConfig { lr_schedule: bad, ..Default::default() }.validate().unwrap_err();
            assert!(
                err.to_string().contains("lr_schedule[1]") || err.to_string().contains("lr_schedule[0]"),
                "{err}"
            );
        }
        let err = serde_json::from_str::<SuperPointConfig>(r#"{"lr_schedule": [{"step": 8, "lr": 0.1}]}"#);
        assert!(err.is_err());
    }

    #[test]
    fn a_resumed_run_may_change_only_the_future_learning_rate() {
        let old = SuperPointConfig { lr: 1e-3, steps: 8000, ..Default::default() };
        // 8000 steps taken at 1e-3: decaying from step 8000 on continues the run
        let decayed =
            SuperPointConfig { steps: 10_000, lr_schedule: milestones(&[(8000, 1e-4)]), ..old.clone() };
        assert!(decayed.continues(&old, 8000));
        // … but not if some of the steps taken would have had another rate
        assert!(!decayed.continues(&old, 8001));
        let early = SuperPointConfig { lr_schedule: milestones(&[(6000, 1e-4)]), ..decayed.clone() };
        assert!(!early.continues(&old, 8000));
        // a milestone equal to the rate in force changes nothing taken
        let same = SuperPointConfig { lr_schedule: milestones(&[(10, 1e-3)]), ..old.clone() };
        assert!(same.continues(&old, 8000));
        // anything else that differs is refused
        assert!(!SuperPointConfig { batch: 3, ..decayed.clone() }.continues(&old, 8000));
        assert!(!SuperPointConfig { lr: 2e-3, ..old.clone() }.continues(&old, 1));
    }
}
