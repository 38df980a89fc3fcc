//! Progress display: the libraries report phases, statuses and notes through the workspace's one
//! `progress::Progress` trait (re-exported as `benchmarks::Progress`), the CLI draws them as bars
//! on stderr.

use indicatif::{ProgressBar, ProgressStyle};
use std::sync::Mutex;

/// The bar of a phase: its label padded to 40 columns, then the phase's status (a training step's
/// loss).
const PHASE_TEMPLATE: &str = "{prefix:40} [{bar:30}] {pos}/{len} {elapsed}/{eta} {msg}";
/// The bar of a one-phase command over images (`detect`, `match`): its label unpadded.
const IMAGES_TEMPLATE: &str = "{prefix} [{bar:30}] {pos}/{len} {elapsed}/{eta} {msg}";

/// One bar per phase, `label [====>   ] pos/len elapsed/eta`; with `quiet` (`--quiet`) no bars and
/// no notes — errors still reach standard error.
pub struct Bars {
    bar: Mutex<Option<ProgressBar>>,
    quiet: bool,
    template: &'static str,
}

impl Default for Bars {
    fn default() -> Bars {
        Bars::new(false)
    }
}

impl Bars {
    pub fn new(quiet: bool) -> Bars {
        Bars { bar: Mutex::new(None), quiet, template: PHASE_TEMPLATE }
    }

    /// The bars of a command with one phase over images (`detect`, `match`): the label is not
    /// padded, `detect [====>   ] 3/10 …`.
    pub fn images(quiet: bool) -> Bars {
        Bars { template: IMAGES_TEMPLATE, ..Bars::new(quiet) }
    }
}

impl benchmarks::Progress for Bars {
    fn note(&self, message: &str) {
        if self.quiet {
            return;
        }
        // above the current bar when one is drawn (standard error is a terminal)
        match self.bar.lock().expect("progress lock").as_ref() {
            Some(b) if !b.is_hidden() => b.println(message),
            _ => eprintln!("{message}"),
        }
    }

    fn start(&self, label: &str, len: u64) {
        self.start_at(label, len, 0);
    }

    fn start_at(&self, label: &str, len: u64, done: u64) {
        if self.quiet {
            return;
        }
        let bar = ProgressBar::new(len);
        bar.set_style(
            ProgressStyle::with_template(self.template).expect("valid template").progress_chars("=> "),
        );
        bar.set_prefix(label.to_string());
        bar.set_position(done);
        *self.bar.lock().expect("progress lock") = Some(bar);
    }

    fn status(&self, message: &str) {
        if let Some(b) = self.bar.lock().expect("progress lock").as_ref() {
            b.set_message(message.to_string());
        }
    }

    fn advance(&self) {
        if let Some(b) = self.bar.lock().expect("progress lock").as_ref() {
            b.inc(1);
        }
    }

    fn finish(&self) {
        if let Some(b) = self.bar.lock().expect("progress lock").take() {
            b.finish_and_clear();
        }
    }
}
