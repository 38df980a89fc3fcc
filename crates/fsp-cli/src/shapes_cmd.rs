//! `fsp shapes`: write a synthetic-shapes dataset (PNGs, one npz of keypoints per image, a preview
//! grid and an index) — flags → `pipeline::data::ShapesJob`.

use crate::stdout::outln;
use anyhow::Result;
use clap::Args;
use pipeline::data::{write_shapes, ShapesJob};
use std::path::PathBuf;

#[derive(Args)]
pub struct ShapesArgs {
    /// Number of images.
    #[arg(long, default_value_t = 100)]
    pub count: u64,
    /// Image size WxH, width first like every size flag [default: 160x120, or the config's].
    #[arg(long, value_parser = crate::size::parse_wxh_8)]
    pub size: Option<[u32; 2]>,
    /// Seed: image i of a seed is always the same image, whatever --count.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory (images/NNNNNN.png, points/NNNNNN.npz, preview.png, dataset.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Comma-separated shape types (default: all): lines, polygon, multiple_polygons, ellipses,
    /// star, checkerboard, stripes, cube, gaussian_noise.
    #[arg(long, value_delimiter = ',')]
    pub types: Option<Vec<String>>,
    /// Enable photometric and homographic augmentation with the reference parameters.
    #[arg(long)]
    pub augment: bool,
    /// Generator configuration (JSON, fields of the generator config; missing fields take their
    /// defaults). --size, --types and --augment override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Number of images in the preview grid.
    #[arg(long, default_value_t = 32)]
    pub preview: usize,
    /// No summary lines; errors still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

pub fn shapes(args: ShapesArgs) -> Result<()> {
    let job = ShapesJob {
        count: args.count,
        size: args.size,
        seed: args.seed,
        out: args.out,
        types: args.types,
        augment: args.augment,
        config: args.config,
        preview: args.preview,
    };
    let written = write_shapes(&job)?;
    if !args.quiet {
        let [w, h] = written.size;
        outln!(
            "wrote {} images ({w}×{h}, {} keypoints) to {}",
            written.count,
            written.keypoints,
            job.out.display()
        )?;
    }
    Ok(())
}
