//! detect, match: SuperPoint inference on image files.
//!
//! Keypoints are always reported in the pixels of the input image (`docs/conventions.md` §1), whatever `--size`
//! resized it to and however it was padded to a multiple of 8.

use crate::compute_args::ComputeArgs;
use crate::size::parse_wxh_8;
use anyhow::{bail, ensure, Context, Result};
use clap::Args;
use image::{DynamicImage, GrayImage, Rgb, RgbImage};
use keypoints::draw::ring;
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
    let stem = [".json", ".npz", ".png"].iter().find_map(|e| name.strip_suffix(e)).unwrap_or(&name);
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
    let viz = match &args.viz {
        None => None,
        Some(_) => {
            let mut canvas = DynamicImage::ImageLuma8(input.grey.clone()).to_rgb8();
            for p in &det.points {
                ring(&mut canvas, *p, 2.0, Rgb([0, 255, 0]));
            }
            let model = args.net.weights()?;
            let model = model
                .file_name()
                .map_or_else(|| model.display().to_string(), |n| n.to_string_lossy().into_owned());
            let caption = [
                (format!("{} — {model} ({})", args.image.display(), d.precision()), Rgb([230, 230, 230])),
                (
                    format!("green: {n} keypoints (NMS {}, top {})", args.net.nms, args.net.k),
                    Rgb([0, 255, 0]),
                ),
            ];
            Some(figures::with_caption(&canvas, &caption)?)
        }
    };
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
    /// Output prefix: writes OUT.json (summary and every match), OUT.npz (`keypoints_a` N×2,
    /// `keypoints_b` M×2, `matches` K×2 indices into them, `distances` K, `inliers` K as 0/1) and
    /// OUT.png (A and B side by side, inliers green, outliers red, with a legend).
    #[arg(long)]
    out: PathBuf,
    /// Keep only cross-checked matches (each the other's nearest neighbour); `--mutual false` keeps
    /// every point of A's nearest neighbour.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    mutual: bool,
    /// Lowe's ratio test: keep a match only when its descriptor distance is below R times the
    /// distance to the second-nearest point of B (e.g. 0.8). Default: no ratio test.
    #[arg(long, value_parser = crate::number::probability_f32)]
    ratio: Option<f32>,
    /// Geometric verification by RANSAC: none, homography (planar scenes, pure rotation) or
    /// fundamental (general scenes; on fisheye pixels only approximate — allow a larger --ransac-px).
    #[arg(long, default_value = "none", value_parser = |s: &str| s.parse::<metrics::verify::Verify>())]
    verify: metrics::verify::Verify,
    /// RANSAC inlier threshold in pixels (reprojection error for a homography, Sampson distance for
    /// a fundamental matrix).
    #[arg(long, default_value_t = 3.0, value_parser = crate::number::positive_f64)]
    ransac_px: f64,
    /// Draw at most this many match lines in OUT.png (evenly spread over the matches; all are
    /// written to OUT.json and OUT.npz).
    #[arg(long, default_value_t = 300)]
    max_lines: usize,
}

/// One match in `match`'s JSON: `[index in A, index in B, descriptor distance, inlier, [x_a, y_a], [x_b, y_b]]`.
type MatchRow = (usize, usize, f32, bool, [f32; 2], [f32; 2]);

