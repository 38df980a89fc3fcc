//! The JSON-lines training log: one record per step. On resume the log is cut back to the steps
//! before the checkpoint (a kill may have left later steps or half a line) and rewritten
//! atomically, then appended to. Generic over the record type, so every stage shares it.

use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// One line of a MagicPoint `log.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogRecord {
    /// 0-based step index.
    pub step: u64,
    /// Detector loss of the step's batch (before the update).
    pub loss: f64,
    /// Seconds of the whole step (waiting for data included).
    pub step_seconds: f64,
    /// Seconds spent waiting for the data thread.
    pub data_wait_seconds: f64,
    /// Seconds the generator took for this batch (on its own thread).
    pub gen_seconds: f64,
}

/// A log record with its step index (0-based).
pub trait Stepped {
    fn step(&self) -> u64;
}

impl Stepped for LogRecord {
    fn step(&self) -> u64 {
        self.step
    }
}

/// Every complete MagicPoint record; a trailing partial line is ignored.
pub fn read(path: &Path) -> Result<Vec<LogRecord>> {
    read_as(path)
}

/// Keep only MagicPoint records with `step < upto`.
pub fn truncate(path: &Path, upto: u64) -> Result<()> {
    truncate_as::<LogRecord>(path, upto)
}

/// [`read`] for any record type (a missing file is an empty log).
pub fn read_as<R: DeserializeOwned>(path: &Path) -> Result<Vec<R>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let complete = text.ends_with('\n');
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::with_capacity(lines.len());
    for (i, line) in lines.iter().enumerate() {
        if i + 1 == lines.len() && !complete {
            break;
        }
        out.push(serde_json::from_str(line).with_context(|| format!("{} line {}", path.display(), i + 1))?);
    }
    Ok(out)
}

/// [`truncate`] for any record type (rewritten atomically).
pub fn truncate_as<R: Stepped + Serialize + DeserializeOwned>(path: &Path, upto: u64) -> Result<()> {
    let keep: Vec<R> = read_as::<R>(path)?.into_iter().filter(|r| r.step() < upto).collect();
    atomic_file::write_with(path, |w| {
        for r in &keep {
            serde_json::to_writer(&mut *w, r)?;
            w.write_all(b"\n")?;
        }
        Ok(())
    })
}

/// An append-only writer: one line per record, each written with a single `write`.
pub struct LogWriter(std::fs::File);

impl LogWriter {
    pub fn open(path: &Path) -> Result<LogWriter> {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok(LogWriter(f))
    }

    pub fn append(&mut self, r: &LogRecord) -> Result<()> {
        self.append_as(r)
    }

    /// [`LogWriter::append`] for any record type.
    pub fn append_as<R: Serialize>(&mut self, r: &R) -> Result<()> {
        let mut line = serde_json::to_vec(r)?;
        line.push(b'\n');
        self.0.write_all(&line).context("appending to the training log")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(step: u64) -> LogRecord {
        LogRecord {
            step,
            loss: step as f64 * 0.5,
            step_seconds: 1.0,
            data_wait_seconds: 0.0,
            gen_seconds: 0.1,
        }
    }

    #[test]
    fn partial_last_line_is_ignored_and_truncation_keeps_earlier_steps() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("log.jsonl");
        let mut w = LogWriter::open(&p).unwrap();
        for s in 0..5 {
            w.append(&rec(s)).unwrap();
        }
        drop(w);
        // A kill in the middle of a write leaves half a line.
        let mut f = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(b"{\"step\": 5, \"lo").unwrap();
        assert_eq!(read(&p).unwrap(), (0..5).map(rec).collect::<Vec<_>>());
        truncate(&p, 3).unwrap();
        assert_eq!(read(&p).unwrap(), (0..3).map(rec).collect::<Vec<_>>());
        assert!(std::fs::read_to_string(&p).unwrap().ends_with('\n'));
        assert!(read(&d.path().join("missing.jsonl")).unwrap().is_empty());
    }
}
