//! Detection on image files (`fsp detect`): files and folders of images, detected `batch` at a time,
//! one JSON and one npz (and optionally a figure) per image. Shared with [`crate::matching`]: the
//! detector built from [`DetectorOptions`], the expansion of folders, the batched detection and the
//! output naming.
//!
//! Keypoints are always reported in the pixels of the input image (`docs/conventions.md` §1), whatever
//! [`DetectorOptions::size`] resized it to and however it was padded to a multiple of 8.

use anyhow::{ensure, Context, Result};
use benchmarks::Progress;
use datasets::mask_source::MaskSource;
use datasets::robotcar::ImageKind;
use image::{DynamicImage, GrayImage, Rgb};
use keypoints::draw::ring;
use keypoints::npz::{NpyArray, NpyData};
use keypoints::{Descriptors, Detections, KeypointMask};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use superpoint_net::detector::DenseResult;
use superpoint_net::{
    ComputeChoice, InferenceNet, LayoutChoice, MemoryBudget, Precision, SizeMode, SuperPointDetector,
};

/// The network and how its output is decoded: the options shared by [`detect_images`] and
/// [`crate::matching::match_images`].
#[derive(Clone, Debug)]
pub struct DetectorOptions {
    /// Weights file: safetensors with PyTorch state_dict names (MagicLeap or rpautrat layout).
    /// `None`: the shipped FisheyeSuperPoint (`data/fisheye-superpoint/`).
    pub weights: Option<PathBuf>,
    /// Resize every image to `[W, H]` pixels (area averaging) before detection; keypoints are still
    /// reported in input-image pixels. `None`: the network sees the input size.
    pub size: Option<[u32; 2]>,
    /// Box NMS side in pixels (`docs/conventions.md` §5); with `maxpool_nms` the window radius is nms/2.
    pub nms: u32,
    /// Keep at most this many keypoints, best first.
    pub k: usize,
    /// Weight layout: auto (from the tensor names), magicleap or rpautrat.
    pub layout: LayoutChoice,
    /// Device and numeric precision of the network (`docs/precision.md`).
    pub compute: ComputeChoice,
    /// Discard probabilities below this before NMS.
    pub threshold: f32,
    /// Drop keypoints closer than this many pixels to the (network input) image border.
    pub border: u32,
    /// Use the fast max-pool NMS instead of box NMS.
    pub maxpool_nms: bool,
    /// Refine each kept keypoint to a sub-pixel position on the probability map (a quadratic fit
    /// on the logarithm of its 3×3 neighbourhood, at most ±0.5 px per axis, before the keypoints are
    /// mapped back to the input image) and sample its descriptor there;
    /// `false`: keypoints on integer pixels of the network input (`benchmarks::DEFAULT_SUBPIXEL`
    /// is the commands' default).
    pub subpixel: bool,
    /// Crop sizes that are not multiples of 8 instead of zero-padding them.
    pub crop: bool,
    /// Keypoint mask: an image of the input frames' size whose 0 pixels (ego-vehicle, vignette, the
    /// black frame around the image circle) never yield keypoints; the top-k are chosen among the
    /// allowed points. `MaskSource::Auto`: the image circle of the first image.
    pub mask: Option<MaskSource>,
    /// Images read and detected together when several are given: in fp32 consecutive images of
    /// one size share a forward pass (1 turns batching off); in bf16 each image has its own pass,
    /// so that its keypoints never depend on its neighbours (docs/precision.md).
    pub batch: usize,
    /// Memory a batch may take (`superpoint_net::memory`): batches are cut to fit, and a frame
    /// that does not fit alone is detected in overlapping tiles with the same result.
    pub max_memory: MemoryBudget,
}

