//! Atomic output: a file is written to a temporary sibling (`.<name>.tmp-<pid>-<n>`), flushed, synced
//! and renamed over the destination, so readers never see a half-written file and a failure leaves
//! the old file (or nothing) in place. Whole folders the same way ([`replace_dir`]: built as a
//! temporary sibling, swapped in when complete), and PNG images ([`write_png`], the one PNG encoder).
//!
//! ```
//! # fn main() -> anyhow::Result<()> {
//! let path = std::env::temp_dir().join(format!("atomic-file-example-{}.txt", std::process::id()));
//! atomic_file::write_bytes(&path, b"complete or absent")?;
//! assert_eq!(std::fs::read(&path)?, b"complete or absent");
//! # std::fs::remove_file(&path)?;
//! # Ok(()) }
//! ```

use anyhow::{Context, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

mod folder;
mod png;

pub use folder::{replace_dir, replace_dir_unless};
pub use png::{png_bytes, write_png};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// The sibling `.<name>.<tag>-<pid>-<n>` of `dest`: unique within the process (`n` counts), and
/// naming the process, so [`remove_stale_temps`] can tell a dead writer's leftovers.
fn sibling(dest: &Path, tag: &str) -> PathBuf {
    let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    dest.with_file_name(format!(".{name}.{tag}-{}-{n}", std::process::id()))
}

fn temp_path(dest: &Path) -> PathBuf {
    sibling(dest, "tmp")
}

/// Write `dest` atomically with a writer callback. On any error the temporary file is removed and
/// `dest` is untouched.
pub fn write_with<F>(dest: &Path, f: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    check_destination(dest)?;
    if let Some(dir) = dest.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_folder(dir)?;
    }
    let tmp = temp_path(dest);
    let result = (|| -> Result<()> {
        let file = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut w = BufWriter::new(file);
        f(&mut w)?;
        w.flush().with_context(|| format!("writing {}", dest.display()))?;
        let file = w
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("writing {}", dest.display()))?;
        file.sync_all().with_context(|| format!("syncing {}", dest.display()))?;
        std::fs::rename(&tmp, dest).with_context(|| format!("renaming into {}", dest.display()))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Check, before anything is written, that `dest` can be written: not a folder, and its folder
/// either exists as a folder or can be created (no file in the way). Commands that write several
/// outputs check them all first, so a bad one fails the command before the others are written.
pub fn check_destination(dest: &Path) -> Result<()> {
    anyhow::ensure!(!dest.is_dir(), "cannot write {}: it is a folder", dest.display());
    // `x/`, `x/.`, `..`, `/`: a path whose last part can only name a folder
    let text = dest.as_os_str().to_string_lossy();
    let last = text.rsplit(std::path::MAIN_SEPARATOR).next().unwrap_or_default();
    anyhow::ensure!(
        !matches!(last, "" | "." | ".."),
        "cannot write {}: the path names a folder, not a file",
        dest.display()
    );
    let mut dir = dest.parent();
    while let Some(d) = dir.filter(|d| !d.as_os_str().is_empty()) {
        if d.exists() {
            anyhow::ensure!(
                d.is_dir(),
                "cannot write {}: {} is a file, not a folder",
                dest.display(),
                d.display()
            );
            return Ok(());
        }
        dir = d.parent();
    }
    Ok(())
}

/// Create the folder `dir` and its missing parents. Errors name the folder and, when a file stands
/// where a folder is needed, that file ("x is a file, not a folder") rather than the bare system
/// error.
pub fn create_folder(dir: &Path) -> Result<()> {
    let mut p = Some(dir);
    while let Some(d) = p.filter(|d| !d.as_os_str().is_empty()) {
        if let Ok(meta) = std::fs::metadata(d) {
            anyhow::ensure!(
                meta.is_dir(),
                "cannot create the folder {}: {} is a file, not a folder",
                dir.display(),
                d.display()
            );
            break;
        }
        p = d.parent();
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating the folder {}", dir.display()))
}

/// Remove the temporary files that killed writers left in `dir` (`.<name>.tmp-<pid>-<n>` of a process
/// that no longer runs; a live process's are kept, so concurrent writers are safe). Returns how many
/// were removed. Where running processes cannot be told (no `/proc`), nothing is removed.
pub fn remove_stale_temps(dir: &Path) -> Result<usize> {
    if !Path::new("/proc/self").exists() {
        return Ok(0);
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(0) };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = stale_pid(&name) else { continue };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            std::fs::remove_file(e.path())
                .with_context(|| format!("removing stale {}", e.path().display()))?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// The writer's pid in a temporary name `.<name>.tmp-<pid>-<n>`.
fn stale_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let (_, tail) = rest.rsplit_once(".tmp-")?;
    let (pid, n) = tail.split_once('-')?;
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// Write `bytes` to `dest` atomically.
pub fn write_bytes(dest: &Path, bytes: &[u8]) -> Result<()> {
    write_with(dest, |w| w.write_all(bytes).map_err(Into::into))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_temporaries_of_dead_writers_are_removed_live_ones_kept() {
        let d = tempfile::tempdir().unwrap();
        // a pid far above any the kernel hands out, and our own
        let dead = d.path().join(".train_256x256.lut.tmp-4294967290-0");
        let live = d.path().join(format!(".a.txt.tmp-{}-3", std::process::id()));
        let other = d.path().join("keep.tmp-1-2");
        for p in [&dead, &live, &other] {
            std::fs::write(p, b"x").unwrap();
        }
        let n = remove_stale_temps(d.path()).unwrap();
        if Path::new("/proc/self").exists() {
            assert_eq!(n, 1);
            assert!(!dead.exists());
        }
        assert!(live.exists() && other.exists());
        assert_eq!(stale_pid(".x.lut.tmp-12-7"), Some(12));
        assert_eq!(stale_pid("x.lut"), None);
        assert_eq!(remove_stale_temps(&d.path().join("missing")).unwrap(), 0);
    }

    #[test]
    fn destinations_are_checked_before_writing() {
        let d = tempfile::tempdir().unwrap();
        assert!(check_destination(&d.path().join("new/sub/a.json")).is_ok());
        std::fs::create_dir(d.path().join("x.json")).unwrap();
        let e = format!("{:#}", check_destination(&d.path().join("x.json")).unwrap_err());
        assert!(e.contains("is a folder"), "{e}");
        std::fs::write(d.path().join("f"), b"").unwrap();
        let e = format!("{:#}", check_destination(&d.path().join("f/a.json")).unwrap_err());
        assert!(e.contains("is a file"), "{e}");
        // a path that can only be a folder is refused by the writer itself, naming it
        for p in [d.path().join("new/"), d.path().join("."), d.path().join("sub/..")] {
            let e = format!("{:#}", write_bytes(&p, b"x").unwrap_err());
            assert!(e.contains(&p.display().to_string()) && e.contains("folder"), "{e}");
        }
        let e = format!("{:#}", write_bytes(&d.path().join("f/a.json"), b"x").unwrap_err());
        assert!(e.contains("f is a file, not a folder"), "{e}");
    }

    #[test]
    fn folders_are_created_and_a_file_in_the_way_is_named() {
        let d = tempfile::tempdir().unwrap();
        create_folder(&d.path().join("a/b/c")).unwrap();
        assert!(d.path().join("a/b/c").is_dir());
        create_folder(&d.path().join("a/b")).unwrap();
        std::fs::write(d.path().join("file"), b"").unwrap();
        for p in [d.path().join("file"), d.path().join("file/sub/deeper")] {
            let e = format!("{:#}", create_folder(&p).unwrap_err());
            assert!(e.contains("file is a file, not a folder") && !e.contains("os error"), "{e}");
        }
    }

    #[test]
    fn writes_and_replaces() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("sub").join("a.txt");
        write_bytes(&p, b"one").unwrap();
        write_bytes(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(p.parent().unwrap()).unwrap().count(), 1, "no temp file left");
    }

    #[test]
    fn failure_leaves_old_file_and_no_temp() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.txt");
        write_bytes(&p, b"old").unwrap();
        let r = write_with(&p, |w| {
            w.write_all(b"partial")?;
            anyhow::bail!("boom")
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }
}
