//! Writing to standard output without panicking: `print!` panics when stdout is closed or full.
//!
//! A closed pipe (`fsp camera-info … | head -1`) ends the program quietly with status 141
//! (128 + SIGPIPE, what a shell reports for a Unix tool killed by the signal); any other write
//! error (a full disk, a descriptor the shell closed with `>&-`) is returned, so the command ends
//! with one line naming the problem and a non-zero status.

use anyhow::{Context, Result};
use std::io::{ErrorKind, Write};

/// Status of a program whose output pipe was closed.
pub const BROKEN_PIPE_STATUS: i32 = 141;

/// Write `text` to standard output and flush it. A standard output that was closed when the
/// program started ([`closed_at_start`]) is an error, as a full disk is.
pub fn print(text: &str) -> Result<()> {
    if closed_at_start() {
        anyhow::bail!("writing to standard output: it is closed (Bad file descriptor); nothing was written");
    }
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == ErrorKind::BrokenPipe => std::process::exit(BROKEN_PIPE_STATUS),
        Err(e) => Err(e).context("writing to standard output"),
    }
}

/// Whether standard output was closed when the program started (`fsp completions bash >&-`).
/// The Rust runtime then opens `/dev/null` on descriptor 1 before `main`, so every write would
/// succeed and vanish, and the command would report success having written nothing. It opens it
/// read-write, where a shell's `> /dev/null` opens it write-only: descriptor 1 on `/dev/null`,
/// read-write, is the closed descriptor. Read from `/proc/self` (Linux); `false` elsewhere.
fn closed_at_start() -> bool {
    static CLOSED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *CLOSED.get_or_init(|| {
        let on_null =
            std::fs::read_link("/proc/self/fd/1").is_ok_and(|t| t == std::path::Path::new("/dev/null"));
        let flags = || -> Option<u32> {
            let info = std::fs::read_to_string("/proc/self/fdinfo/1").ok()?;
            let octal = info.lines().find_map(|l| l.strip_prefix("flags:"))?;
            u32::from_str_radix(octal.trim(), 8).ok()
        };
        // O_ACCMODE = 0o3, O_RDWR = 0o2
        on_null && flags().is_some_and(|f| f & 0o3 == 0o2)
    })
}

/// `println!` through [`print`]: formats one line and writes it, giving the write's `Result`.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::stdout::print(&format!("{}\n", format_args!($($arg)*)))
    };
}
pub(crate) use outln;
