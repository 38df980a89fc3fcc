//! detect, match: SuperPoint inference on image files.
//!
//! Keypoints are always reported in the pixels of the input image (`docs/conventions.md` §1), whatever `--size`
//! resized it to and however it was padded to a multiple of 8.

use crate::compute_args::ComputeArgs;
use crate::size::parse_wxh_8;
use anyhow::{bail, ensure, Context, Result};
use clap::Args;
use image::{DynamicImage, GrayImage, Rgb, RgbImage};
use keypoints::draw::{hue, line, ring, side_by_side, Snap};
use keypoints::npz::{NpyArray, NpyData};
use keypoints::{Descriptors, Detections};
use serde::Serialize;
use std::path::{Path, PathBuf};
use superpoint_net::detector::DenseResult;
use superpoint_net::{InferenceNet, LayoutChoice, Precision, SizeMode, SuperPointDetector};

/// Options shared by `detect` and `match`.
#[derive(Args, Clone, Debug)]
pub struct NetOptions {
    /// Weights file: safetensors with PyTorch state_dict names (MagicLeap or rpautrat layout).
    /// Default: the shipped FisheyeSuperPoint (`data/fisheye-superpoint/`).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Resize every image to W×H pixels (area averaging) before detection, e.g. 640x480.
    /// Keypoints are still reported in input-image pixels.
    #[arg(long, value_parser = parse_wxh_8)]
    size: Option<[u32; 2]>,
    /// Box NMS side in pixels (`docs/conventions.md` §5); with --maxpool-nms the window radius is nms/2.
    #[arg(long, default_value_t = 4)]
    nms: u32,
    /// Keep at most this many keypoints, best first (`--k` is accepted too).
    #[arg(long = "top-k", visible_alias = "k", default_value_t = 1000)]
    k: usize,
    /// Weight layout: auto (from the tensor names), magicleap or rpautrat.
    #[arg(long, default_value = "auto")]
    layout: LayoutChoice,
    #[command(flatten)]
    compute: ComputeArgs,
    /// Discard probabilities below this before NMS.
    #[arg(long, default_value_t = 0.001, value_parser = crate::number::probability_f32)]
    threshold: f32,
    /// Drop keypoints closer than this many pixels to the (network input) image border.
    #[arg(long, default_value_t = 4)]
    border: u32,
    /// Use the fast max-pool NMS instead of box NMS.
    #[arg(long)]
    maxpool_nms: bool,
    /// Crop sizes that are not multiples of 8 instead of zero-padding them.
    #[arg(long)]
    crop: bool,
}

impl NetOptions {
    /// `--weights`, else the shipped FisheyeSuperPoint.
    fn weights(&self) -> Result<PathBuf> {
        match &self.weights {
            Some(w) => Ok(w.clone()),
            None => pipeline::shipped::ShippedModel::FisheyeSuperPoint.require(),
        }
    }
}

fn build_detector(o: &NetOptions) -> Result<SuperPointDetector> {
    let net = InferenceNet::load_for(&o.weights()?, o.layout, o.compute.choice().resolve()?)?;
    let mut d = SuperPointDetector::new("superpoint", net);
    d.decode.threshold = o.threshold;
    d.decode.border = o.border;
    d.decode.maxpool_nms = o.maxpool_nms;
    d.size_mode = if o.crop { SizeMode::Crop } else { SizeMode::Pad };
    Ok(d)
}

/// An input image: its 8-bit grey version, and the one the network sees (resized by `--size`).
struct Input {
    grey: GrayImage,
    net_input: GrayImage,
}

fn load_image(path: &Path, size: Option<[u32; 2]>) -> Result<Input> {
    let img: DynamicImage = datasets::image_file::open(path)?;
    let grey_f = warp_lut::preprocess::grey_f32(&img);
    let grey = warp_lut::preprocess::round_to_u8(&grey_f);
    let net_input = match size {
        Some(s) if s != [grey.width(), grey.height()] => {
            let r = warp_lut::preprocess::resize_area(&grey_f, s)
                .with_context(|| format!("resizing {} to {}x{}", path.display(), s[0], s[1]))?;
            warp_lut::preprocess::round_to_u8(&r)
        }
        _ => grey.clone(),
    };
    Ok(Input { grey, net_input })
}

/// Detections in input-image pixels: `docs/conventions.md` §1 resize `x = (x' + 0.5)·(W/W') − 0.5` per axis.
fn detect_one(d: &SuperPointDetector, input: &Input, o: &NetOptions) -> Result<(Detections, DenseResult)> {
    let dense = d.dense(&input.net_input)?;
    let mut det = d.decode(&dense, o.nms, o.k)?;
    let sx = input.grey.width() as f32 / input.net_input.width() as f32;
    let sy = input.grey.height() as f32 / input.net_input.height() as f32;
    for p in &mut det.points {
        *p = [(p[0] + 0.5) * sx - 0.5, (p[1] + 0.5) * sy - 0.5];
    }
    Ok((det, dense))
}

