//! How a long computation tells its caller what it is doing: one phase at a time (a benchmark's
//! method over all pairs, a training stage's steps, adaptation over images) with a short status, and
//! one-line notes. The libraries never draw progress themselves: the `fsp` binary implements
//! [`Progress`] with bars on standard error, tests and quiet runs use [`Quiet`] or [`Hidden`].
//!
//! ```
//! use progress::Progress;
//! use std::sync::atomic::{AtomicU64, Ordering};
//!
//! /// Counts the steps it is told about.
//! struct Count(AtomicU64);
//! impl Progress for Count {
//!     fn advance(&self) {
//!         self.0.fetch_add(1, Ordering::Relaxed);
//!     }
//!     fn note(&self, _message: &str) {}
//! }
//! let count = Count(AtomicU64::new(0));
//! count.start_at("train", 10, 4); // a resumed run: 4 of 10 steps were done before
//! for _ in 4..10 {
//!     count.status("loss 0.5");
//!     count.advance();
//! }
//! count.finish();
//! assert_eq!(count.0.load(Ordering::Relaxed), 6);
//! ```

/// Receives a computation's progress. Every method has a default, so an implementation overrides
/// only what it shows; [`Quiet`] shows nothing but the notes, [`Hidden`] nothing at all.
pub trait Progress: Sync {
    /// A phase of `len` steps starts.
    fn start(&self, _label: &str, _len: u64) {}
    /// A phase of `len` steps starts with `done` of them already done (a resumed training run).
    fn start_at(&self, label: &str, len: u64, _done: u64) {
        self.start(label, len);
    }
    /// One step of the current phase is done (called from worker threads).
    fn advance(&self) {}
    /// A short status of the current phase (a training step's loss), shown beside its progress.
    fn status(&self, _message: &str) {}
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

/// Nothing at all: no progress and no notes.
pub struct Hidden;

impl Progress for Hidden {
    fn note(&self, _message: &str) {}
}
