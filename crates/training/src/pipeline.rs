//! The whole training pipeline's configuration: MagicPoint on synthetic shapes, then `rounds`
//! rounds of (adaptation of the training images with the current detector → SuperPoint training on
//! those labels). One JSON document holds every hyperparameter; a config file overrides any field
//! of a preset (objects merge key by key, everything else replaces), and unknown fields are errors.

use crate::config::{apply_overrides, load_overrides, TrainConfig};
use crate::superpoint::config::{SuperPointConfig, ValidationConfig};
use anyhow::{ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The adaptation stage (`docs/conventions.md` §7): `num` mappings per image (identity included), probability maps
/// averaged, label keypoints above `threshold` after box NMS of side `nms` px. Fisheye mode draws
/// its warps from the SuperPoint stage's training bank.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdaptStageConfig {
    pub num: usize,
    /// Images per forward pass.
    pub batch: usize,
    pub threshold: f32,
    pub nms: u32,
    /// Seed of the homographies and of the bank subsets chosen per image.
    pub seed: u64,
    /// Compute precision of the detector's forward passes (`docs/precision.md`).
    pub precision: superpoint_net::PrecisionChoice,
    /// Homographic mode: the random homographies (default: rpautrat's label-export settings,
    /// [`rpautrat_export_homographies`]).
    pub homography: warp_lut::HomographyConfig,
}

/// rpautrat `magic-point_coco_export.yaml` `homography_adaptation.homographies`: translation,
/// rotation, scaling and perspective on, scaling amplitude 0.2, perspective amplitudes 0.2 / 0.2,
/// patch ratio 0.85, artifacts allowed; the sampler's other parameters (5 scales, 25 angles within
/// ±π/2, no translation overflow) at their defaults, as there.
pub fn rpautrat_export_homographies() -> warp_lut::HomographyConfig {
    warp_lut::HomographyConfig {
        perspective: true,
        scaling: true,
        rotation: true,
        translation: true,
        scaling_amplitude: 0.2,
        perspective_amplitude_x: 0.2,
        perspective_amplitude_y: 0.2,
        patch_ratio: 0.85,
        allow_artifacts: true,
        ..warp_lut::HomographyConfig::default()
    }
}

impl Default for AdaptStageConfig {
    fn default() -> Self {
        AdaptStageConfig {
            num: 100,
            batch: 10,
            threshold: 0.015,
            nms: 4,
            seed: 0,
            precision: superpoint_net::PrecisionChoice::Auto,
            homography: rpautrat_export_homographies(),
        }
    }
}

/// Every hyperparameter of `train --stage all`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipelineConfig {
    /// Adaptation → SuperPoint rounds (the paper: 2).
    pub rounds: usize,
    pub magicpoint: TrainConfig,
    pub adaptation: AdaptStageConfig,
    pub superpoint: SuperPointConfig,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// Named starting points for the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The paper: R = 2, N = 100, 2000 warps (±30°, ±0.3), 256×256, 600 000 SuperPoint steps;
    /// MagicPoint as rpautrat (batch 64, 120×160, 50 000 steps).
    Paper,
    /// Minutes on a 2-core CPU: the same pipeline with tiny budgets.
    Demo,
}

impl PipelineConfig {
    pub fn paper() -> Self {
        PipelineConfig {
            rounds: 2,
            magicpoint: TrainConfig {
                steps: 50_000,
                batch: 64,
                checkpoint_every: 1000,
                ..TrainConfig::default()
            },
            adaptation: AdaptStageConfig::default(),
            superpoint: SuperPointConfig::default(),
        }
    }

