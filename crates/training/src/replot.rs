//! Redraw a stage's figure from its run directory — while it trains (to watch a long run) or after
//! (runs drawn by an older version).

use crate::log;
use crate::superpoint::{write_curves, StepRecord, SuperPointConfig};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// Redraw `loss_curve.png` (and for a pair-training stage `validation.csv`) of the stage run in
/// `run` from its `log.jsonl`; the stage kind comes from `config.json`. Returns the figure's path.
pub fn replot(run: &Path) -> Result<PathBuf> {
    let config_path = run.join("config.json");
    let text = std::fs::read_to_string(&config_path)
        .with_context(|| format!("{}: not a training stage's run directory", config_path.display()))?;
    let identity: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", config_path.display()))?;
    let log_path = run.join("log.jsonl");
    if !log_path.exists() {
        bail!("{}: no training log yet", log_path.display());
    }
    let pair_stage = identity.get("config").and_then(|c| c.get("mode")).is_some();
    if pair_stage {
        let cfg: SuperPointConfig = serde_json::from_value(identity["config"].clone())
            .with_context(|| format!("{}: not a SuperPoint stage's configuration", config_path.display()))?;
        let records: Vec<StepRecord> = log::read_as(&log_path)?;
        write_curves(run, &cfg.figure_title(), &records)?;
    } else {
        crate::run::write_curve(run, &log::read(&log_path)?)?;
    }
    Ok(run.join("loss_curve.png"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) {
        std::fs::write(dir.join(name), text).unwrap();
    }

    #[test]
    fn replot_draws_both_kinds_of_stage_and_refuses_other_folders() {
        let dir = tempfile::tempdir().unwrap();
        let sp = dir.path().join("sp");
        std::fs::create_dir(&sp).unwrap();
        let cfg = serde_json::json!({ "config": SuperPointConfig::default() });
        write(&sp, "config.json", &cfg.to_string());
        let mut log = String::new();
        for step in 0..40u64 {
            let validation = (step % 10 == 9).then(|| {
                serde_json::json!({"repeatability_illumination": 0.9, "repeatability_viewpoint": 0.7,
                    "matching_score_illumination": 0.8, "matching_score_viewpoint": 0.02 * step as f64, "pairs": 4})
            });
            let mut r = serde_json::json!({"step": step, "loss": 5.0 / (1.0 + step as f64), "det_a": 1.0,
                "det_b": 1.0, "desc": 0.001, "step_seconds": 0.5, "data_wait_seconds": 0.0});
            if let Some(v) = validation {
                r["validation"] = v;
            }
            log.push_str(&format!("{r}\n"));
        }
        write(&sp, "log.jsonl", &log);
        let png = replot(&sp).unwrap();
        let fig = datasets::image_file::open(&png).unwrap().to_rgb8();
        assert_eq!(fig.width(), 2 * figures::chart::PANEL.0, "the validation panel is beside the loss");
        let csv = std::fs::read_to_string(sp.join("validation.csv")).unwrap();
        assert_eq!(csv.lines().count(), 5, "a header and four validations");
        assert!(csv.lines().nth(4).unwrap().starts_with("40,0.9"), "{csv}");

        let mp = dir.path().join("mp");
        std::fs::create_dir(&mp).unwrap();
        write(&mp, "config.json", "{\"steps\": 3}");
        let rec = |s: u64| {
            format!("{{\"step\":{s},\"loss\":1.5,\"step_seconds\":0.1,\"data_wait_seconds\":0.0,\"gen_seconds\":0.0}}\n")
        };
        write(&mp, "log.jsonl", &(0..3).map(rec).collect::<String>());
        let fig = datasets::image_file::open(&replot(&mp).unwrap()).unwrap().to_rgb8();
        assert_eq!(fig.width(), figures::chart::PANEL.0, "MagicPoint: the loss alone");

        let e = format!("{:#}", replot(dir.path()).unwrap_err());
        assert!(e.contains("config.json") && e.contains("run directory"), "{e}");
        std::fs::remove_file(mp.join("log.jsonl")).unwrap();
        let e = format!("{:#}", replot(&mp).unwrap_err());
        assert!(e.contains("log.jsonl"), "{e}");
    }
}