impl Default for DetectorOptions {
    /// `fsp detect`'s defaults: the shipped FisheyeSuperPoint at the input's size, box NMS 4 px,
    /// top 1000, threshold 0.001, a 4 px border, sub-pixel keypoints, padding, no mask, batches of 8,
    /// on the automatic device and precision.
    fn default() -> Self {
        DetectorOptions {
            weights: None,
            size: None,
            nms: 4,
            k: 1000,
            layout: LayoutChoice::Auto,
            compute: ComputeChoice::default(),
            threshold: 0.001,
            border: 4,
            maxpool_nms: false,
            subpixel: benchmarks::DEFAULT_SUBPIXEL,
            crop: false,
            mask: None,
            batch: 8,
            max_memory: MemoryBudget::Auto,
        }
    }
}

impl DetectorOptions {
    /// `weights`, else the shipped FisheyeSuperPoint.
    pub fn weights(&self) -> Result<PathBuf> {
        match &self.weights {
            Some(w) => Ok(w.clone()),
            None => crate::shipped::ShippedModel::FisheyeSuperPoint.require(),
        }
    }

    /// Values the decoding can use: k ≥ 1 (0 keeps nothing), an NMS side ≥ 1, a threshold in
    /// [0, 1) (no probability reaches 1), a batch ≥ 1. Errors name the value and the range.
    pub fn validate(&self) -> Result<()> {
        ensure!(self.k >= 1, "top-k 0 keeps no keypoint: expected at least 1");
        ensure!(self.nms >= 1, "an NMS side of 0 px: expected at least 1 px");
        ensure!(
            self.threshold.is_finite() && (0.0..1.0).contains(&self.threshold),
            "detection threshold {}: expected a probability in [0, 1)",
            self.threshold
        );
        ensure!(self.batch >= 1, "a batch of 0 images: expected at least 1");
        Ok(())
    }

    /// The network loaded on its device, with these decoding options ([`Self::validate`]d first).
    pub fn build_detector(&self) -> Result<SuperPointDetector> {
        self.validate()?;
        let net = InferenceNet::load_for(&self.weights()?, self.layout, self.compute.resolve()?)?;
        let mut d = SuperPointDetector::new("superpoint", net);
        d.decode.threshold = self.threshold;
        d.decode.border = self.border;
        d.decode.maxpool_nms = self.maxpool_nms;
        d.decode.subpixel = self.subpixel;
        d.size_mode = if self.crop { SizeMode::Crop } else { SizeMode::Pad };
        d.max_memory = self.max_memory;
        Ok(d)
    }
}

/// An input image: its 8-bit grey version, and the one the network sees (resized by `size`).
pub(crate) struct Input {
    pub(crate) grey: GrayImage,
    pub(crate) net_input: GrayImage,
    /// Seconds spent reading, decoding and resizing it.
    pub(crate) read_s: f64,
}

fn load_image(path: &Path, size: Option<[u32; 2]>) -> Result<Input> {
    let start = Instant::now();
    let img: DynamicImage = datasets::image_file::open(path)?;
    let mut input = input_of(&img, size, &path.display())?;
    input.read_s = start.elapsed().as_secs_f64();
    Ok(input)
}

/// The input made of a decoded image `img` (named `name` in errors): its grey version, and the
/// one the network sees.
pub(crate) fn input_of(
    img: &DynamicImage,
    size: Option<[u32; 2]>,
    name: &dyn std::fmt::Display,
) -> Result<Input> {
    let grey_f = warp_lut::preprocess::grey_f32(img);
    let grey = warp_lut::preprocess::round_to_u8(&grey_f);
    let net_input = match size {
        Some(s) if s != [grey.width(), grey.height()] => {
            let r = warp_lut::preprocess::resize_area(&grey_f, s)
                .with_context(|| format!("resizing {name} to {}x{}", s[0], s[1]))?;
            warp_lut::preprocess::round_to_u8(&r)
        }
        _ => grey.clone(),
    };
    Ok(Input { grey, net_input, read_s: 0.0 })
}