#[derive(Args)]
pub struct DetectArgs {
    #[command(flatten)]
    net: NetOptions,
    /// Input image.
    #[arg(long)]
    image: PathBuf,
    /// Output prefix: writes OUT.json and OUT.npz (`keypoints` N×2 x,y, `scores` N, `descriptors` N×256).
    #[arg(long)]
    out: PathBuf,
    /// Also store the dense maps in OUT.npz: `prob` H×W (after softmax and depth-to-space, before NMS,
    /// at the network input size) and `desc` 256×H/8×W/8 (of the padded / cropped input).
    #[arg(long)]
    dense: bool,
    /// Draw the keypoints on the image into this PNG.
    #[arg(long)]
    viz: Option<PathBuf>,
}

#[derive(Serialize)]
struct DetectJson<'a> {
    image: String,
    weights: String,
    /// The precision the network computed in (`docs/precision.md`).
    precision: Precision,
    /// `[width, height]` of the input image, the frame of `keypoints`.
    size: [u32; 2],
    /// `[width, height]` the network saw (after `--size`).
    net_size: [u32; 2],
    nms: u32,
    k: usize,
    keypoints: &'a [[f32; 2]],
    scores: &'a [f32],
    descriptors: Vec<&'a [f32]>,
}

fn with_ext(prefix: &Path, ext: &str) -> PathBuf {
    let name = prefix.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = name.strip_suffix(".json").or_else(|| name.strip_suffix(".npz")).unwrap_or(&name);
    prefix.with_file_name(format!("{stem}.{ext}"))
}

fn float_desc(det: &Detections) -> (usize, &[f32]) {
    match &det.descriptors {
        Some(Descriptors::Float { dim, data }) => (*dim, data.as_slice()),
        _ => (0, &[]),
    }
}

pub fn detect(args: DetectArgs) -> Result<()> {
    let input = load_image(&args.image, args.net.size)?;
    let d = build_detector(&args.net)?;
    let (det, dense) = detect_one(&d, &input, &args.net)?;
    let (dim, desc) = float_desc(&det);
    let n = det.len();
    // everything is computed before the first file is written
    let json = DetectJson {
        image: args.image.display().to_string(),
        weights: args.net.weights()?.display().to_string(),
        precision: d.precision(),
        size: [input.grey.width(), input.grey.height()],
        net_size: [input.net_input.width(), input.net_input.height()],
        nms: args.net.nms,
        k: args.net.k,
        keypoints: &det.points,
        scores: &det.scores,
        descriptors: if dim > 0 { desc.chunks(dim).collect() } else { vec![] },
    };
    let json = serde_json::to_vec(&json)?;
    let mut arrays = Vec::new();
    if args.dense {
        arrays.push((
            "prob",
            NpyArray::new(vec![dense.height, dense.width], NpyData::F32(dense.prob.clone()))?,
        ));
        if let Some(t) = &dense.desc {
            let shape: Vec<usize> = t.size().iter().map(|&s| s as usize).collect();
            arrays.push(("desc", NpyArray::new(shape, NpyData::F32(Vec::try_from(t.view([-1]))?))?));
        }
    }
    let viz = args.viz.as_ref().map(|_| {
        let mut canvas = DynamicImage::ImageLuma8(input.grey.clone()).to_rgb8();
        for p in &det.points {
            ring(&mut canvas, *p, 2.0, Rgb([0, 255, 0]));
        }
        canvas
    });
    let npz_path = with_ext(&args.out, "npz");
    let json_path = with_ext(&args.out, "json");
    for p in [Some(&npz_path), Some(&json_path), args.viz.as_ref()].into_iter().flatten() {
        atomic_file::check_destination(p)?;
    }
    det.write_npz_with(&npz_path, arrays)?;
    atomic_file::write_bytes(&json_path, &json)
        .with_context(|| format!("writing {}", json_path.display()))?;
    if let (Some(path), Some(img)) = (&args.viz, viz) {
        write_png(path, &img)?;
    }
    eprintln!("{n} keypoints ({}) → {} and {}", d.precision(), json_path.display(), npz_path.display());
    Ok(())
}

#[derive(Args)]
pub struct MatchArgs {
    #[command(flatten)]
    net: NetOptions,
    /// The two images, A then B (give --image twice).
    #[arg(long, required = true)]
    image: Vec<PathBuf>,
    /// Output PNG: A and B side by side, mutual-nearest-neighbour matches as lines.
    #[arg(long)]
    out: PathBuf,
}

