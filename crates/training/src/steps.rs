//! The one training loop of every stage (MagicPoint on synthetic shapes, the detector rounds and
//! SuperPoint on pairs): batch `s` from a [`BatchSource`], one [`Trainer::step`] at the learning
//! rate of step `s`, the stage's record of the step (its log line, its validation), progress, and an
//! atomic checkpoint every `checkpoint_every` steps and after the last. The stages differ only in
//! their batches, their records and what their checkpoints name as the run's identity.

use crate::checkpoint;
use anyhow::{Context, Result};
use progress::Progress;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use superpoint_net::{StepLosses, TrainBatch, Trainer};

/// Where the batches of a run come from: batch `step` is a pure function of the run's seed and
/// `step`, so a resumed run repeats an uninterrupted one. Any `FnMut(step) -> Result<(batch,
/// extra)>` is one.
pub trait BatchSource {
    /// What a batch brings besides its tensors, handed to the step's record (MagicPoint: the
    /// generator's seconds).
    type Extra;
    /// The batch of `step` (called for `start, start + 1, …` in order).
    fn batch(&mut self, step: u64) -> Result<(TrainBatch, Self::Extra)>;
}

impl<X, F: FnMut(u64) -> Result<(TrainBatch, X)>> BatchSource for F {
    type Extra = X;
    fn batch(&mut self, step: u64) -> Result<(TrainBatch, X)> {
        self(step)
    }
}

/// The steps a loop runs and where it saves them.
pub struct Steps<'a, I> {
    /// The stage's run directory (`checkpoints/` goes there).
    pub run: &'a Path,
    /// Steps already done (0, or the checkpoint's step on resume).
    pub start: u64,
    /// The budget: the loop runs steps `start..steps`.
    pub steps: u64,
    pub checkpoint_every: u64,
    /// What the run depends on, saved in every checkpoint's `state.json` (compared on resume).
    pub identity: &'a I,
    /// The progress phase's label.
    pub label: &'a str,
}

/// One finished step, as the stage's record sees it.
pub struct StepDone<'a, X> {
    /// 0-based step index.
    pub step: u64,
    /// The step's losses (of its batch, before the update).
    pub losses: StepLosses,
    /// Seconds of the whole step (waiting for the batch included).
    pub step_seconds: f64,
    /// Seconds spent waiting for the batch.
    pub data_wait_seconds: f64,
    pub extra: X,
    /// The budget's last step.
    pub last: bool,
    /// The trainer after the update (a validation runs on `trainer.net`).
    pub trainer: &'a Trainer,
}

/// Run `spec`'s steps: for each, the batch, `trainer.adam.lr = lr_at(step)`, one step, then
/// `record(step)` — which writes the stage's log line and returns the status shown beside the
/// progress — then the checkpoint when one is due. `progress` sees one phase of `spec.steps` steps
/// that starts at `spec.start`.
pub fn run_steps<S, I>(
    trainer: &mut Trainer,
    source: &mut S,
    spec: &Steps<'_, I>,
    lr_at: impl Fn(u64) -> f64,
    progress: &dyn Progress,
    mut record: impl FnMut(StepDone<'_, S::Extra>) -> Result<String>,
) -> Result<()>
where
    S: BatchSource,
    I: Serialize + Clone,
{
    progress.start_at(spec.label, spec.steps, spec.start);
    for step in spec.start..spec.steps {
        let ts = Instant::now();
        let (batch, extra) = source.batch(step)?;
        let wait = ts.elapsed().as_secs_f64();
        trainer.adam.lr = lr_at(step);
        let losses = trainer.step(&batch).with_context(|| format!("step {step}"))?;
        let last = step + 1 == spec.steps;
        let status = record(StepDone {
            step,
            losses,
            step_seconds: ts.elapsed().as_secs_f64(),
            data_wait_seconds: wait,
            extra,
            last,
            trainer,
        })?;
        progress.status(&status);
        progress.advance();
        if (step + 1) % spec.checkpoint_every == 0 || last {
            checkpoint::save(spec.run, step + 1, trainer, spec.identity)?;
        }
    }
    progress.finish();
    Ok(())
}
