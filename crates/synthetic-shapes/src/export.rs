//! Writing a dataset to disk: `images/NNNNNN.png` (8-bit grey), `points/NNNNNN.npz` (array
//! `keypoints`, N×2 float32 `[x, y]` pixels, `docs/conventions.md` §1), `preview.png` (the first images with their
//! points drawn) and `dataset.json` (seed, configuration, per-image type and point count). Every
//! file is written atomically.

use crate::preview::preview_grid;
use crate::{generate_range, GeneratorConfig, Sample, ShapeKind};
use anyhow::Result;
use keypoints::npz::{write_npz, NpyArray, NpyData};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Images generated (and written) per parallel chunk, bounding memory.
const CHUNK: u64 = 256;

/// What [`write_dataset`] wrote.
#[derive(Clone, Debug, Serialize)]
pub struct DatasetIndex {
    pub seed: u64,
    pub count: u64,
    pub config: GeneratorConfig,
    pub images: Vec<ImageEntry>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ImageEntry {
    pub name: String,
    pub kind: ShapeKind,
    pub keypoints: usize,
}

/// The `.npz` of one image's keypoints.
pub fn write_keypoints(path: &Path, points: &[[f32; 2]]) -> Result<()> {
    let arr = NpyArray::new(vec![points.len(), 2], NpyData::F32(points.iter().flatten().copied().collect()))?;
    write_npz(path, &[("keypoints", arr)], true)
}

fn write_one(dir: &Path, name: &str, s: &Sample) -> Result<()> {
    let png = dir.join("images").join(format!("{name}.png"));
    atomic_file::write_png(&png, &s.to_gray8())?;
    write_keypoints(&dir.join("points").join(format!("{name}.npz")), &s.keypoints)
}

/// Generate images `0..count` of `(cfg, seed)` and write them under `dir`, with a preview of the first
/// `preview` images (8 per row).
pub fn write_dataset(
    cfg: &GeneratorConfig,
    seed: u64,
    count: u64,
    dir: &Path,
    preview: usize,
) -> Result<DatasetIndex> {
    cfg.validate()?;
    let mut images = Vec::with_capacity(count as usize);
    let mut first: Vec<Sample> = Vec::new();
    let mut start = 0;
    while start < count {
        let end = (start + CHUNK).min(count);
        let samples = generate_range(cfg, seed, start..end)?;
        samples
            .par_iter()
            .enumerate()
            .try_for_each(|(k, s)| write_one(dir, &format!("{:06}", start + k as u64), s))?;
        for (k, s) in samples.iter().enumerate() {
            images.push(ImageEntry {
                name: format!("{:06}", start + k as u64),
                kind: s.kind,
                keypoints: s.keypoints.len(),
            });
        }
        let need = preview.saturating_sub(first.len());
        first.extend(samples.into_iter().take(need));
        start = end;
    }
    if !first.is_empty() {
        let grid = preview_grid(&first, 8);
        let path = dir.join("preview.png");
        atomic_file::write_png(&path, &grid)?;
    }
    let index = DatasetIndex { seed, count, config: cfg.clone(), images };
    let json = serde_json::to_vec_pretty(&index)?;
    atomic_file::write_bytes(&dir.join("dataset.json"), &json)?;
    Ok(index)
}
