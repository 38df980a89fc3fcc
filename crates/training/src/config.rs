//! The training configuration (JSON; every field optional, defaults = rpautrat's MagicPoint recipe
//! scaled to a CPU budget where noted).

use anyhow::{ensure, Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;
use superpoint_net::{DeviceChoice, PrecisionChoice};
use synthetic_shapes::{GeneratorConfig, HomographicConfig, PhotometricConfig};

/// The stage a [`TrainConfig`] trains, named in its JSON (`"stage": "magicpoint"`): only MagicPoint
/// (the detector on synthetic shapes). The stages of the whole pipeline are `pipeline`'s `Stage`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainStage {
    Magicpoint,
}

/// Held-out evaluation settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Evaluate at the end of training.
    pub enable: bool,
    /// Images in the held-out set (generated with `seed`, never used for training).
    pub count: u64,
    /// Seed of the held-out set (training uses `TrainConfig::seed`; keep them different).
    pub seed: u64,
    /// A prediction is correct within this distance (px) of an unmatched ground-truth point.
    pub correct_distance: f32,
    /// Box-NMS side (px) for every method.
    pub nms: u32,
    /// At most this many points per image and method.
    pub top_k: usize,
    /// Classical baselines evaluated beside MagicPoint (names the caller's `run::Baselines` understands; `cv_baselines::baseline` names in the CLI).
    pub baselines: Vec<String>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            enable: true,
            count: 500,
            seed: 1_000_003,
            correct_distance: 2.0,
            nms: 4,
            top_k: 1000,
            baselines: vec!["fast".into(), "harris".into(), "shi-tomasi".into()],
        }
    }
}

/// Everything a run depends on. Saved into the run directory; `--resume` refuses a different one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub stage: TrainStage,
    /// Optimisation steps in total.
    pub steps: u64,
    /// Images per step.
    pub batch: usize,
    /// Adam learning rate (rpautrat MagicPoint: 1e-3).
    pub lr: f64,
    /// Seed of the training images (batch `s` holds images `s·batch … s·batch + batch − 1`) and of
    /// the network initialisation.
    pub seed: u64,
    /// Write a checkpoint every this many steps (and at the end).
    pub checkpoint_every: u64,
    /// Batches generated ahead of the training step (bounded channel capacity).
    pub prefetch: usize,
    /// libtorch intra-op threads (0 = libtorch's default). Fixed so that resumed runs compute the same.
    pub threads: usize,
    /// Channels-last memory for the input and the convolution kernels (faster on CPU).
    pub channels_last: bool,
    /// Where to train (`auto` = CUDA when available).
    pub device: DeviceChoice,
    /// Compute precision (`auto` = bf16 where the hardware runs it natively): mixed precision with
    /// fp32 master weights and Adam state. A run records the precision it resolved to here.
    pub precision: PrecisionChoice,
    /// Batch-norm on the 65 logits (the rpautrat layout has it; off trains much faster from scratch).
    pub logits_bn: bool,
    /// Training images: size, shape mix, augmentation (photometric + homographic on by default).
    pub data: GeneratorConfig,
    pub eval: EvalConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            stage: TrainStage::Magicpoint,
            steps: 2000,
            batch: 16,
            lr: 1e-3,
            seed: 0,
            checkpoint_every: 100,
            prefetch: 4,
            threads: 0,
            channels_last: true,
            device: DeviceChoice::Auto,
            precision: PrecisionChoice::Auto,
            logits_bn: false,
            data: GeneratorConfig {
                photometric: PhotometricConfig::default(),
                homographic: HomographicConfig::default(),
                ..GeneratorConfig::default()
            },
            eval: EvalConfig::default(),
        }
    }
}

impl TrainConfig {
    /// Read a JSON config: the fields it gives override the defaults (the same loader as the
    /// pipeline's, `pipeline::config::PipelineConfig::load`); one error naming the file and the bad field.
    pub fn load(path: &Path) -> Result<TrainConfig> {
        load_overrides(&TrainConfig::default(), path, TrainConfig::validate)
    }

    pub fn validate(&self) -> Result<()> {
        ensure!(self.steps >= 1, "steps must be at least 1");
        ensure!(self.batch >= 1, "batch must be at least 1");
        ensure!(self.lr.is_finite() && self.lr > 0.0, "lr = {} must be positive", self.lr);
        ensure!(self.checkpoint_every >= 1, "checkpoint_every must be at least 1");
        ensure!(self.prefetch >= 1, "prefetch must be at least 1");
        ensure!(
            self.data.height.is_multiple_of(8) && self.data.width.is_multiple_of(8),
            "data size {}x{} (HxW) must be multiples of 8",
            self.data.height,
            self.data.width
        );
        self.data.validate().context("data")?;
        ensure!(self.eval.correct_distance > 0.0, "eval.correct_distance must be positive");
        Ok(())
    }
}

/// The one configuration loader of every stage: `base` with the fields of the JSON object in the
/// file `path` applied ([`apply_overrides`]).
pub fn load_overrides<T: Serialize + DeserializeOwned>(
    base: &T,
    path: &Path,
    validate: fn(&T) -> Result<()>,
) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading config {}", path.display()))?;
    apply_overrides(base, &text, &path.display().to_string(), validate)
}

/// `base` with the fields of the JSON object `overrides` (named `source` in errors) applied: objects
/// merge key by key, every other value replaces; unknown fields are errors; the result is validated.
pub fn apply_overrides<T: Serialize + DeserializeOwned>(
    base: &T,
    overrides: &str,
    source: &str,
    validate: fn(&T) -> Result<()>,
) -> Result<T> {
    let patch: Value = serde_json::from_str(overrides).with_context(|| format!("parsing config {source}"))?;
    ensure!(patch.is_object(), "config {source}: expected a JSON object");
    let mut v = serde_json::to_value(base)?;
    merge(&mut v, patch);
    let cfg: T = serde_json::from_value(v).with_context(|| format!("config {source}"))?;
    validate(&cfg).with_context(|| format!("config {source}"))?;
    Ok(cfg)
}

/// Merge `patch` into `base`: objects key by key (recursively), any other value replaces.
fn merge(base: &mut Value, patch: Value) {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_loader_for_every_stage_merges_onto_the_defaults() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("mp.json");
        std::fs::write(&p, r#"{"steps": 7, "data": {"height": 64}}"#).unwrap();
        let cfg = TrainConfig::load(&p).unwrap();
        let mut want = TrainConfig { steps: 7, ..TrainConfig::default() };
        want.data.height = 64;
        assert_eq!(cfg, want, "unnamed fields keep the stage's defaults, nested ones included");
        std::fs::write(&p, r#"{"step": 7}"#).unwrap();
        let e = format!("{:#}", TrainConfig::load(&p).unwrap_err());
        assert!(e.contains("step") && e.contains("mp.json"), "{e}");
        // a complete file (the committed MagicPoint's) reads as before
        let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/magicpoint/config.json");
        let direct: TrainConfig =
            serde_json::from_str(&std::fs::read_to_string(&committed).unwrap()).unwrap();
        assert_eq!(TrainConfig::load(&committed).unwrap(), direct);
    }
}
