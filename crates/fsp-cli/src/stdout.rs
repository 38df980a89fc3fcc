//! Writing to standard output without panicking: `print!` panics when stdout is closed or full.
//!
//! A closed pipe (`fsp camera-info … | head -1`) ends the program quietly with status 141
//! (128 + SIGPIPE, what a shell reports for a Unix tool killed by the signal); any other write
//! error (a full disk, a closed descriptor) is returned, so the command ends with one line naming
//! the problem and a non-zero status.

use anyhow::{Context, Result};
use std::io::{ErrorKind, Write};

/// Status of a program whose output pipe was closed.
pub const BROKEN_PIPE_STATUS: i32 = 141;

/// Write `text` to standard output and flush it.
pub fn print(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == ErrorKind::BrokenPipe => std::process::exit(BROKEN_PIPE_STATUS),
        Err(e) => Err(e).context("writing to standard output"),
    }
}

/// `println!` through [`print`]: formats one line and writes it, giving the write's `Result`.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::stdout::print(&format!("{}\n", format_args!($($arg)*)))
    };
}
pub(crate) use outln;