#[derive(Serialize)]
struct MatchJson {
    images: [String; 2],
    weights: String,
    precision: Precision,
    sizes: [[u32; 2]; 2],
    keypoints: [usize; 2],
    mutual: bool,
    ratio: Option<f32>,
    verify: &'static str,
    ransac_px: f64,
    inliers: usize,
    matches: Vec<MatchRow>,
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
    let rule = metrics::matching::MatchRule { mutual: args.mutual, ratio: args.ratio };
    let matches = metrics::matching::match_descriptors(qa, qb, &rule)?;
    let inliers = metrics::verify::inlier_mask(&da.points, &db.points, &matches, args.verify, args.ransac_px);
    let n_in = inliers.iter().filter(|&&x| x).count();
    // everything is computed before the first file is written
    let name = args.net.weights()?.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let json = MatchJson {
        images: [a.display().to_string(), b.display().to_string()],
        weights: args.net.weights()?.display().to_string(),
        precision: d.precision(),
        sizes: [ia.grey.dimensions().into(), ib.grey.dimensions().into()],
        keypoints: [da.len(), db.len()],
        mutual: args.mutual,
        ratio: args.ratio,
        verify: args.verify.as_str(),
        ransac_px: args.ransac_px,
        inliers: n_in,
        matches: matches
            .iter()
            .zip(&inliers)
            .map(|(m, &ok)| (m.a, m.b, m.distance, ok, da.points[m.a], db.points[m.b]))
            .collect(),
    };
    let json = serde_json::to_vec(&json)?;
    let flat = |p: &[[f32; 2]]| NpyData::F32(p.iter().flatten().copied().collect());
    let arrays = vec![
        ("keypoints_a", NpyArray::new(vec![da.len(), 2], flat(&da.points))?),
        ("keypoints_b", NpyArray::new(vec![db.len(), 2], flat(&db.points))?),
        (
            "matches",
            NpyArray::new(
                vec![matches.len(), 2],
                NpyData::I64(matches.iter().flat_map(|m| [m.a as i64, m.b as i64]).collect()),
            )?,
        ),
        (
            "distances",
            NpyArray::new(vec![matches.len()], NpyData::F32(matches.iter().map(|m| m.distance).collect()))?,
        ),
        (
            "inliers",
            NpyArray::new(vec![matches.len()], NpyData::U8(inliers.iter().map(|&x| x as u8).collect()))?,
        ),
    ];
    let step = matches.len().div_ceil(args.max_lines.max(1)).max(1);
    let drawn: Vec<([f32; 2], [f32; 2], bool)> = matches
        .iter()
        .zip(&inliers)
        .step_by(step)
        .take(args.max_lines)
        .map(|(m, &ok)| (da.points[m.a], db.points[m.b], ok))
        .collect();
    let figure = keypoints::draw::match_figure(&ia.grey, &ib.grey, &drawn);
    let ratio_text = args.ratio.map(|r| format!(", ratio < {r}")).unwrap_or_default();
    let mutual_text = if args.mutual { "mutual" } else { "one-way" };
    let verify_text = match args.verify {
        metrics::verify::Verify::None => "no geometric check".to_string(),
        v => format!("{} RANSAC {} px", v.as_str(), args.ransac_px),
    };
    let share = if matches.is_empty() { 0.0 } else { 100.0 * n_in as f64 / matches.len() as f64 };
    let caption = vec![
        (
            format!(
                "{name}: {} / {} keypoints, {} {mutual_text} matches{ratio_text}",
                da.len(),
                db.len(),
                matches.len()
            ),
            Rgb([230, 230, 230]),
        ),
        (format!("green: {n_in} inliers ({share:.0} %), {verify_text}"), keypoints::draw::GREEN),
        (
            format!(
                "red: {} outliers; {} of {} matches drawn",
                matches.len() - n_in,
                drawn.len(),
                matches.len()
            ),
            keypoints::draw::RED,
        ),
    ];
    let figure = figures::with_caption(&figure, &caption)?;
    let (json_path, npz_path, png_path) =
        (with_ext(&args.out, "json"), with_ext(&args.out, "npz"), with_ext(&args.out, "png"));
    for p in [&json_path, &npz_path, &png_path] {
        atomic_file::check_destination(p)?;
    }
    keypoints::npz::write_npz(&npz_path, &arrays, true)?;
    atomic_file::write_bytes(&json_path, &json)
        .with_context(|| format!("writing {}", json_path.display()))?;
    write_png(&png_path, &figure)?;
    eprintln!(
        "{} / {} keypoints, {} matches, {n_in} inliers ({}) → {}.{{json,npz,png}}",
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
            let viz = image::open(dir.path().join("viz.png")).unwrap().to_rgb8();
            // the image, then a caption strip of two lines (image and model, keypoint count)
            assert_eq!(viz.dimensions(), (61, 43 + 2 * figures::caption_line_height() + 6));
            let caption_ink = (43..viz.height()).flat_map(|y| (0..61).map(move |x| (x, y)));
            assert!(
                caption_ink.filter(|&(x, y)| viz.get_pixel(x, y)[1] > 150).count() > 20,
                "the caption is written"
            );
        }
        let args = |image: Vec<PathBuf>, out: &str, verify: metrics::verify::Verify| MatchArgs {
            net: options(weights.clone(), None),
            image,
            out: dir.path().join(out),
            mutual: true,
            ratio: None,
            verify,
            ransac_px: 3.0,
            max_lines: 300,
        };
        // an image matched with itself: every keypoint with itself, all inliers of the identity
        match_images(args(
            vec![img_path.clone(), img_path.clone()],
            "m.png",
            metrics::verify::Verify::Homography,
        ))
        .unwrap();
        let fig = image::open(dir.path().join("m.png")).unwrap();
        assert_eq!(fig.width(), 122);
        assert!(fig.height() > 43, "the legend strip is below the pair");
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("m.json")).unwrap()).unwrap();
        let matches = json["matches"].as_array().unwrap();
        assert!(!matches.is_empty());
        assert_eq!(json["inliers"].as_u64().unwrap() as usize, matches.len());
        assert!(matches.iter().all(|m| m[0] == m[1] && m[3] == true));
        let arrays = keypoints::npz::read_npz(&dir.path().join("m.npz")).unwrap();
        let names: Vec<&str> = arrays.iter().map(|(n, _)| n.as_str()).collect();
        for n in ["keypoints_a", "keypoints_b", "matches", "distances", "inliers"] {
            assert!(names.contains(&n), "{n} missing from m.npz: {names:?}");
        }
        let bad = args(vec![img_path], "x.png", metrics::verify::Verify::None);
        assert!(match_images(bad).unwrap_err().to_string().contains("exactly two"));
    }
}
