//! The whole training pipeline's configuration (`config.json` of a run): MagicPoint on synthetic
//! shapes, then `rounds` rounds of (adaptation of the training images with the current detector →
//! training on those labels): the first `detector.rounds` rounds train the detector only (the
//! paper's first round, MagicPoint architecture), the others the full SuperPoint. One JSON document
//! holds every hyperparameter; a config file overrides any field of a preset (objects merge key by
//! key, everything else replaces), and unknown fields are errors.
//!
//! Each stage's section is that stage's own configuration type: `magicpoint` is
//! `training::TrainConfig`, `adaptation` is `adaptation::AdaptationConfig` with the detector's
//! precision beside it, `superpoint` is `training::superpoint::SuperPointConfig`.

/// Adaptation's own configuration, the `params` of the adaptation stage.
pub use adaptation::AdaptationConfig;
use anyhow::{ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;
use superpoint_net::PrecisionChoice;
use training::config::{apply_overrides, load_overrides, EvalConfig, TrainConfig};
/// The warp mode of a run: what a job of this crate trains or adapts under.
pub use training::superpoint::WarpMode;
use training::superpoint::{LrMilestone, SuperPointConfig, ValidationConfig};

/// The adaptation stage (`docs/conventions.md` §7): adaptation's configuration — `num` mappings
/// per image (identity included), `batch` images per forward pass, probability maps averaged, label
/// keypoints above `threshold` after box NMS of side `nms` px, the homographies of homographic
/// mode, the view weighting — and the compute precision of the detector's forward passes. In JSON
/// one object: the fields of [`AdaptationConfig`] and `precision`. Fisheye mode draws its warps
/// from the SuperPoint stage's training bank.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptStageConfig {
    #[serde(flatten)]
    pub params: AdaptationConfig,
    /// Compute precision of the detector's forward passes (`docs/precision.md`).
    #[serde(default)]
    pub precision: PrecisionChoice,
}

/// rpautrat `magic-point_coco_train.yaml` `augmentation.homographic`: the homographies a detector
/// round trains under in homographic mode (perspective 0.4 / 0.3, rotations within ±π, scaling 0.2,
/// patch ratio 0.85, artifacts allowed).
#[allow(clippy::approx_constant)] // rpautrat's file says 3.14, not π
pub fn rpautrat_detector_homographies() -> warp_lut::HomographyConfig {
    // the export settings but for the perspective amplitudes and the rotation range
    warp_lut::HomographyConfig {
        perspective_amplitude_x: 0.4,
        perspective_amplitude_y: 0.3,
        max_angle: 3.14,
        ..adaptation::rpautrat_export_homographies()
    }
}

/// The detector-only rounds: the detector that labelled (MagicPoint architecture) trained further
/// on its adaptation labels, both images of each pair a labelled sample; every other setting is the
/// SuperPoint stage's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorRoundConfig {
    /// The first `rounds` rounds train the detector only (the paper: 1 of 2). At least the last
    /// round trains the full SuperPoint.
    pub rounds: usize,
    pub steps: u64,
    /// Image pairs per step.
    pub batch: usize,
    /// Adam learning rate (rpautrat MagicPoint: 1e-3).
    pub lr: f64,
    /// Homographic mode: the random homographies (fisheye mode uses the training bank).
    pub homography: warp_lut::HomographyConfig,
    /// Zoom augmentation of the detector rounds (`SuperPointConfig::zoom`; `[1, 1]` = off).
    pub zoom: [f64; 2],
}

impl Default for DetectorRoundConfig {
    /// rpautrat `magic-point_coco_train.yaml`: 200 000 steps of 32 images (16 pairs), lr 1e-3.
    fn default() -> Self {
        DetectorRoundConfig {
            rounds: 1,
            steps: 200_000,
            batch: 16,
            lr: 1e-3,
            homography: rpautrat_detector_homographies(),
            zoom: [1.0, 1.0],
        }
    }
}

/// The recipe of the committed MagicPoint (`data/magicpoint/config.json`, read at build time).
fn committed_magicpoint() -> TrainConfig {
    serde_json::from_str(include_str!("../../../data/magicpoint/config.json"))
        .expect("data/magicpoint/config.json is a valid MagicPoint configuration (checked by the tests)")
}