/// Where one image's time went, in seconds: reading and resizing it, the network (its share of
/// a batched pass, every tile of a tiled frame) and the decoding (NMS, sub-pixel refinement,
/// mask, top-k, descriptor sampling).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ImageTime {
    pub read_s: f64,
    pub network_s: f64,
    pub decode_s: f64,
    /// Tiles the frame was detected in to stay within the memory budget (1: whole).
    pub tiles: usize,
}

impl ImageTime {
    /// Network and decoding: the time `detect` spends on an image once it is in memory.
    pub fn detect_s(&self) -> f64 {
        self.network_s + self.decode_s
    }
}

/// Detections in input-image pixels from the network's output on `input`: `docs/conventions.md` §1
/// resize `x = (x' + 0.5)·(W/W') − 0.5` per axis. The top `k` are chosen among the points the mask
/// allows (its size is checked against every image before the run, [`check_sizes`]) that have
/// contrast in the input image (`keypoints::contrast`: a flat window — a black frame — keeps none).
///
/// Candidates come best first and each is judged alone, so the first `n` that pass are the same
/// however many candidates are drawn: a few times `k` are drawn, more only when too few of them pass,
/// and descriptors are sampled for the `k` kept only (decoding every candidate of a textured
/// 1600×1532 frame and sampling all their descriptors took a second).
pub(crate) fn decode_one(
    d: &SuperPointDetector,
    input: &Input,
    dense: DenseResult,
    o: &DetectorOptions,
    mask: Option<&(String, KeypointMask)>,
) -> Result<(Detections, DenseResult, ImageTime)> {
    let start = Instant::now();
    let sx = input.grey.width() as f32 / input.net_input.width() as f32;
    let sy = input.grey.height() as f32 / input.net_input.height() as f32;
    let to_input = |p: [f32; 2]| [(p[0] + 0.5) * sx - 0.5, (p[1] + 0.5) * sy - 0.5];
    let allowed = |p: [f32; 2]| {
        mask.is_none_or(|(_, m)| m.allows(p))
            && keypoints::contrast::has_contrast(&input.grey, p, keypoints::contrast::MIN_CONTRAST)
    };
    let mut drawn = o.k.saturating_mul(4).max(64);
    let (candidates, kept) = loop {
        let c = d.select(&dense, o.nms, drawn);
        let kept: Vec<usize> = (0..c.len()).filter(|&i| allowed(to_input(c.points[i]))).take(o.k).collect();
        if kept.len() >= o.k || c.len() < drawn {
            break (c, kept);
        }
        drawn = drawn.saturating_mul(4);
    };
    let mut det = d.with_descriptors(&dense, keypoints::gather_detections(&candidates, &kept))?;
    for p in &mut det.points {
        *p = to_input(*p);
    }
    let time = ImageTime {
        read_s: input.read_s,
        network_s: dense.seconds,
        decode_s: start.elapsed().as_secs_f64(),
        tiles: dense.tiles,
    };
    Ok((det, dense, time))
}

/// Before the first image is detected (sizes from the file headers, so a folder run with one
/// frame of another size fails naming it before it writes anything): every image has the size of
/// `mask`, and `o.border` leaves pixels of the image the network sees (`2·border < min(W, H)`).
/// Returns the size the network sees of each image.
fn check_sizes(
    paths: &[PathBuf],
    o: &DetectorOptions,
    mask: Option<&(String, KeypointMask)>,
) -> Result<Vec<[u32; 2]>> {
    let mut sizes = Vec::with_capacity(paths.len());
    for p in paths {
        let (w, h) = image::image_dimensions(p)
            .or_else(|_| datasets::image_file::open(p).map(|i| (i.width(), i.height())))
            .with_context(|| format!("reading the size of image {}", p.display()))?;
        check_size(&p.display(), [w, h], o, mask)?;
        sizes.push(o.size.unwrap_or([w, h]));
    }
    Ok(sizes)
}