    pub fn demo() -> Self {
        let paper = Self::paper();
        PipelineConfig {
            rounds: 1,
            magicpoint: TrainConfig {
                steps: 100,
                batch: 8,
                checkpoint_every: 50,
                eval: crate::config::EvalConfig { count: 50, ..paper.magicpoint.eval.clone() },
                ..paper.magicpoint
            },
            adaptation: AdaptStageConfig { num: 10, ..AdaptStageConfig::default() },
            superpoint: SuperPointConfig {
                steps: 100,
                batch: 1,
                checkpoint_every: 50,
                bank_warps: 60,
                init_from_detector: true,
                validation: ValidationConfig { every: 50, images: 4, ..ValidationConfig::default() },
                ..SuperPointConfig::default()
            },
        }
    }

    pub fn preset(p: Preset) -> Self {
        match p {
            Preset::Paper => Self::paper(),
            Preset::Demo => Self::demo(),
        }
    }

    /// `preset` with the fields of the JSON document `overrides` (named `source` in errors) applied.
    pub fn with_overrides(preset: Preset, overrides: &str, source: &str) -> Result<Self> {
        apply_overrides(&Self::preset(preset), overrides, source, Self::validate)
    }

    /// [`Self::with_overrides`] from a file.
    pub fn load(preset: Preset, path: &Path) -> Result<Self> {
        load_overrides(&Self::preset(preset), path, Self::validate)
    }

    pub fn validate(&self) -> Result<()> {
        ensure!(self.rounds >= 1, "rounds must be at least 1");
        ensure!(
            self.adaptation.num >= 1 && self.adaptation.batch >= 1,
            "adaptation.num and .batch must be ≥ 1"
        );
        ensure!(self.adaptation.threshold.is_finite(), "adaptation.threshold must be finite");
        self.adaptation.homography.validate().context("adaptation.homography")?;
        self.magicpoint.validate().context("magicpoint")?;
        self.superpoint.validate().context("superpoint")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_round_trip_and_overrides_touch_only_their_fields() {
        for p in [Preset::Paper, Preset::Demo] {
            let c = PipelineConfig::preset(p);
            c.validate().unwrap();
            let back: PipelineConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
            assert_eq!(back, c);
            assert_eq!(PipelineConfig::with_overrides(p, "{}", "t").unwrap(), c);
        }
        let paper = PipelineConfig::paper();
        assert_eq!((paper.rounds, paper.adaptation.num, paper.superpoint.bank_warps), (2, 100, 2000));
        assert_eq!(
            (paper.superpoint.size, paper.superpoint.steps, paper.superpoint.lr),
            (256, 600_000, 1e-4)
        );
        assert_eq!(paper.superpoint.sampling, warp_lut::WarpSampling::default());
        // homographic adaptation as rpautrat's label export (magic-point_coco_export.yaml)
        let h = &paper.adaptation.homography;
        assert_eq!((h.patch_ratio, h.scaling_amplitude), (0.85, 0.2));
        assert_eq!((h.perspective_amplitude_x, h.perspective_amplitude_y), (0.2, 0.2));
        assert!(h.allow_artifacts && h.translation && h.rotation && h.scaling && h.perspective);
        assert_eq!((h.n_scales, h.n_angles, h.translation_overflow), (5, 25, 0.0));
        let c = PipelineConfig::with_overrides(
            Preset::Paper,
            r#"{"rounds": 3, "superpoint": {"steps": 10, "validation": {"every": 2}}}"#,
            "t",
        )
        .unwrap();
        let mut want = PipelineConfig::paper();
        want.rounds = 3;
        want.superpoint.steps = 10;
        want.superpoint.validation.every = 2;
        assert_eq!(c, want);
        let err = PipelineConfig::with_overrides(Preset::Demo, r#"{"superpoint": {"lr_": 1}}"#, "f.json")
            .unwrap_err();
        assert!(format!("{err:#}").contains("lr_") && format!("{err:#}").contains("f.json"), "{err:#}");
        assert!(PipelineConfig::with_overrides(Preset::Demo, r#"{"rounds": 0}"#, "t").is_err());
        assert!(PipelineConfig::with_overrides(Preset::Demo, "[1]", "t").is_err());
    }
}