/// `cpu` preset budgets (`docs/training.md`: chosen from step times measured with bf16 on 2 cores).
const CPU_IMAGES: usize = 600;
const CPU_ADAPTATION_NUM: usize = 50;
const CPU_DETECTOR_STEPS: u64 = 3000;
const CPU_DETECTOR_BATCH: usize = 2;
const CPU_SUPERPOINT_STEPS: u64 = 12_000;
/// The last SuperPoint steps of the `cpu` preset, at a tenth of its learning rate.
const CPU_DECAYED_STEPS: u64 = 2000;

/// Every hyperparameter of `train --stage all`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipelineConfig {
    /// Adaptation → training rounds (the paper: 2).
    pub rounds: usize,
    /// Train on an even sample of this many of the training images (0 = all of them).
    pub images: usize,
    pub magicpoint: TrainConfig,
    pub adaptation: AdaptStageConfig,
    /// The detector-only rounds (the first `detector.rounds` of `rounds`).
    pub detector: DetectorRoundConfig,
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
    /// Both rounds of one mode in under 3 hours on a 2-core CPU with bf16 (`docs/training.md`
    /// says how the budgets were chosen).
    Cpu,
}

impl PipelineConfig {
    pub fn paper() -> Self {
        PipelineConfig {
            rounds: 2,
            images: 0,
            magicpoint: TrainConfig {
                steps: 50_000,
                batch: 64,
                checkpoint_every: 1000,
                ..TrainConfig::default()
            },
            adaptation: AdaptStageConfig::default(),
            detector: DetectorRoundConfig::default(),
            superpoint: SuperPointConfig::default(),
        }
    }

    /// The SuperPoint stage's configuration for round `r` (1-based): detector-only for the first
    /// `detector.rounds` rounds, the full SuperPoint after.
    pub fn round_stage(&self, r: usize) -> SuperPointConfig {
        if r > self.detector.rounds {
            return self.superpoint.clone();
        }
        let d = &self.detector;
        SuperPointConfig {
            descriptor: false,
            init_from_detector: true,
            steps: d.steps,
            batch: d.batch,
            lr: d.lr,
            lr_schedule: Vec::new(),
            homography: d.homography.clone(),
            zoom: d.zoom,
            ..self.superpoint.clone()
        }
    }

