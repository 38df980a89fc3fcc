//! Where the project's cache lives and which Python it asks for packaged data — the same answers for
//! the `fsp` binary run directly and for `cargo xtask`, which sets both variables.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// The cache directory: `$FSP_CACHE_DIR`, else `~/.cache/fisheye-superpoint` (`$XDG_CACHE_HOME`
/// when set), else `.fsp-cache`.
pub fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("FSP_CACHE_DIR") {
        return PathBuf::from(d);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache")));
    match base {
        Some(b) => b.join("fisheye-superpoint"),
        None => PathBuf::from(".fsp-cache"),
    }
}

/// The Python to ask for packaged data (scikit-image's photographs): `$FSP_PYTHON`, else the venv
/// `cargo xtask` keeps in the cache (`<cache>/torch-<version>/bin/python`, the newest when several),
/// else none.
pub fn python() -> Option<OsString> {
    if let Some(p) = std::env::var_os("FSP_PYTHON") {
        return Some(p);
    }
    let mut venvs: Vec<PathBuf> = std::fs::read_dir(cache_dir())
        .ok()?
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("torch-"))
        .map(|e| e.path().join("bin").join("python"))
        .filter(|p| p.is_file())
        .collect();
    venvs.sort();
    venvs.pop().map(PathBuf::into_os_string)
}
