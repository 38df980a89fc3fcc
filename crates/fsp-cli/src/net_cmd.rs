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
use keypoints::{Descriptors, Detections, KeypointMask};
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
    /// Keypoint mask: an image of the input frames' size whose 0 pixels (ego-vehicle, vignette, the
    /// black frame around the image circle) never yield keypoints; the top-k are chosen among the
    /// allowed points.
    #[arg(long)]
    mask: Option<PathBuf>,
    /// Images per network forward pass when several are given (consecutive images of one size
    /// share a pass; 1 turns batching off).
    #[arg(long, default_value_t = 8, value_parser = crate::number::count)]
    batch: usize,
    /// No progress bar and no summary line; errors still go to standard error.
    #[arg(long)]
    quiet: bool,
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

/// Detections in input-image pixels from the network's output on `input`: `docs/conventions.md` §1
/// resize `x = (x' + 0.5)·(W/W') − 0.5` per axis.
fn decode_one(
    d: &SuperPointDetector,
    input: &Input,
    dense: DenseResult,
    o: &NetOptions,
    mask: Option<&(PathBuf, KeypointMask)>,
) -> Result<(Detections, DenseResult)> {
    let mut det = d.decode(&dense, o.nms, if mask.is_some() { usize::MAX } else { o.k })?;
    let sx = input.grey.width() as f32 / input.net_input.width() as f32;
    let sy = input.grey.height() as f32 / input.net_input.height() as f32;
    for p in &mut det.points {
        *p = [(p[0] + 0.5) * sx - 0.5, (p[1] + 0.5) * sy - 0.5];
    }
    if let Some((path, m)) = mask {
        let size = [input.grey.width(), input.grey.height()];
        ensure!(
            m.size() == size,
            "keypoint mask {} is {}×{}, the image is {}×{}",
            path.display(),
            m.size()[0],
            m.size()[1],
            size[0],
            size[1]
        );
        det = m.keep(&det, o.k);
    }
    Ok((det, dense))
}

/// `--mask`, read once.
fn load_mask(o: &NetOptions) -> Result<Option<(PathBuf, KeypointMask)>> {
    let Some(path) = &o.mask else { return Ok(None) };
    let img = datasets::image_file::open(path)
        .with_context(|| format!("reading the keypoint mask {}", path.display()))?;
    Ok(Some((path.clone(), KeypointMask::new(img.to_luma8()))))
}

/// One image of a run: where it came from, its pixels, and what the network found.
struct Detected {
    path: PathBuf,
    input: Input,
    det: Detections,
    dense: DenseResult,
}

/// The images named on the command line: files as given, folders expanded to their images (in
/// `datasets::robotcar::list_images` order).
fn expand_images(args: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for a in args {
        if a.is_dir() {
            let found = datasets::robotcar::list_images(a)?;
            ensure!(!found.is_empty(), "{}: no png or jpg images in this folder", a.display());
            out.extend(found);
        } else {
            out.push(a.clone());
        }
    }
    Ok(out)
}

/// Outputs named by stem need distinct stems: the first two images that share one are refused.
fn ensure_distinct_stems(paths: &[PathBuf]) -> Result<()> {
    let mut seen = std::collections::HashMap::new();
    for p in paths {
        if let Some(other) = seen.insert(stem(p), p) {
            bail!(
                "{} and {} share the name {:?}: their outputs would collide",
                other.display(),
                p.display(),
                stem(p)
            );
        }
    }
    Ok(())
}

