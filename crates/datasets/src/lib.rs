//! Benchmark datasets (`docs/conventions.md` §3, §6, §8): loaders for HPatches and Oxford RobotCar (and any folder of
//! fisheye images), the generation and export of fisheye test pairs, and the embedded sample data sets
//! that stand in for both when no dataset is given.
//!
//! Conventions: pixel coordinates are `[x, y]` (`docs/conventions.md` §1: pixel centres at integers); image sizes are
//! `[width, height]` in pixels everywhere in this crate's API (so HPatches' "240×320 (H×W)" is
//! `[320, 240]`). Homographies are 3×3 matrices acting on homogeneous pixel coordinates `[x, y, 1]`.

pub mod bayer;
pub mod env;
pub mod fisheye_set;
pub mod hpatches;
pub mod image_file;
pub mod mask_source;
pub mod pairs;
pub mod robotcar;
pub mod samples;

use serde::{Deserialize, Serialize};

/// The two halves of both benchmarks: photometric changes only (identity geometry), or geometric ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Subset {
    Illumination,
    Viewpoint,
}

impl Subset {
    /// `"illumination"` or `"viewpoint"`, as in reports and `pairs.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            Subset::Illumination => "illumination",
            Subset::Viewpoint => "viewpoint",
        }
    }
}
