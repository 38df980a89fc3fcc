//! The parts every training stage shares besides the loop itself ([`crate::steps`]): the resume
//! check against the checkpoint, the run directory's `config.json`, and the final loss curve and
//! loss summary.

use crate::run::RunOptions;
use anyhow::{bail, Result};
use serde::Serialize;
use std::path::Path;
use superpoint_net::tch;

/// Refuse what cannot continue: resuming without a checkpoint, starting over one, or resuming with
/// a different identity (`same(checkpoint)` false; `what` names what must match).
pub fn check_resume<S>(
    run: &Path,
    state: Option<&S>,
    opts: RunOptions,
    same: impl FnOnce(&S) -> bool,
    what: &str,
) -> Result<()> {
    match (state, opts.resume) {
        (Some(s), true) if !same(s) => {
            bail!("{}: {what} from the checkpoint's (on resume only `steps` may change, and a learning-rate schedule from the checkpoint's step on)", run.display())
        }
        (Some(_), true) | (None, false) => Ok(()),
        (None, true) => bail!("{}: no checkpoint to resume from (run without --resume)", run.display()),
        (Some(_), false) => {
            bail!("{}: already holds a training run; pass --resume to continue it", run.display())
        }
    }
}

/// Create the run directory, write what the run depends on as `config.json`, and fix libtorch's
/// thread count (`threads > 0`) so that resumed runs compute the same.
pub fn start_run(run: &Path, identity: &impl Serialize, threads: usize) -> Result<()> {
    atomic_file::create_folder(run)?;
    atomic_file::write_bytes(&run.join("config.json"), &serde_json::to_vec_pretty(identity)?)?;
    if threads > 0 {
        tch::set_num_threads(threads as i32);
    }
    Ok(())
}

/// The last loss and the mean of the last 10 % of the steps.
#[derive(Clone, Copy, Debug)]
pub struct LossSummary {
    pub final_loss: f64,
    pub final_loss_mean: f64,
}

/// Draw `loss_curve.png` of the whole log into `run` — the loss panel under `title`, and the held-out
/// `validation` series beside it when there are any — and summarise the losses.
pub fn loss_curve(
    run: &Path,
    title: &str,
    steps: &[u64],
    losses: &[f64],
    validation: &[figures::Series],
) -> Result<LossSummary> {
    let figure = figures::training_curves(title, steps, losses, validation)?;
    atomic_file::write_png(&run.join("loss_curve.png"), &figure)?;
    let tail = (losses.len() / 10).max(1).min(losses.len());
    Ok(LossSummary {
        final_loss: losses.last().copied().unwrap_or(f64::NAN),
        final_loss_mean: losses[losses.len() - tail..].iter().sum::<f64>() / tail as f64,
    })
}
