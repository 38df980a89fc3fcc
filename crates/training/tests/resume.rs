//! Reliability: a training process killed mid-run and resumed produces the same loss for every step
//! as an uninterrupted run, and no checkpoint file is ever truncated.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use training::magicpoint::train;
use training::{log, RunOptions, TrainConfig};

/// A run small enough for seconds: 32×32 images, batch 2, a checkpoint every 5 steps, one thread.
fn tiny(steps: u64) -> TrainConfig {
    let mut cfg = TrainConfig { steps, batch: 2, checkpoint_every: 5, threads: 1, ..TrainConfig::default() };
    cfg.device = superpoint_net::DeviceChoice::Cpu;
    cfg.data.height = 32;
    cfg.data.width = 32;
    cfg.eval.enable = false;
    cfg
}

const STEPS: u64 = 150;
const CHILD_ENV: &str = "TRAINING_TEST_CHILD_RUN";

/// Entry point of the child process (does nothing in a normal test run).
#[test]
#[ignore]
fn child_process_entry() {
    if let Ok(dir) = std::env::var(CHILD_ENV) {
        let resume = training::checkpoint::read_state(Path::new(&dir)).unwrap().is_some();
        train(
            &tiny(STEPS),
            Path::new(&dir),
            RunOptions { resume, ..Default::default() },
            &cv_baselines::baseline,
        )
        .unwrap();
    }
}

fn spawn_child(dir: &Path) -> std::process::Child {
    Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "child_process_entry", "--ignored", "--nocapture", "--test-threads", "1"])
        .env(CHILD_ENV, dir)
        .spawn()
        .unwrap()
}

fn losses(dir: &Path) -> Vec<(u64, f64)> {
    log::read(&dir.join("log.jsonl")).unwrap().into_iter().map(|r| (r.step, r.loss)).collect()
}

/// Every file in the checkpoint directory parses completely.
fn assert_checkpoints_whole(dir: &Path) {
    let ck = training::checkpoint::dir(dir);
    let Ok(entries) = std::fs::read_dir(&ck) else { return };
    for e in entries {
        let p: PathBuf = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue; // an in-flight temporary file, never read
        }
        if name.ends_with(".safetensors") {
            // A concurrent cleanup may delete an old pair between listing and reading.
            if let Ok(bytes) = std::fs::read(&p) {
                safetensors::SafeTensors::deserialize(&bytes)
                    .unwrap_or_else(|e| panic!("{name} truncated: {e}"));
            }
        } else if name == "state.json" {
            let bytes = std::fs::read(&p).unwrap();
            serde_json::from_slice::<serde_json::Value>(&bytes)
                .unwrap_or_else(|e| panic!("state.json broken: {e}"));
        }
    }
}

#[test]
fn killed_and_resumed_run_matches_uninterrupted_run() {
    let root = tempfile::tempdir().unwrap();
    let (full, killed) = (root.path().join("full"), root.path().join("killed"));

    // The reference run in its own process too: libtorch's global generator (initialisation) must
    // not be shared with tests running beside it.
    assert!(spawn_child(&full).wait().unwrap().success());
    let want = losses(&full);
    assert_eq!(want.len() as u64, STEPS);

    // Kill the child once it has logged a good part of the run, checking checkpoints meanwhile.
    let mut child = spawn_child(&killed);
    let t = Instant::now();
    let mut seen = 0;
    while seen < 50 {
        assert!(t.elapsed() < Duration::from_secs(120), "child made no progress");
        assert!(child.try_wait().unwrap().is_none(), "child finished before it could be killed");
        assert_checkpoints_whole(&killed);
        seen = log::read(&killed.join("log.jsonl")).map(|l| l.len()).unwrap_or(0);
        std::thread::sleep(Duration::from_millis(3));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert_checkpoints_whole(&killed);
    let state = training::checkpoint::read_state(&killed).unwrap().expect("a checkpoint was written");
    assert!(state.step > 0 && state.step < STEPS, "killed mid-run at checkpoint step {}", state.step);

    // Resume in a new process, to completion.
    let status = spawn_child(&killed).wait().unwrap();
    assert!(status.success());
    assert_checkpoints_whole(&killed);
    let got = losses(&killed);
    assert_eq!(got.len(), want.len(), "one log line per step");
    for (g, w) in got.iter().zip(&want) {
        assert_eq!(g, w, "step {} differs after resume", w.0);
    }
    // The final weights are identical too.
    let a = std::fs::read(full.join("magicpoint.safetensors")).unwrap();
    let b = std::fs::read(killed.join("magicpoint.safetensors")).unwrap();
    assert!(a == b, "final weights differ");
}

#[test]
fn resume_rejects_a_changed_configuration_and_a_fresh_start_over_a_run() {
    let root = tempfile::tempdir().unwrap();
    train(&tiny(6), root.path(), RunOptions::default(), &cv_baselines::baseline).unwrap();
    let e =
        train(&tiny(6), root.path(), RunOptions::default(), &cv_baselines::baseline).unwrap_err().to_string();
    assert!(e.contains("--resume"), "{e}");
    let changed = TrainConfig { lr: 5e-4, ..tiny(6) };
    let e = train(
        &changed,
        root.path(),
        RunOptions { resume: true, ..Default::default() },
        &cv_baselines::baseline,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("differs"), "{e}");
    // Extending the number of steps is allowed and continues from step 6.
    let r = train(
        &tiny(8),
        root.path(),
        RunOptions { resume: true, ..Default::default() },
        &cv_baselines::baseline,
    )
    .unwrap();
    assert_eq!(r.steps, 8);
    assert_eq!(losses(root.path()).len(), 8);
    let e = train(
        &tiny(6),
        &root.path().join("none"),
        RunOptions { resume: true, ..Default::default() },
        &cv_baselines::baseline,
    )
    .unwrap_err();
    assert!(e.to_string().contains("no checkpoint"));
}
