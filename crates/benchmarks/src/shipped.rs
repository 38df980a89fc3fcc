//! The networks this project trained and ships in `data/`: where each one is and the name reports
//! give it. `FSP_DATA_DIR` points at another copy of the `data/` folder (an installed binary);
//! otherwise the folder of the source tree the binary was built from is used. The one resolver of
//! the shipped weights: `detect`'s and `match`'s default, and the method names `fisheye-superpoint`,
//! `superpoint` and `magicpoint` of both benchmarks' `--methods`.

use anyhow::{ensure, Result};
use std::path::PathBuf;

/// Environment variable naming the folder that holds the shipped models (the repository's `data/`).
pub const DATA_DIR_ENV: &str = "FSP_DATA_DIR";

/// One shipped network.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShippedModel {
    /// MagicPoint on synthetic shapes (detector only): the labeller of round 1.
    MagicPoint,
    /// FisheyeSuperPoint: both rounds with fisheye adaptation (the default of `detect` and `match`).
    FisheyeSuperPoint,
    /// The SuperPoint baseline: the same schedule with homographic adaptation.
    SuperPointHomographic,
}

impl ShippedModel {
    pub const ALL: [ShippedModel; 3] =
        [ShippedModel::MagicPoint, ShippedModel::FisheyeSuperPoint, ShippedModel::SuperPointHomographic];

    /// Folder under `data/` and the stem of its weights file.
    pub fn folder(self) -> &'static str {
        match self {
            ShippedModel::MagicPoint => "magicpoint",
            ShippedModel::FisheyeSuperPoint => "fisheye-superpoint",
            ShippedModel::SuperPointHomographic => "superpoint-homographic",
        }
    }

    /// The method name reports give it, and that `--methods` takes for it.
    pub fn method_name(self) -> &'static str {
        match self {
            ShippedModel::MagicPoint => "magicpoint",
            ShippedModel::FisheyeSuperPoint => "fisheye-superpoint",
            ShippedModel::SuperPointHomographic => "superpoint",
        }
    }

    /// The shipped network a method name means (`fisheye-superpoint`, `superpoint`, `magicpoint`).
    pub fn from_method_name(name: &str) -> Option<ShippedModel> {
        Self::ALL.into_iter().find(|m| m.method_name() == name)
    }

    /// What it is, in a few words, for reports.
    pub fn title(self) -> &'static str {
        match self {
            ShippedModel::MagicPoint => "the shipped MagicPoint (synthetic shapes, detector only)",
            ShippedModel::FisheyeSuperPoint => "the shipped FisheyeSuperPoint (fisheye adaptation)",
            ShippedModel::SuperPointHomographic => "the shipped SuperPoint (homographic adaptation)",
        }
    }

    /// The folder holding the shipped models: `$FSP_DATA_DIR`, else the source tree's `data/`.
    pub fn data_dir() -> PathBuf {
        match std::env::var_os(DATA_DIR_ENV) {
            Some(d) if !d.is_empty() => PathBuf::from(d),
            _ => PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data")),
        }
    }

    /// Where its weights are expected (they may be missing), canonical when they exist.
    pub fn path(self) -> PathBuf {
        crate::report::canonical_path(
            &Self::data_dir().join(self.folder()).join(format!("{}.safetensors", self.folder())),
        )
    }

    /// Its weights, or one error naming the expected file and how to get one.
    pub fn require(self) -> Result<PathBuf> {
        let p = self.path();
        ensure!(
            p.is_file(),
            "the shipped {} weights are not at {} (set {DATA_DIR_ENV} to the project's data folder, \
             pass --weights, or train them: cargo xtask train --preset cpu)",
            self.method_name(),
            crate::report::shown_path(&p)
        );
        Ok(p)
    }

    /// Its weights when present.
    pub fn available(self) -> Option<PathBuf> {
        let p = self.path();
        p.is_file().then_some(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_magicpoint_is_found_and_missing_models_name_their_file() {
        let mp = ShippedModel::MagicPoint.require().unwrap();
        assert!(mp.ends_with("data/magicpoint/magicpoint.safetensors"), "{}", mp.display());
        assert!(!mp.components().any(|c| c == std::path::Component::ParentDir), "{}", mp.display());
        for m in ShippedModel::ALL {
            assert_eq!(ShippedModel::from_method_name(m.method_name()), Some(m));
            let data = crate::report::canonical_path(&ShippedModel::data_dir());
            assert!(m.path().starts_with(data));
            assert_eq!(m.available().is_some(), m.require().is_ok());
            if let Err(e) = m.require() {
                let e = e.to_string();
                assert!(e.contains(&m.path().display().to_string()) && e.contains("--weights"), "{e}");
            }
        }
    }
}
