//! All-or-nothing output folders, by the files' scheme: a folder is built as a temporary sibling
//! (`.<name>.tmp-<pid>-<n>`) and renamed into place, so a failure halfway leaves the old folder (or
//! nothing), never a partial one.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The sibling `.<name>.<tag>-<pid>-<n>` of the folder `dest` (its temporary build, `tmp`, or the
/// old folder moved aside, `old`).
fn sibling(dest: &Path, tag: &str) -> Result<PathBuf> {
    dest.file_name().with_context(|| format!("{}: not a folder name", dest.display()))?;
    Ok(crate::sibling(dest, tag))
}

/// Whether `dest` may be replaced: absent, an empty folder, or a folder holding `signature` (a file
/// every build of this kind writes, e.g. `pairs.json`), so that an unrelated folder is never replaced.
fn check_replaceable(dest: &Path, signature: &str) -> Result<()> {
    if !dest.exists() {
        return Ok(());
    }
    if !dest.is_dir() {
        bail!("{} exists and is not a folder", dest.display());
    }
    let empty =
        std::fs::read_dir(dest).with_context(|| format!("reading {}", dest.display()))?.next().is_none();
    if !empty && !dest.join(signature).is_file() {
        bail!("{} exists, is not empty and holds no {signature}: refusing to replace it", dest.display());
    }
    Ok(())
}

/// Fill a fresh temporary folder with `fill`, check that it wrote `signature`, and swap it in for
/// `dest` (see [`check_replaceable`]). On any error the temporary folder is removed and `dest` is
/// left as it was.
pub fn replace_dir(dest: &Path, signature: &str, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    replace_dir_unless(dest, signature, fill, |_| false)
}

/// [`replace_dir`], except that when `keep(dest)` holds once the new folder is complete (e.g. another
/// process has meanwhile built the same thing there), the new folder is discarded and `dest` kept.
pub fn replace_dir_unless(
    dest: &Path,
    signature: &str,
    fill: impl FnOnce(&Path) -> Result<()>,
    keep: impl Fn(&Path) -> bool,
) -> Result<()> {
    check_replaceable(dest, signature)?;
    if let Some(parent) = dest.parent().filter(|p| !p.as_os_str().is_empty()) {
        crate::create_folder(parent)?;
    }
    let tmp = sibling(dest, "tmp")?;
    std::fs::create_dir(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let result = (|| -> Result<()> {
        fill(&tmp)?;
        if !tmp.join(signature).is_file() {
            bail!("internal error: the build of {} wrote no {signature}", dest.display());
        }
        if keep(dest) {
            let _ = std::fs::remove_dir_all(&tmp);
            return Ok(());
        }
        if dest.exists() {
            let old = sibling(dest, "old")?;
            std::fs::rename(dest, &old).with_context(|| format!("moving {} aside", dest.display()))?;
            if let Err(e) = std::fs::rename(&tmp, dest) {
                let _ = std::fs::rename(&old, dest);
                return Err(e).with_context(|| format!("renaming into {}", dest.display()));
            }
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&tmp, dest).with_context(|| format!("renaming into {}", dest.display()))?;
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_previous_build_and_refuses_foreign_folders() {
        let d = tempfile::tempdir().unwrap();
        let dest = d.path().join("out");
        replace_dir(&dest, "index", |t| Ok(std::fs::write(t.join("index"), "1")?)).unwrap();
        replace_dir(&dest, "index", |t| Ok(std::fs::write(t.join("index"), "2")?)).unwrap();
        assert_eq!(std::fs::read_to_string(dest.join("index")).unwrap(), "2");
        // A failing build leaves the previous one and no temporary folder.
        let r = replace_dir(&dest, "index", |t| {
            std::fs::write(t.join("index"), "3")?;
            bail!("boom")
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(dest.join("index")).unwrap(), "2");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
        // A folder with other content is never replaced.
        let foreign = d.path().join("mine");
        std::fs::create_dir(&foreign).unwrap();
        std::fs::write(foreign.join("thesis.tex"), "x").unwrap();
        let e = replace_dir(&foreign, "index", |t| Ok(std::fs::write(t.join("index"), "1")?)).unwrap_err();
        assert!(e.to_string().contains("refusing"), "{e}");
        assert!(foreign.join("thesis.tex").is_file());
        // `keep` wins: the finished new folder is dropped.
        replace_dir_unless(
            &dest,
            "index",
            |t| Ok(std::fs::write(t.join("index"), "4")?),
            |d| d.join("index").is_file(),
        )
        .unwrap();
        assert_eq!(std::fs::read_to_string(dest.join("index")).unwrap(), "2");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 2);
    }
}
