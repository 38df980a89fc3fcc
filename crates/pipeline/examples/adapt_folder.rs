//! Homographic adaptation of a small folder of generated images with the project's MagicPoint:
//! `cargo run -p pipeline --example adapt_folder`. Prints the number of label keypoints per image.

use datasets::robotcar::ImageKind;
use keypoints::Detections;
use pipeline::adapt::{adapt_images, AdaptJob, Shard};
use pipeline::config::{AdaptStageConfig, AdaptationConfig, WarpMode};

fn main() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let mut images = Vec::new();
    for k in 0..2u32 {
        let img = image::GrayImage::from_fn(96, 80, |x, y| {
            image::Luma([(((x / 12 + y / 10 + k) % 2) * 180 + 30) as u8])
        });
        let path = dir.path().join(format!("{k}.png"));
        img.save(&path)?;
        images.push(path);
    }
    let job = AdaptJob {
        weights: concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/magicpoint/magicpoint.safetensors").into(),
        images,
        kind: ImageKind::Plain,
        camera: None,
        out: dir.path().join("labels"),
        mask: None,
        framing: Default::default(),
        mode: WarpMode::Homographic,
        size: 64,
        bank: None,
        luts: None,
        shard: Shard::ALL,
        params: AdaptStageConfig {
            params: AdaptationConfig { num: 4, ..Default::default() },
            ..Default::default()
        },
        device: superpoint_net::DeviceChoice::Cpu,
    };
    let timing = adapt_images(&job, &benchmarks::Quiet)?;
    for k in 0..2 {
        let labels = Detections::read_npz(&dir.path().join("labels").join(format!("{k}.npz")))?;
        println!("image {k}: {} label keypoints", labels.len());
    }
    println!("{:.2} s in all", timing.total_s);
    Ok(())
}
