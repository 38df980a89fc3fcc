//! How a benchmark runs: its worker threads, and where its progress goes — the workspace's one
//! [`Progress`] trait (crate `progress`): one phase at a time (a method, a metric and an NMS value
//! over all pairs), and one-line notes. The library never draws progress itself.

pub use ::progress::{Hidden, Progress, Quiet};

/// How to run a benchmark: worker threads and where progress goes.
#[derive(Clone, Copy)]
pub struct Execution<'a> {
    /// Worker threads for the evaluation (`None`: all cores).
    pub jobs: Option<usize>,
    pub progress: &'a dyn Progress,
}

impl Default for Execution<'_> {
    fn default() -> Self {
        Execution { jobs: None, progress: &Quiet }
    }
}

impl Execution<'_> {
    pub(crate) fn pool(&self) -> anyhow::Result<rayon::ThreadPool> {
        use anyhow::Context;
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(j) = self.jobs {
            anyhow::ensure!(j > 0, "--jobs must be ≥ 1");
            b = b.num_threads(j);
        }
        b.build().context("starting the worker threads")
    }
}