/// [`check_sizes`] for one image `image` of `[w, h]` pixels.
pub(crate) fn check_size(
    image: &dyn std::fmt::Display,
    [w, h]: [u32; 2],
    o: &DetectorOptions,
    mask: Option<&(String, KeypointMask)>,
) -> Result<()> {
    if let Some((name, m)) = mask {
        ensure!(
            m.size() == [w, h],
            "keypoint mask {name} is {}×{}, image {image} is {w}×{h}: a mask is drawn on the frames' full size",
            m.size()[0],
            m.size()[1],
        );
    }
    let [nw, nh] = o.size.unwrap_or([w, h]);
    ensure!(
        2 * u64::from(o.border) < u64::from(nw.min(nh)),
        "a border of {} px leaves no pixel of {image} as the network sees it ({nw}×{nh}): expected a \
         border below {} px",
        o.border,
        nw.min(nh).div_ceil(2)
    );
    Ok(())
}

/// `mask`, read once (an automatic one from `first`, the first image, saying so through `progress`),
/// with its name for messages.
pub(crate) fn load_mask(
    o: &DetectorOptions,
    first: Option<&Path>,
    progress: &dyn Progress,
) -> Result<Option<(String, KeypointMask)>> {
    let Some(source) = &o.mask else { return Ok(None) };
    let mask = source.load(None, first, ImageKind::Plain, None)?;
    if let Some(note) = mask.note() {
        progress.note(&note);
    }
    Ok(Some((mask.name, KeypointMask::new(mask.image))))
}

/// One image of a run: where it came from, its pixels, and what the network found.
pub(crate) struct Detected {
    pub(crate) path: PathBuf,
    pub(crate) input: Input,
    pub(crate) det: Detections,
    pub(crate) dense: DenseResult,
    pub(crate) time: ImageTime,
}

