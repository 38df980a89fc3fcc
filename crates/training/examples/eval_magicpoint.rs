//! Evaluate MagicPoint weights (and the configured baselines) on the held-out synthetic set:
//! `cargo run -p training --example eval_magicpoint -- CONFIG.json WEIGHTS.safetensors [OUT_DIR]`
//! prints the AP table; with `OUT_DIR`, writes `eval.json` and `eval.md` there.

use anyhow::{Context, Result};
use std::path::PathBuf;
use superpoint_net::{tch::Device, LayoutChoice, SuperPointNet};
use training::eval::markdown_table;
use training::run::run_eval;
use training::TrainConfig;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [config, weights, rest @ ..] = args.as_slice() else {
        anyhow::bail!("usage: eval_magicpoint CONFIG.json WEIGHTS.safetensors [OUT_DIR]");
    };
    let cfg = TrainConfig::load(&PathBuf::from(config)).context("loading the configuration")?;
    let net = SuperPointNet::load(&PathBuf::from(weights), LayoutChoice::Auto, Device::Cpu)?;
    let results = run_eval(&cfg, &net, &cv_baselines::baseline)?;
    let md = markdown_table(&results);
    print!("{md}");
    if let Some(out) = rest.first() {
        let out = PathBuf::from(out);
        atomic_file::write_bytes(&out.join("eval.json"), &serde_json::to_vec_pretty(&results)?)?;
        atomic_file::write_bytes(&out.join("eval.md"), md.as_bytes())?;
    }
    Ok(())
}