pub fn match_images(args: MatchArgs) -> Result<()> {
    let [a, b] = args.image.as_slice() else {
        bail!("match needs exactly two --image arguments, got {}", args.image.len())
    };
    let d = build_detector(&args.net)?;
    ensure!(
        keypoints::Detector::has_descriptors(&d),
        "{} has no descriptor head (MagicPoint): cannot match",
        args.net.weights()?.display()
    );
    let (ia, ib) = (load_image(a, args.net.size)?, load_image(b, args.net.size)?);
    let (da, _) = detect_one(&d, &ia, &args.net)?;
    let (db, _) = detect_one(&d, &ib, &args.net)?;
    let (Some(qa), Some(qb)) = (&da.descriptors, &db.descriptors) else { bail!("no descriptors") };
    let matches = metrics::matching::mutual_matches(qa, qb)?;
    let wa = ia.grey.width();
    let mut canvas = side_by_side(&ia.grey, &ib.grey);
    for (i, m) in matches.iter().enumerate() {
        let c = hue(i as f32 * 0.618_034);
        let (pa, pb) = (da.points[m.a], db.points[m.b]);
        let pb = [pb[0] + wa as f32, pb[1]];
        line(&mut canvas, pa, pb, c, Snap::Centre);
        ring(&mut canvas, pa, 2.0, c);
        ring(&mut canvas, pb, 2.0, c);
    }
    write_png(&args.out, &canvas)?;
    eprintln!(
        "{} / {} keypoints, {} mutual matches ({}) → {}",
        da.len(),
        db.len(),
        matches.len(),
        d.precision(),
        args.out.display()
    );
    Ok(())
}

fn write_png(path: &Path, img: &RgbImage) -> Result<()> {
    atomic_file::write_with(path, |w| {
        img.write_to(w, image::ImageFormat::Png).with_context(|| format!("encoding {}", path.display()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_names() {
        assert_eq!(with_ext(Path::new("d/out"), "npz"), PathBuf::from("d/out.npz"));
        assert_eq!(with_ext(Path::new("d/out.json"), "npz"), PathBuf::from("d/out.npz"));
    }

    fn options(weights: PathBuf, size: Option<[u32; 2]>) -> NetOptions {
        NetOptions {
            weights: Some(weights),
            size,
            nms: 4,
            k: 30,
            layout: LayoutChoice::Auto,
            compute: ComputeArgs { device: superpoint_net::DeviceChoice::Cpu, precision: None },
            threshold: 0.0,
            border: 4,
            maxpool_nms: false,
            crop: false,
        }
    }

    #[test]
    fn detect_and_match_end_to_end() {
        let dir = tempfile::tempdir().unwrap();
        let weights = dir.path().join("w.safetensors");
        superpoint_net::tch::manual_seed(5);
        let net = superpoint_net::SuperPointNet::new(
            superpoint_net::Arch::superpoint(superpoint_net::Layout::Rpautrat),
            superpoint_net::tch::Device::Cpu,
        );
        net.save(&weights).unwrap();
        let img = GrayImage::from_fn(61, 43, |x, y| image::Luma([((x * 7 + y * 13 + x * y) % 256) as u8]));
        let img_path = dir.path().join("a.png");
        img.save(&img_path).unwrap();
        let out = dir.path().join("res");
        for size in [None, Some([40, 32])] {
            let args = DetectArgs {
                net: options(weights.clone(), size),
                image: img_path.clone(),
                out: out.clone(),
                dense: true,
                viz: Some(dir.path().join("viz.png")),
            };
            detect(args).unwrap();
            let arrays = keypoints::npz::read_npz(&dir.path().join("res.npz")).unwrap();
            let get = |n: &str| &arrays.iter().find(|(k, _)| k == n).unwrap().1;
            let n = get("scores").shape[0];
            assert!(n > 0 && n <= 30);
            assert_eq!(get("keypoints").shape, vec![n, 2]);
            assert_eq!(get("descriptors").shape, vec![n, 256]);
            let [w, h] = size.unwrap_or([61, 43]);
            assert_eq!(get("prob").shape, vec![h as usize, w as usize]);
            assert_eq!(get("desc").shape, vec![256, h.div_ceil(8) as usize, w.div_ceil(8) as usize]);
            let json: serde_json::Value =
                serde_json::from_slice(&std::fs::read(dir.path().join("res.json")).unwrap()).unwrap();
            assert_eq!(json["keypoints"].as_array().unwrap().len(), n);
            assert_eq!(json["size"], serde_json::json!([61, 43]));
            // keypoints are in input pixels even when the network saw 40×32
            for p in json["keypoints"].as_array().unwrap() {
                let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
                assert!((-0.5..60.5).contains(&x) && (-0.5..42.5).contains(&y));
            }
            assert_eq!(image::open(dir.path().join("viz.png")).unwrap().width(), 61);
        }
        let m = MatchArgs {
            net: options(weights.clone(), None),
            image: vec![img_path.clone(), img_path.clone()],
            out: dir.path().join("m.png"),
        };
        match_images(m).unwrap();
        assert_eq!(image::open(dir.path().join("m.png")).unwrap().width(), 122);
        let bad =
            MatchArgs { net: options(weights, None), image: vec![img_path], out: dir.path().join("x.png") };
        assert!(match_images(bad).unwrap_err().to_string().contains("exactly two"));
    }
}