/// The images named: files as given, folders expanded to their images (in
/// `datasets::robotcar::list_images` order).
pub fn expand_images(args: &[PathBuf]) -> Result<Vec<PathBuf>> {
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

/// An output prefix (one image's or one pair's `PREFIX.json`, `PREFIX.npz`, …) must name a file:
/// an existing folder, or a path ending in `/`, `.` or `..`, would put the outputs beside the
/// folder as `.json` or `o.json` — refused, naming it.
pub(crate) fn check_prefix(prefix: &Path) -> Result<()> {
    let text = prefix.as_os_str().to_string_lossy();
    let last = text.rsplit(std::path::MAIN_SEPARATOR).next().unwrap_or_default();
    ensure!(
        !prefix.is_dir() && !matches!(last, "" | "." | ".."),
        "the output {} names a folder, but for one image or one pair it is a file prefix (it writes \
         PREFIX.json, PREFIX.npz, …): give e.g. {}",
        prefix.display(),
        prefix.join("out").display()
    );
    Ok(())
}

/// Decode every image of `paths` (`datasets::image_file::open`) before the first output is
/// written, so a folder run with one unreadable image — a truncated file sorted last — fails
/// naming it and leaves nothing behind instead of the outputs of the images before it.
pub(crate) fn check_images(paths: &[PathBuf]) -> Result<()> {
    for p in paths {
        datasets::image_file::open(p)?;
    }
    Ok(())
}

/// Output folders a run made: removed with everything in them when the run fails (the guard is
/// dropped without [`NewFolders::keep`]), so a failed run never leaves an empty or partial folder
/// it created. Folders that existed before are left alone.
#[derive(Default)]
pub(crate) struct NewFolders {
    made: Vec<PathBuf>,
}

impl NewFolders {
    /// Create `dir` (and its missing parents), remembering the topmost folder this made.
    pub(crate) fn create(&mut self, dir: &Path) -> Result<()> {
        let mut top = None;
        let mut p = Some(dir);
        while let Some(d) = p {
            if d.as_os_str().is_empty() || d.exists() {
                break;
            }
            top = Some(d.to_path_buf());
            p = d.parent();
        }
        atomic_file::create_folder(dir)?;
        self.made.extend(top);
        Ok(())
    }

    /// The run succeeded: keep what it made.
    pub(crate) fn keep(mut self) {
        self.made.clear();
    }
}

impl Drop for NewFolders {
    fn drop(&mut self) {
        for d in self.made.iter().rev() {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

pub(crate) fn stem(p: &Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Consecutive images detected together: at most `o.batch`, of one network-input size, and as
/// many as the detector's memory budget holds (`sizes` from [`check_sizes`]). Index ranges.
fn batches(d: &SuperPointDetector, sizes: &[[u32; 2]], o: &DetectorOptions) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < sizes.len() {
        let [w, h] = sizes[start];
        let fit = d.images_within_budget(w as usize, h as usize, o.batch.max(1));
        let same = sizes[start..].iter().take(fit).take_while(|s| **s == sizes[start]).count();
        out.push(start..start + same);
        start += same;
    }
    out
}

/// Detect on every image in `paths`, in batches of at most `o.batch` consecutive images whose
/// network input has one size and which fit the memory budget together ([`batches`]), and hand
/// each result to `each` in order. Progress is one phase `label` of one step per image, reported
/// only for two images or more.
pub(crate) fn detect_all(
    d: &SuperPointDetector,
    paths: &[PathBuf],
    o: &DetectorOptions,
    progress: &dyn Progress,
    label: &str,
    mut each: impl FnMut(Detected) -> Result<()>,
) -> Result<()> {
    let mask = load_mask(o, paths.first().map(PathBuf::as_path), progress)?;
    let sizes = check_sizes(paths, o, mask.as_ref())?;
    let shown = paths.len() >= 2;
    if shown {
        progress.start(label, paths.len() as u64);
    }
    for range in batches(d, &sizes, o) {
        let chunk = &paths[range];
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
            let (det, dense, time) = decode_one(d, &input, dense, o, mask.as_ref())?;
            each(Detected { path, input, det, dense, time })?;
            if shown {
                progress.advance();
            }
        }
    }
    if shown {
        progress.finish();
    }
    Ok(())
}

/// One detection run (`fsp detect`).
#[derive(Clone, Debug)]
pub struct DetectJob {
    /// Input images: files, or folders of images (all their png/jpg files). Several images are
    /// detected `detector.batch` at a time.
    pub images: Vec<PathBuf>,
    /// The network and its decoding.
    pub detector: DetectorOptions,
    /// Output: for one image file a prefix — writes OUT.json and OUT.npz (`keypoints` N×2 x,y,
    /// `scores` N, `descriptors` N×256); for several images (or a folder) a folder — writes
    /// OUT/STEM.json and OUT/STEM.npz for each image STEM.EXT.
    pub out: PathBuf,
    /// Also store the dense maps in OUT.npz: `prob` H×W (after softmax and depth-to-space, before NMS,
    /// at the network input size) and `desc` 256×H/8×W/8 (of the padded / cropped input).
    pub dense: bool,
    /// Draw the keypoints on the image, with a caption (image, model, count): into this PNG for
    /// one image, into this folder as STEM.png for several.
    pub viz: Option<PathBuf>,
}

#[derive(Serialize)]
struct DetectJson<'a> {
    image: String,
    weights: String,
    /// The precision the network computed in (`docs/precision.md`).
    precision: Precision,
    /// `[width, height]` of the input image, the frame of `keypoints`.
    size: [u32; 2],
    /// `[width, height]` the network saw (after [`DetectorOptions::size`]).
    net_size: [u32; 2],
    nms: u32,
    k: usize,
    /// Whether `keypoints` were refined to sub-pixel positions ([`DetectorOptions::subpixel`]).
    subpixel: bool,
    /// Where this image's time went, in seconds.
    time: ImageTime,
    keypoints: &'a [[f32; 2]],
    scores: &'a [f32],
    descriptors: Vec<&'a [f32]>,
}

/// `prefix` with the extension `ext`, replacing a `.json`, `.npz` or `.png` it already ends with
/// (`d/out` and `d/out.json` both give `d/out.npz`).
pub fn with_ext(prefix: &Path, ext: &str) -> PathBuf {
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

/// Where one image's detections go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DetectOutputs {
    pub json: PathBuf,
    pub npz: PathBuf,
    pub viz: Option<PathBuf>,
}

/// What a detection run wrote.
#[derive(Clone, Debug)]
pub struct DetectSummary {
    /// One image file was given: its outputs are named by the `out` prefix (else `out` is a folder).
    pub single: bool,
    /// Each image's outputs, in image order.
    pub outputs: Vec<DetectOutputs>,
    /// Keypoints over all images.
    pub keypoints: usize,
    /// The precision the network computed in (`docs/precision.md`).
    pub precision: Precision,
    /// Each image's time, in image order.
    pub times: Vec<ImageTime>,
}

/// Detect on `job.images` and write each image's JSON, npz and (with `viz`) figure. Every
/// destination is checked, and every image of a folder run decoded, before the first output is
/// written; a failed folder run removes the output folders it made; `progress` gets one phase `detect` over
/// the images (none for a single image).
pub fn detect_images(job: &DetectJob, progress: &dyn Progress) -> Result<DetectSummary> {
    let paths = expand_images(&job.images)?;
    let single = job.images.len() == 1 && !job.images[0].is_dir();
    let d = job.detector.build_detector()?;
    let weights = job.detector.weights()?;
    // every destination and every image is checked before the first output is written
    let mut made = NewFolders::default();
    if !single {
        datasets::robotcar::ensure_distinct_stems(&paths)?;
        check_images(&paths)?;
    }
    let outputs: Vec<DetectOutputs> = if single {
        check_prefix(&job.out)?;
        vec![DetectOutputs {
            json: with_ext(&job.out, "json"),
            npz: with_ext(&job.out, "npz"),
            viz: job.viz.clone(),
        }]
    } else {
        for dir in std::iter::once(&job.out).chain(job.viz.as_ref()) {
            made.create(dir)?;
        }
        paths
            .iter()
            .map(|p| DetectOutputs {
                json: job.out.join(format!("{}.json", stem(p))),
                npz: job.out.join(format!("{}.npz", stem(p))),
                viz: job.viz.as_ref().map(|v| v.join(format!("{}.png", stem(p)))),
            })
            .collect()
    };
    for o in &outputs {
        for p in [Some(&o.npz), Some(&o.json), o.viz.as_ref()].into_iter().flatten() {
            atomic_file::check_destination(p)?;
        }
    }
    let (mut index, mut total, mut times) = (0, 0, Vec::with_capacity(paths.len()));
    detect_all(&d, &paths, &job.detector, progress, "detect", |found| {
        total += found.det.len();
        times.push(found.time);
        write_detection(&d, job, &weights, &found, &outputs[index])?;
        index += 1;
        Ok(())
    })?;
    made.keep();
    Ok(DetectSummary { single, outputs, keypoints: total, precision: d.precision(), times })
}

/// Write one image's JSON, npz and (with `viz`) figure; everything is computed before the first
/// file is written.
fn write_detection(
    d: &SuperPointDetector,
    job: &DetectJob,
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
        nms: job.detector.nms,
        k: job.detector.k,
        subpixel: job.detector.subpixel,
        time: found.time,
        keypoints: &det.points,
        scores: &det.scores,
        descriptors: if dim > 0 { desc.chunks(dim).collect() } else { vec![] },
    };
    let json = serde_json::to_vec(&json)?;
    let mut arrays = Vec::new();
    if job.dense {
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
                    format!("green: {n} keypoints (NMS {}, top {})", job.detector.nms, job.detector.k),
                    Rgb([0, 255, 0]),
                ),
            ];
            Some(figures::with_caption(&canvas, &caption)?)
        }
    };
    det.write_npz_with(&out.npz, arrays)?;
    atomic_file::write_bytes(&out.json, &json).with_context(|| format!("writing {}", out.json.display()))?;
    if let (Some(path), Some(img)) = (&out.viz, viz) {
        atomic_file::write_png(path, &img)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_run_removes_the_folders_it_made_and_keeps_the_others() {
        let d = tempfile::tempdir().unwrap();
        let old = d.path().join("old");
        std::fs::create_dir(&old).unwrap();
        std::fs::write(old.join("kept.json"), "{}").unwrap();
        let new = d.path().join("new").join("deeper");
        {
            let mut made = NewFolders::default();
            made.create(&old).unwrap();
            made.create(&new).unwrap();
            std::fs::write(new.join("partial.json"), "{}").unwrap();
            // dropped without `keep`: the run failed
        }
        assert!(old.join("kept.json").exists(), "a folder that existed before was touched");
        assert!(!d.path().join("new").exists(), "the folders the run made were left behind");
        let mut made = NewFolders::default();
        made.create(&new).unwrap();
        made.keep();
        assert!(new.is_dir());
    }

    /// Drawing a few times k candidates (more when too few pass the mask and the contrast rule)
    /// keeps exactly the points of decoding every candidate and filtering them all, descriptors
    /// included — on a frame where a mask rejects most of the best candidates.
    #[test]
    fn drawing_candidates_lazily_keeps_what_decoding_them_all_keeps() {
        let weights = PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data/fisheye-superpoint/fisheye-superpoint.safetensors"
        ));
        let o =
            DetectorOptions { weights: Some(weights), k: 50, threshold: 0.0, ..DetectorOptions::default() };
        let d = o.build_detector().unwrap();
        // texture everywhere, a flat band (no contrast), and a mask open on the bottom fifth only
        let grey = GrayImage::from_fn(160, 120, |x, y| {
            let v = if (40..60).contains(&y) { 90 } else { (x * 37 + y * 91 + x * y * 13) % 251 };
            image::Luma([v as u8])
        });
        let mask = KeypointMask::new(GrayImage::from_fn(160, 120, |_, y| {
            image::Luma([if y >= 96 { 255 } else { 0 }])
        }));
        let input = Input { net_input: grey.clone(), grey, read_s: 0.0 };
        for m in [None, Some(("bottom".to_string(), mask))] {
            let dense = d.dense(&input.net_input).unwrap();
            let mut all = d.decode(&dense, o.nms, usize::MAX).unwrap();
            // the mapping to input pixels (here of scale 1, which can still move the last bit)
            for p in &mut all.points {
                *p = [(p[0] + 0.5) - 0.5, (p[1] + 0.5) - 0.5];
            }
            let mut all = match &m {
                Some((_, mask)) => mask.keep(&all, usize::MAX),
                None => all,
            };
            all = keypoints::contrast::keep_with_contrast(&all, &input.grey, o.k);
            let (lazy, _, _) = decode_one(&d, &input, dense, &o, m.as_ref()).unwrap();
            assert_eq!(
                (&lazy.points, &lazy.scores),
                (&all.points, &all.scores),
                "mask {:?}",
                m.as_ref().map(|x| &x.0)
            );
            let (Some(Descriptors::Float { data: a, .. }), Some(Descriptors::Float { data: b, .. })) =
                (&lazy.descriptors, &all.descriptors)
            else {
                panic!("descriptors missing")
            };
            let dd = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max);
            assert!(dd <= 1e-6, "descriptors differ by {dd}");
            assert_eq!(lazy.len(), o.k);
        }
    }

    #[test]
    fn output_names() {
        assert_eq!(with_ext(Path::new("d/out"), "npz"), PathBuf::from("d/out.npz"));
        assert_eq!(with_ext(Path::new("d/out.json"), "npz"), PathBuf::from("d/out.npz"));
    }
}
