//! `fsp shapes`: write a synthetic-shapes dataset (PNGs, one npz of keypoints per image, a preview
//! grid and an index).

use crate::stdout::outln;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use synthetic_shapes::export::write_dataset;
use synthetic_shapes::{GeneratorConfig, HomographicConfig, PhotometricConfig, ShapeKind};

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

fn parse_types(names: &[String]) -> Result<Vec<ShapeKind>> {
    names
        .iter()
        .map(|n| {
            ShapeKind::from_name(n.trim()).with_context(|| {
                let all: Vec<&str> = ShapeKind::ALL.iter().map(|k| k.name()).collect();
                format!("--types: unknown shape type '{n}' (known: {})", all.join(", "))
            })
        })
        .collect()
}

pub fn shapes(args: ShapesArgs) -> Result<()> {
    let mut cfg = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            serde_json::from_str::<GeneratorConfig>(&text)
                .with_context(|| format!("parsing {}", p.display()))?
        }
        None => GeneratorConfig::default(),
    };
    if let Some([w, h]) = args.size {
        (cfg.width, cfg.height) = (w as usize, h as usize);
    }
    if let Some(t) = &args.types {
        cfg.types = parse_types(t)?;
    }
    if args.augment {
        cfg.photometric = PhotometricConfig::default();
        cfg.homographic = HomographicConfig::default();
    }
    if args.count == 0 {
        bail!("--count must be at least 1");
    }
    let index = write_dataset(&cfg, args.seed, args.count, &args.out, args.preview)?;
    let points: usize = index.images.iter().map(|e| e.keypoints).sum();
    if !args.quiet {
        outln!(
            "wrote {} images ({}×{}, {} keypoints) to {}",
            index.count,
            cfg.width,
            cfg.height,
            points,
            args.out.display()
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn types_parse_and_reject_unknown_names() {
        let t = parse_types(&["cube".into(), " star".into()]).unwrap();
        assert_eq!(t, vec![ShapeKind::Cube, ShapeKind::Star]);
        let e = parse_types(&["cubes".into()]).unwrap_err().to_string();
        assert!(e.contains("cubes") && e.contains("checkerboard"));
    }
}
