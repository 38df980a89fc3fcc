//! What the workspace's tests need from outside the repository, asked for one way: fixtures in the
//! checkout's sibling `shared/fixtures` folder, the Python environment of `$FSP_PYTHON`, and bf16
//! hardware.
//!
//! Each `require_*` returns what the test needs or, when it is missing, says so in one line
//! `skipped: <test>: <why>` on standard error and returns `None` (`false`); the test then returns
//! early or leaves out the part that needs it. The same line is appended to the file named by
//! `$FSP_SKIP_LOG` when that is set — `cargo xtask test` sets it and lists the skips at the end, since
//! libtest hides a passing test's output.
//!
//! Under `CI=true` a missing fixture or Python environment fails the test instead: CI has both, so a
//! skip there would hide a broken path. Missing bf16 hardware is a skip everywhere (CI machines
//! without it are legitimate).
//!
//! Standard library only; only ever a dev-dependency.

use std::fmt::Display;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The variable naming the file every skip is appended to (one line each).
pub const SKIP_LOG_ENV: &str = "FSP_SKIP_LOG";

/// Whether this is a CI run (`CI=true`), where a missing fixture or Python is a failure.
pub fn on_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

/// The workspace root (the folder holding the root `Cargo.toml`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The sibling `shared` folder of the checkout (`<workspace>/../shared`), when present.
pub fn shared_dir() -> Option<PathBuf> {
    let d = workspace_root().join("../shared");
    d.is_dir().then_some(d)
}

/// The fixture file `shared/fixtures/<rel>` (real calibrations and images, kept out of the
/// repository), or `None` after reporting the skip. Panics under `CI=true` when it is missing.
#[track_caller]
pub fn require_fixture(rel: &str) -> Option<PathBuf> {
    let found = shared_dir().map(|d| d.join("fixtures").join(rel)).filter(|p| p.is_file());
    if found.is_none() {
        let why = match shared_dir() {
            None => format!("../shared not found (fixture {rel})"),
            Some(_) => format!("fixture {rel} not found under ../shared/fixtures"),
        };
        unavailable(&why, true);
    }
    found
}

/// The Python of `$FSP_PYTHON` (set by `cargo xtask test` and `cargo xtask env`) when it imports
/// every one of `modules`, or `None` after reporting the skip. Panics under `CI=true` when it is
/// missing or lacks a module.
#[track_caller]
pub fn require_python(modules: &[&str]) -> Option<PathBuf> {
    let Some(py) = std::env::var_os("FSP_PYTHON").map(PathBuf::from) else {
        let why = "$FSP_PYTHON is not set (`cargo xtask test` and `cargo xtask env` set it, \
                   unless LIBTORCH is given)";
        unavailable(why, true);
        return None;
    };
    let script =
        if modules.is_empty() { "pass".to_string() } else { format!("import {}", modules.join(", ")) };
    let why = match Command::new(&py).args(["-c", &script]).output() {
        Ok(out) if out.status.success() => return Some(py),
        Ok(out) => {
            let err = String::from_utf8_lossy(&out.stderr);
            let last = err.lines().rev().map(str::trim).find(|l| !l.is_empty());
            format!("$FSP_PYTHON cannot `{script}`: {}", last.map_or(out.status.to_string(), str::to_string))
        }
        Err(e) => format!("$FSP_PYTHON ({}) does not start: {e}", py.display()),
    };
    unavailable(&why, true);
    None
}

/// `true` when `probe` — the caller's own question "does this machine compute in bf16?", e.g.
/// `PrecisionChoice::Bf16.resolve(Device::Cpu)` — succeeded; otherwise reports the skip with its
/// error as the reason and returns `false`, on CI too.
pub fn require_bf16_hardware<T, E: Display>(probe: Result<T, E>) -> bool {
    match probe {
        Ok(_) => true,
        Err(e) => {
            unavailable(&format!("no bf16 hardware: {e}"), false);
            false
        }
    }
}

/// Report a skip of the running test (or of a part of it) for `why`: one line on standard error and
/// in `$FSP_SKIP_LOG`. Never fails; the `require_*` functions are the checked ways in.
pub fn skip(why: &str) {
    let line = format!("skipped: {}: {why}", test_name());
    eprintln!("{line}");
    if let Some(log) = std::env::var_os(SKIP_LOG_ENV) {
        let written = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log)
            .and_then(|mut f| f.write_all(format!("{line}\n").as_bytes()));
        if let Err(e) = written {
            eprintln!("could not record the skip in {}: {e}", Path::new(&log).display());
        }
    }
}

#[track_caller]
fn unavailable(why: &str, fatal_on_ci: bool) {
    if fatal_on_ci && on_ci() {
        panic!("CI=true but {why}");
    }
    skip(why);
}

/// `package/binary::test` of the running test: libtest runs each test on a thread named after it,
/// and cargo sets `CARGO_PKG_NAME` for the test process.
pub fn test_name() -> String {
    let exe = std::env::current_exe().ok();
    let stem = exe.as_ref().and_then(|p| p.file_stem()).map(|s| s.to_string_lossy().into_owned());
    // `formats-0123456789abcdef` → `formats`
    let binary = stem.map(|s| match s.rsplit_once('-') {
        Some((b, h)) if h.len() == 16 && h.bytes().all(|c| c.is_ascii_hexdigit()) => b.to_string(),
        _ => s,
    });
    let package = std::env::var("CARGO_PKG_NAME").ok();
    let prefix = match (package, binary) {
        // a library's unit tests: the binary is the package's crate name
        (Some(p), Some(b)) if p.replace('-', "_") == b => p,
        (Some(p), Some(b)) => format!("{p}/{b}"),
        (p, b) => p.or(b).unwrap_or_else(|| "test".into()),
    };
    match std::thread::current().name() {
        Some(t) if t != "main" => format!("{prefix}::{t}"),
        _ => prefix,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_running_test() {
        // `test-support::…` under cargo; the binary's own name when it is run directly
        assert!(test_name().ends_with("::tests::names_the_running_test"), "{}", test_name());
    }

    #[test]
    fn bf16_probe_passes_through() {
        assert!(require_bf16_hardware(Ok::<(), String>(())));
    }

    #[test]
    fn a_skip_is_appended_to_the_log() {
        // The log of this process only (the variable is read when a skip is reported).
        let dir = std::env::temp_dir().join(format!("test-support-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("skips.log");
        std::env::set_var(SKIP_LOG_ENV, &log);
        assert!(!require_bf16_hardware(Err::<(), _>("not here")));
        skip("the other part");
        std::env::remove_var(SKIP_LOG_ENV);
        let text = std::fs::read_to_string(&log).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let name = test_name();
        assert_eq!(
            text,
            format!("skipped: {name}: no bf16 hardware: not here\nskipped: {name}: the other part\n")
        );
    }
}