    pub fn demo() -> Self {
        let paper = Self::paper();
        PipelineConfig {
            rounds: 2,
            images: 0,
            magicpoint: TrainConfig {
                steps: 100,
                batch: 8,
                checkpoint_every: 50,
                eval: EvalConfig { count: 50, ..paper.magicpoint.eval.clone() },
                ..paper.magicpoint
            },
            adaptation: AdaptStageConfig {
                params: AdaptationConfig { num: 10, ..AdaptationConfig::default() },
                ..AdaptStageConfig::default()
            },
            detector: DetectorRoundConfig { steps: 40, batch: 2, ..DetectorRoundConfig::default() },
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

    /// The `cpu` preset: the committed MagicPoint's recipe (`data/magicpoint/config.json`), then
    /// the paper's two rounds on an even sample of the training images, sized by the step times
    /// measured on a 2-core CPU with bf16 (`docs/training.md`): the SuperPoint round starts from the
    /// round-1 detector and uses the faster descriptor schedule found there (lr 1e-3, λ_d 0.25) and
    /// zoom augmentation up to 2× (the evaluation's matching side is twice the training side).
    pub fn cpu() -> Self {
        let sp = SuperPointConfig::default();
        PipelineConfig {
            rounds: 2,
            images: CPU_IMAGES,
            magicpoint: committed_magicpoint(),
            adaptation: AdaptStageConfig {
                params: AdaptationConfig { num: CPU_ADAPTATION_NUM, ..AdaptationConfig::default() },
                ..AdaptStageConfig::default()
            },
            detector: DetectorRoundConfig {
                steps: CPU_DETECTOR_STEPS,
                batch: CPU_DETECTOR_BATCH,
                ..DetectorRoundConfig::default()
            },
            superpoint: SuperPointConfig {
                steps: CPU_SUPERPOINT_STEPS,
                batch: 2,
                lr: 1e-3,
                // measured on the shorter schedule once shipped: 2000 steps at 1e-4 after 8000 at
                // 1e-3 raised the held-out scores of both modes (docs/training.md)
                lr_schedule: vec![LrMilestone {
                    from_step: CPU_SUPERPOINT_STEPS - CPU_DECAYED_STEPS,
                    lr: 1e-4,
                }],
                loss: superpoint_net::LossConfig { lambda_d: 0.25, ..sp.loss },
                init_from_detector: true,
                checkpoint_every: 250,
                threads: 2,
                // the test split is matched at twice the training side (512² vs 256²): without this the
                // fisheye-trained network's matching collapses there (docs/training.md)
                zoom: [1.0, 2.0],
                validation: ValidationConfig { every: 1000, images: 20, ..ValidationConfig::default() },
                ..sp
            },
        }
    }

    pub fn preset(p: Preset) -> Self {
        match p {
            Preset::Paper => Self::paper(),
            Preset::Demo => Self::demo(),
            Preset::Cpu => Self::cpu(),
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
            self.detector.rounds < self.rounds,
            "detector.rounds = {} of {} rounds: the last round must train the descriptor",
            self.detector.rounds,
            self.rounds
        );
        if self.detector.rounds > 0 {
            let d = &self.detector;
            ensure!(d.steps >= 1 && d.batch >= 1, "detector.steps and .batch must be ≥ 1");
            ensure!(d.lr.is_finite() && d.lr > 0.0, "detector.lr = {} must be positive", d.lr);
            d.homography.validate().context("detector.homography")?;
            self.round_stage(1).validate().context("detector round")?;
        }
        self.adaptation.params.validate().context("adaptation")?;
        self.magicpoint.validate().context("magicpoint")?;
        self.superpoint.validate().context("superpoint")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use adaptation::ViewWeight;

    #[test]
    fn presets_round_trip_and_overrides_touch_only_their_fields() {
        for p in [Preset::Paper, Preset::Demo, Preset::Cpu] {
            let c = PipelineConfig::preset(p);
            c.validate().unwrap();
            let back: PipelineConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
            assert_eq!(back, c);
            assert_eq!(PipelineConfig::with_overrides(p, "{}", "t").unwrap(), c);
        }
        let paper = PipelineConfig::paper();
        assert_eq!((paper.rounds, paper.adaptation.params.num, paper.superpoint.bank_warps), (2, 100, 2000));
        // the paper's schedule: round 1 trains the detector only, round 2 the full SuperPoint
        let (r1, r2) = (paper.round_stage(1), paper.round_stage(2));
        assert!(!r1.descriptor && r1.init_from_detector && r2.descriptor);
        assert_eq!((r1.steps, r1.batch, r1.lr), (200_000, 16, 1e-3));
        assert_eq!(r2, paper.superpoint);
        let d = &r1.homography;
        assert_eq!((d.perspective_amplitude_x, d.perspective_amplitude_y), (0.4, 0.3));
        assert_eq!(d.max_angle, 314.0 / 100.0, "rpautrat's 3.14");
        assert_eq!((r1.mode, r1.size, r1.sampling.clone()), (r2.mode, r2.size, r2.sampling.clone()));
        assert!(PipelineConfig::with_overrides(Preset::Paper, r#"{"detector": {"rounds": 2}}"#, "t").is_err());
        // the cpu preset starts from the committed MagicPoint's recipe
        let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/magicpoint/config.json");
        let mp: TrainConfig = serde_json::from_str(&std::fs::read_to_string(committed).unwrap()).unwrap();
        let cpu = PipelineConfig::cpu();
        assert_eq!(cpu.magicpoint, mp);
        assert!(cpu.round_stage(2).init_from_detector && !cpu.round_stage(1).descriptor);
        // its SuperPoint round ends at a tenth of the learning rate; the detector round does not decay
        let sp = cpu.round_stage(2);
        assert_eq!(
            (sp.lr_at(0), sp.lr_at(9999), sp.lr_at(10_000), sp.lr_at(11_999)),
            (1e-3, 1e-3, 1e-4, 1e-4)
        );
        assert!(cpu.round_stage(1).lr_schedule.is_empty());
        assert_eq!(
            (paper.superpoint.size, paper.superpoint.steps, paper.superpoint.lr),
            (256, 600_000, 1e-4)
        );
        assert_eq!(paper.superpoint.sampling, warp_lut::WarpSampling::default());
        // homographic adaptation as rpautrat's label export (magic-point_coco_export.yaml)
        let h = &paper.adaptation.params.homography;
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

    #[test]
    fn adaptation_weighs_views_equally_unless_told_and_names_a_bad_weighting() {
        for p in [Preset::Paper, Preset::Demo, Preset::Cpu] {
            assert_eq!(PipelineConfig::preset(p).adaptation.params.view_weight, ViewWeight::Equal);
        }
        let c = PipelineConfig::with_overrides(
            Preset::Cpu,
            r#"{"adaptation": {"view_weight": "resolution"}}"#,
            "t",
        )
        .unwrap();
        assert_eq!(c.adaptation.params.view_weight, ViewWeight::Resolution);
        let mut want = PipelineConfig::cpu();
        want.adaptation.params.view_weight = ViewWeight::Resolution;
        assert_eq!(c, want, "nothing else changes");
        // a configuration written before the field existed reads as the paper's mean
        let mut old = serde_json::to_value(PipelineConfig::cpu()).unwrap();
        old["adaptation"].as_object_mut().unwrap().remove("view_weight");
        let back: PipelineConfig = serde_json::from_value(old).unwrap();
        assert_eq!(back, PipelineConfig::cpu());
        let err = PipelineConfig::with_overrides(
            Preset::Cpu,
            r#"{"adaptation": {"view_weight": "area"}}"#,
            "w.json",
        )
        .unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains("w.json") && msg.contains("area"), "{msg}");
    }
    #[test]
    fn adaptation_is_one_object_of_adaptations_fields_and_the_precision() {
        let c = PipelineConfig::with_overrides(
            Preset::Demo,
            r#"{"adaptation": {"num": 7, "batch": 3, "erosion_radius": 2, "precision": "fp32"}}"#,
            "t",
        )
        .unwrap();
        let a = &c.adaptation;
        assert_eq!((a.params.num, a.params.batch, a.params.erosion_radius), (7, 3, 2));
        assert_eq!(a.precision, PrecisionChoice::Fp32);
        // one default: adaptation's (10 images per forward pass)
        assert_eq!(PipelineConfig::paper().adaptation.params, AdaptationConfig::default());
        assert_eq!(AdaptationConfig::default().batch, 10);
        let err = PipelineConfig::with_overrides(Preset::Demo, r#"{"adaptation": {"nmss": 2}}"#, "a.json")
            .unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains("nmss") && msg.contains("a.json"), "{msg}");
        let err = PipelineConfig::with_overrides(Preset::Demo, r#"{"adaptation": {"batch": 0}}"#, "b.json")
            .unwrap_err();
        assert!(format!("{err:#}").contains("batch"), "{err:#}");
    }

    #[test]
    fn run_configurations_written_before_keep_reading_as_they_were() {
        // the shipped runs' config.json: written by an earlier version (adaptation without the
        // fields it kept to itself then: erosion_radius, min_count, top_k)
        for run in ["fisheye-superpoint", "superpoint-homographic"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data").join(run).join("config.json");
            let text = std::fs::read_to_string(&path).unwrap();
            let old: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert!(old["adaptation"].get("erosion_radius").is_none(), "{run}: an old file");
            let cfg: PipelineConfig = serde_json::from_str(&text).unwrap();
            let a = &cfg.adaptation.params;
            assert_eq!(
                (a.erosion_radius, a.min_count, a.top_k),
                (3, 0, 0),
                "{run}: what adaptation used then"
            );
            // every field it had is written back as it was (through the text: `to_value` would
            // widen the f32 threshold)
            let back: serde_json::Value =
                serde_json::from_str(&serde_json::to_string(&cfg).unwrap()).unwrap();
            for (k, v) in old.as_object().unwrap() {
                if k == "adaptation" {
                    for (k2, v2) in v.as_object().unwrap() {
                        assert_eq!(&back[k][k2], v2, "{run}: adaptation.{k2}");
                    }
                } else {
                    assert_eq!(&back[k], v, "{run}: {k}");
                }
            }
        }
    }
}