fn stem(p: &Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

/// A progress bar over `n` images on standard error (hidden with `--quiet` or for one image).
fn image_bar(n: usize, quiet: bool, what: &str) -> indicatif::ProgressBar {
    if quiet || n < 2 {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed}/{eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// Detect on every image in `paths`, `o.batch` at a time (consecutive images whose network input
/// has one size share a forward pass), and hand each result to `each` in order.
fn detect_all(
    d: &SuperPointDetector,
    paths: &[PathBuf],
    o: &NetOptions,
    bar: &indicatif::ProgressBar,
    mut each: impl FnMut(Detected) -> Result<()>,
) -> Result<()> {
    let mask = load_mask(o)?;
    for chunk in paths.chunks(o.batch.max(1)) {
        let inputs: Vec<(PathBuf, Input)> =
            chunk.iter().map(|p| Ok((p.clone(), load_image(p, o.size)?))).collect::<Result<_>>()?;
        let mut dense = Vec::with_capacity(inputs.len());
        for group in inputs.chunk_by(|x, y| x.1.net_input.dimensions() == y.1.net_input.dimensions()) {
            let images: Vec<&GrayImage> = group.iter().map(|(_, i)| &i.net_input).collect();
            dense.extend(
                d.dense_batch(&images).with_context(|| format!("detecting on {}", group[0].0.display()))?,
            );
        }
        for ((path, input), dense) in inputs.into_iter().zip(dense) {
            let (det, dense) = decode_one(d, &input, dense, o, mask.as_ref())?;
            each(Detected { path, input, det, dense })?;
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    Ok(())
}

#[derive(Args)]
pub struct DetectArgs {
    #[command(flatten)]
    net: NetOptions,
    /// Input image, or a folder of images (all its png/jpg files); give --image several times for
    /// several images. Several images are detected `--batch` at a time with a progress bar.
    #[arg(long, required = true)]
    image: Vec<PathBuf>,
    /// Output: for one image file a prefix — writes OUT.json and OUT.npz (`keypoints` N×2 x,y,
    /// `scores` N, `descriptors` N×256); for several images (or a folder) a folder — writes
    /// OUT/STEM.json and OUT/STEM.npz for each image STEM.EXT.
    #[arg(long)]
    out: PathBuf,
    /// Also store the dense maps in OUT.npz: `prob` H×W (after softmax and depth-to-space, before NMS,
    /// at the network input size) and `desc` 256×H/8×W/8 (of the padded / cropped input).
    #[arg(long)]
    dense: bool,
    /// Draw the keypoints on the image, with a caption (image, model, count): into this PNG for
    /// one image, into this folder as STEM.png for several.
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
    let paths = expand_images(&args.image)?;
    let single = args.image.len() == 1 && !args.image[0].is_dir();
    let d = build_detector(&args.net)?;
    let weights = args.net.weights()?;
    // every destination is checked before the first image is read
    if !single {
        ensure_distinct_stems(&paths)?;
    }
    let outputs: Vec<DetectOutputs> = if single {
        vec![DetectOutputs {
            json: with_ext(&args.out, "json"),
            npz: with_ext(&args.out, "npz"),
            viz: args.viz.clone(),
        }]
    } else {
        for dir in std::iter::once(&args.out).chain(args.viz.as_ref()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating output folder {}", dir.display()))?;
        }
        paths
            .iter()
            .map(|p| DetectOutputs {
                json: args.out.join(format!("{}.json", stem(p))),
                npz: args.out.join(format!("{}.npz", stem(p))),
                viz: args.viz.as_ref().map(|v| v.join(format!("{}.png", stem(p)))),
            })
            .collect()
    };
    for o in &outputs {
        for p in [Some(&o.npz), Some(&o.json), o.viz.as_ref()].into_iter().flatten() {
            atomic_file::check_destination(p)?;
        }
    }
    let bar = image_bar(paths.len(), args.net.quiet, "detect");
    let (mut index, mut total) = (0, 0);
    detect_all(&d, &paths, &args.net, &bar, |found| {
        total += found.det.len();
        write_detection(&d, &args, &weights, &found, &outputs[index])?;
        index += 1;
        Ok(())
    })?;
    if !args.net.quiet {
        if single {
            let o = &outputs[0];
            eprintln!("{total} keypoints ({}) → {} and {}", d.precision(), o.json.display(), o.npz.display());
        } else {
            eprintln!(
                "{total} keypoints in {} images ({}) → {}",
                paths.len(),
                d.precision(),
                args.out.display()
            );
        }
    }
    Ok(())
}

/// Where one image's detections go.
struct DetectOutputs {
    json: PathBuf,
    npz: PathBuf,
    viz: Option<PathBuf>,
}

/// Write one image's JSON, npz and (with `--viz`) figure; everything is computed before the first
/// file is written.
fn write_detection(
    d: &SuperPointDetector,
    args: &DetectArgs,
    weights: &Path,
    found: &Detected,
    out: &DetectOutputs,
) -> Result<()> {
    let (det, dense, input) = (&found.det, &found.dense, &found.input);
    let (dim, desc) = float_desc(det);
    let n = det.len();
    let json = DetectJson {
        image: found.path.display().to_string(),
        weights: weights.display().to_string(),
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
    let viz = match &out.viz {
        None => None,
        Some(_) => {
            let mut canvas = DynamicImage::ImageLuma8(input.grey.clone()).to_rgb8();
            for p in &det.points {
                ring(&mut canvas, *p, 2.0, Rgb([0, 255, 0]));
            }
            let model = weights
                .file_name()
                .map_or_else(|| weights.display().to_string(), |n| n.to_string_lossy().into_owned());
            let caption = [
                (format!("{} — {model} ({})", found.path.display(), d.precision()), Rgb([230, 230, 230])),
                (
                    format!("green: {n} keypoints (NMS {}, top {})", args.net.nms, args.net.k),
                    Rgb([0, 255, 0]),
                ),
            ];
            Some(figures::with_caption(&canvas, &caption)?)
        }
    };
    det.write_npz_with(&out.npz, arrays)?;
    atomic_file::write_bytes(&out.json, &json).with_context(|| format!("writing {}", out.json.display()))?;
    if let (Some(path), Some(img)) = (&out.viz, viz) {
        write_png(path, &img)?;
    }
    Ok(())
}

#[derive(Args)]
pub struct MatchArgs {
    #[command(flatten)]
    net: NetOptions,
    /// The two images, A then B (give --image twice); or a sequence — a folder of frames, or more
    /// than two images — whose consecutive frames are matched (1–2, 2–3, …), `--batch` frames per
    /// forward pass, each frame detected once.
    #[arg(long, required = true)]
    image: Vec<PathBuf>,
    /// Output prefix for two images: writes OUT.json (summary and every match), OUT.npz
    /// (`keypoints_a` N×2, `keypoints_b` M×2, `matches` K×2 indices into them, `distances` K,
    /// `inliers` K as 0/1) and OUT.png (A and B side by side, inliers green, outliers red, with a
    /// legend). For a sequence a folder: OUT/A--B.{json,npz,png} per consecutive pair A, B (by
    /// stem) and OUT/sequence.csv (one line per pair: keypoints, matches, inliers).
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
    let paths = expand_images(&args.image)?;
    ensure!(
        paths.len() >= 2,
        "match needs two images (give --image twice) or a sequence (a folder of frames); got {} image",
        paths.len()
    );
    let sequence = paths.len() > 2 || args.image.iter().any(|p| p.is_dir());
    let d = build_detector(&args.net)?;
    let weights = args.net.weights()?;
    ensure!(
        keypoints::Detector::has_descriptors(&d),
        "{} has no descriptor head (MagicPoint): cannot match",
        weights.display()
    );
    let prefixes: Vec<PathBuf> = if sequence {
        ensure_distinct_stems(&paths)?;
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("creating output folder {}", args.out.display()))?;
        paths.windows(2).map(|w| args.out.join(format!("{}--{}", stem(&w[0]), stem(&w[1])))).collect()
    } else {
        vec![args.out.clone()]
    };
    let csv_path = args.out.join("sequence.csv");
    for prefix in &prefixes {
        for ext in ["json", "npz", "png"] {
            atomic_file::check_destination(&with_ext(prefix, ext))?;
        }
    }
    if sequence {
        atomic_file::check_destination(&csv_path)?;
    }
    let bar = image_bar(paths.len(), args.net.quiet, "match");
    let (mut prev, mut rows): (Option<Detected>, Vec<PairSummary>) = (None, Vec::new());
    detect_all(&d, &paths, &args.net, &bar, |cur| {
        if let Some(p) = prev.take() {
            rows.push(match_pair(&d, &args, &weights, &p, &cur, &prefixes[rows.len()])?);
        }
        prev = Some(cur);
        Ok(())
    })?;
    if sequence {
        let mut csv = String::from("image_a,image_b,keypoints_a,keypoints_b,matches,inliers,output\n");
        for (r, prefix) in rows.iter().zip(&prefixes) {
            csv.push_str(&format!(
                "{},{},{},{},{},{},{}\n",
                r.images[0].display(),
                r.images[1].display(),
                r.keypoints[0],
                r.keypoints[1],
                r.matches,
                r.inliers,
                prefix.display()
            ));
        }
        atomic_file::write_bytes(&csv_path, csv.as_bytes())?;
    }
    if !args.net.quiet {
        match rows.as_slice() {
            [r] => eprintln!(
                "{} / {} keypoints, {} matches, {} inliers ({}) → {}.{{json,npz,png}}",
                r.keypoints[0],
                r.keypoints[1],
                r.matches,
                r.inliers,
                d.precision(),
                args.out.display()
            ),
            _ => eprintln!(
                "{} frames, {} pairs, {} matches, {} inliers ({}) → {}",
                paths.len(),
                rows.len(),
                rows.iter().map(|r| r.matches).sum::<usize>(),
                rows.iter().map(|r| r.inliers).sum::<usize>(),
                d.precision(),
                args.out.display()
            ),
        }
    }
    Ok(())
}

/// What one matched pair amounted to.
struct PairSummary {
    images: [PathBuf; 2],
    keypoints: [usize; 2],
    matches: usize,
    inliers: usize,
}

/// Match `a` to `b` under `args`' rule and verification and write PREFIX.{json,npz,png}; every
/// output is computed before the first is written.
fn match_pair(
    d: &SuperPointDetector,
    args: &MatchArgs,
    weights: &Path,
    a: &Detected,
    b: &Detected,
    prefix: &Path,
) -> Result<PairSummary> {
    let (ia, ib, da, db) = (&a.input, &b.input, &a.det, &b.det);
    let (Some(qa), Some(qb)) = (&da.descriptors, &db.descriptors) else { bail!("no descriptors") };
    let rule = metrics::matching::MatchRule { mutual: args.mutual, ratio: args.ratio };
    let matches = metrics::matching::match_descriptors(qa, qb, &rule)?;
    let inliers = metrics::verify::inlier_mask(&da.points, &db.points, &matches, args.verify, args.ransac_px);
    let n_in = inliers.iter().filter(|&&x| x).count();
    // everything is computed before the first file is written
    let name = stem(weights);
    let json = MatchJson {
        images: [a.path.display().to_string(), b.path.display().to_string()],
        weights: weights.display().to_string(),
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
        (with_ext(prefix, "json"), with_ext(prefix, "npz"), with_ext(prefix, "png"));
    keypoints::npz::write_npz(&npz_path, &arrays, true)?;
    atomic_file::write_bytes(&json_path, &json)
        .with_context(|| format!("writing {}", json_path.display()))?;
    write_png(&png_path, &figure)?;
    Ok(PairSummary {
        images: [a.path.clone(), b.path.clone()],
        keypoints: [da.len(), db.len()],
        matches: matches.len(),
        inliers: n_in,
    })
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
            mask: None,
            batch: 2,
            quiet: true,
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
                image: vec![img_path.clone()],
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
        // a mask over the right half: every keypoint in the left half, still the top k of those
        let mask_path = dir.path().join("mask.png");
        GrayImage::from_fn(61, 43, |x, _| image::Luma([if x < 30 { 255 } else { 0 }]))
            .save(&mask_path)
            .unwrap();
        let masked = |mask: &Path, out: &str| DetectArgs {
            net: NetOptions { mask: Some(mask.to_path_buf()), ..options(weights.clone(), None) },
            image: vec![img_path.clone()],
            out: dir.path().join(out),
            dense: false,
            viz: None,
        };
        detect(masked(&mask_path, "masked")).unwrap();
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("masked.json")).unwrap()).unwrap();
        let pts = json["keypoints"].as_array().unwrap();
        assert_eq!(pts.len(), 30, "the mask leaves more than k candidates: k are kept");
        assert!(pts.iter().all(|p| p[0].as_f64().unwrap().round() < 30.0), "{pts:?}");
        let small = dir.path().join("small.png");
        GrayImage::new(20, 20).save(&small).unwrap();
        let e = format!("{:#}", detect(masked(&small, "bad")).unwrap_err());
        assert!(e.contains("small.png") && e.contains("20×20") && e.contains("61×43"), "{e}");
        assert!(!dir.path().join("bad.json").exists());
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
        let bad = args(vec![img_path.clone()], "x.png", metrics::verify::Verify::None);
        let e = match_images(bad).unwrap_err().to_string();
        assert!(e.contains("two images") && e.contains("got 1"), "{e}");

        // a folder of frames: detected in batches (two sizes: the batch splits), one output per
        // image; matched as a sequence of consecutive pairs with a summary table
        let frames = dir.path().join("frames");
        std::fs::create_dir(&frames).unwrap();
        for (k, (w, h)) in [(61, 43), (61, 43), (48, 40)].into_iter().enumerate() {
            let f = GrayImage::from_fn(w, h, |x, y| {
                image::Luma([((x * (7 + k as u32) + y * 13 + x * y) % 256) as u8])
            });
            f.save(frames.join(format!("{k}.png"))).unwrap();
        }
        let many = dir.path().join("many");
        let viz = dir.path().join("many-viz");
        let args_many = DetectArgs {
            net: options(weights.clone(), None),
            image: vec![frames.clone()],
            out: many.clone(),
            dense: false,
            viz: Some(viz.clone()),
        };
        detect(args_many).unwrap();
        for k in 0..3 {
            let alone = dir.path().join(format!("alone{k}"));
            let one = DetectArgs {
                net: options(weights.clone(), None),
                image: vec![frames.join(format!("{k}.png"))],
                out: alone.clone(),
                dense: false,
                viz: None,
            };
            detect(one).unwrap();
            let read =
                |p: PathBuf| serde_json::from_slice::<serde_json::Value>(&std::fs::read(p).unwrap()).unwrap();
            let (batched, single) = (read(many.join(format!("{k}.json"))), read(with_ext(&alone, "json")));
            // batched convolutions may differ from single ones in the last bits: near-ties can
            // swap places, the keypoints found are the same
            let points = |v: &serde_json::Value| -> std::collections::BTreeSet<String> {
                v["keypoints"].as_array().unwrap().iter().map(|p| p.to_string()).collect()
            };
            let (pb, ps) = (points(&batched), points(&single));
            assert!(
                pb.intersection(&ps).count() + 2 >= ps.len().max(pb.len()),
                "frame {k}: batched {pb:?} alone {ps:?}"
            );
            assert!(viz.join(format!("{k}.png")).is_file());
        }
        let seq = dir.path().join("seq");
        match_images(args(vec![frames.clone()], "seq", metrics::verify::Verify::None)).unwrap();
        for pair in ["0--1", "1--2"] {
            for ext in ["json", "npz", "png"] {
                assert!(seq.join(format!("{pair}.{ext}")).is_file(), "{pair}.{ext}");
            }
        }
        let csv = std::fs::read_to_string(seq.join("sequence.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        assert!(
            csv.lines().nth(1).unwrap().contains("0.png") && csv.lines().nth(1).unwrap().contains("1.png")
        );

        // two images of one name would write one output: refused before anything is written
        let other = dir.path().join("other");
        std::fs::create_dir(&other).unwrap();
        std::fs::copy(frames.join("0.png"), other.join("0.png")).unwrap();
        let clash = dir.path().join("clash");
        let e = format!(
            "{:#}",
            match_images(args(vec![frames.clone(), other.clone()], "clash", metrics::verify::Verify::None))
                .unwrap_err()
        );
        assert!(e.contains("share the name"), "{e}");
        assert!(!clash.exists());
    }
}
