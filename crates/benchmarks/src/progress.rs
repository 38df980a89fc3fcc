//! How a benchmark tells its caller what it is doing: one phase at a time (a method, a metric and an
//! NMS value over all pairs), and one-line notes. The library never draws progress itself.

/// Receives a benchmark's progress. Every method has a default, so an implementation overrides only
/// what it shows; [`Quiet`] shows nothing but the notes.
pub trait Progress: Sync {
    /// A phase of `len` steps starts.
    fn start(&self, _label: &str, _len: u64) {}
    /// One step of the current phase is done (called from worker threads).
    fn advance(&self) {}
    /// The current phase is over.
    fn finish(&self) {}
    /// A one-line message for the user (standard error by default).
    fn note(&self, message: &str) {
        eprintln!("{message}");
    }
}

/// No progress display; notes still go to standard error.
pub struct Quiet;

impl Progress for Quiet {}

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
