//! Checkpoints: `checkpoints/weights-NNNNNNNN.safetensors` (network variables, state_dict names,
//! batch-norm statistics included), `checkpoints/adam-NNNNNNNN.safetensors` (Adam moments) and
//! `checkpoints/state.json`, written last, naming the pair it belongs to. Every file is written
//! atomically, so a kill at any moment leaves `state.json` pointing at a complete older pair.

use crate::config::TrainConfig;
use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use superpoint_net::{Adam, LayoutChoice, SuperPointNet, Trainer};

/// `state.json`. `C` is what the run depends on (its configuration), compared on resume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State<C = TrainConfig> {
    /// Steps completed: the next step to run. Its batch is images `step·batch …` of `config.seed`.
    pub step: u64,
    /// Adam's step count (equals `step`).
    pub adam_t: u64,
    /// File names inside `checkpoints/`.
    pub weights: String,
    pub optimizer: String,
    pub config: C,
}

pub fn dir(run: &Path) -> PathBuf {
    run.join("checkpoints")
}

/// Write the checkpoint of `trainer` after `step` completed steps, with the stage's run description
/// `config` (MagicPoint: its `TrainConfig`); deletes older weight/optimizer files after
/// `state.json` names the new pair.
pub fn save<C: Serialize + Clone>(run: &Path, step: u64, trainer: &Trainer, config: &C) -> Result<()> {
    let d = dir(run);
    let weights = format!("weights-{step:08}.safetensors");
    let optimizer = format!("adam-{step:08}.safetensors");
    trainer.net.save(&d.join(&weights))?;
    trainer.adam.save_state(&d.join(&optimizer))?;
    let state = State {
        step,
        adam_t: trainer.adam.t,
        weights: weights.clone(),
        optimizer: optimizer.clone(),
        config: config.clone(),
    };
    atomic_file::write_bytes(&d.join("state.json"), &serde_json::to_vec_pretty(&state)?)?;
    for e in std::fs::read_dir(&d).with_context(|| format!("listing {}", d.display()))? {
        let name = e?.file_name().to_string_lossy().into_owned();
        let old =
            (name.starts_with("weights-") || name.starts_with("adam-")) && name.ends_with(".safetensors");
        if old && name != weights && name != optimizer {
            let _ = std::fs::remove_file(d.join(&name));
        }
    }
    Ok(())
}

/// The state of the last MagicPoint checkpoint, if any.
pub fn read_state(run: &Path) -> Result<Option<State>> {
    read_state_as(run)
}

/// [`read_state`] for any stage's run description.
pub fn read_state_as<C: DeserializeOwned>(run: &Path) -> Result<Option<State<C>>> {
    let p = dir(run).join("state.json");
    match std::fs::read(&p) {
        Ok(bytes) => {
            Ok(Some(serde_json::from_slice(&bytes).with_context(|| format!("parsing {}", p.display()))?))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("reading {}", p.display())),
    }
}

/// Load the network and optimiser of any stage's checkpoint, Adam with learning rate `lr`.
pub fn load<C>(
    run: &Path,
    state: &State<C>,
    device: superpoint_net::tch::Device,
    lr: f64,
) -> Result<(SuperPointNet, Adam)> {
    let d = dir(run);
    let net = SuperPointNet::load(&d.join(&state.weights), LayoutChoice::Auto, device)?;
    let mut adam = Adam::new(&net, lr);
    adam.load_state(&d.join(&state.optimizer), state.adam_t)?;
    Ok((net, adam))
}
