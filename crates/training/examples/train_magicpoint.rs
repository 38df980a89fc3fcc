//! Train MagicPoint without building the whole command-line tool:
//! `cargo run -p training --example train_magicpoint -- CONFIG.json RUN_DIR [--resume]`
//! (the same as `fsp train --stage magicpoint --config CONFIG.json --out RUN_DIR`).

use anyhow::{Context, Result};
use std::path::PathBuf;
use training::magicpoint::train;
use training::{RunOptions, TrainConfig};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [config, out, rest @ ..] = args.as_slice() else {
        anyhow::bail!("usage: train_magicpoint CONFIG.json RUN_DIR [--resume]");
    };
    let cfg = TrainConfig::load(&PathBuf::from(config)).context("loading the configuration")?;
    let resume = rest.iter().any(|a| a == "--resume");
    let report = train(
        &cfg,
        &PathBuf::from(out),
        RunOptions { resume, progress: &progress::Quiet },
        &cv_baselines::baseline,
    )?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
