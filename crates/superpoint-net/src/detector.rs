//! SuperPoint as a [`keypoints::Detector`]: 8-bit grey image → `[0, 1]` floats (÷255) → pad (or crop)
//! to a multiple of 8 → folded network → decoding. Keypoints come back in the input image's pixels.

use crate::decode::{sample_descriptors, select, DecodeConfig};
use crate::infer::InferenceNet;
use crate::memory::{batch_bytes, plan_tiles, tile_margin, MemoryBudget, Tile};
use anyhow::{bail, Result};
use image::GrayImage;
use keypoints::{Descriptors, Detections, Detector};
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::time::Instant;
use tch::{Device, Kind, Tensor};

/// How an image whose sides are not multiples of 8 is fitted to the network.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SizeMode {
    /// Zero-pad on the right and bottom; the probability map is cut back to the input size, so
    /// no keypoint lies in the padding.
    #[default]
    Pad,
    /// Drop the last `W mod 8` columns and `H mod 8` rows; keypoints lie in the kept part.
    Crop,
}

/// Grey image as a `[1, 1, H', W']` float tensor in `[0, 1]`, fitted to a multiple of 8, and the
/// size `(w, h)` of the region whose pixels are real input pixels.
pub fn image_tensor(img: &GrayImage, mode: SizeMode, device: Device) -> Result<(Tensor, usize, usize)> {
    let (w, h) = (img.width() as i64, img.height() as i64);
    if w < 8 || h < 8 {
        bail!("image is {w}×{h} px; SuperPoint needs at least 8×8");
    }
    let t = Tensor::from_slice(img.as_raw()).view([1, 1, h, w]).to_kind(Kind::Float) / 255.0;
    let (t, vw, vh) = match mode {
        SizeMode::Pad => {
            let (pw, ph) = ((8 - w % 8) % 8, (8 - h % 8) % 8);
            (if pw + ph > 0 { t.constant_pad_nd([0, pw, 0, ph]) } else { t }, w, h)
        }
        SizeMode::Crop => {
            let (cw, ch) = (w - w % 8, h - h % 8);
            (t.narrow(2, 0, ch).narrow(3, 0, cw), cw, ch)
        }
    };
    Ok((t.to_device(device), vw as usize, vh as usize))
}

/// Dense results on one image, restricted to its real pixels.
#[derive(Debug)]
pub struct DenseResult {
    /// `[H, W]` probability map (row-major), `W × H` = the input size (pad) or the cropped size.
    pub prob: Vec<f32>,
    pub width: usize,
    pub height: usize,
    /// `[256, H'/8, W'/8]` normalised descriptors of the padded / cropped image (CPU).
    pub desc: Option<Tensor>,
    /// Seconds of network time spent on this image: its forward pass (an fp32 batch's pass is
    /// shared equally among its images), every tile of a tiled frame, and the copy back to the CPU.
    pub seconds: f64,
    /// Tiles the frame was split into to stay within the memory budget (1: the whole frame).
    pub tiles: usize,
}

/// A SuperPoint / MagicPoint detector for benchmarks and the CLI.
#[derive(Debug)]
pub struct SuperPointDetector {
    name: String,
    net: Mutex<InferenceNet>,
    pub decode: DecodeConfig,
    pub size_mode: SizeMode,
    /// What one call of [`Self::dense_batch`] may take ([`crate::memory`]): fp32 batches are split
    /// into passes that fit, and a frame that does not fit alone is computed in tiles.
    pub max_memory: MemoryBudget,
}

impl SuperPointDetector {
    /// `name` is what reports call the method, e.g. `fisheye-superpoint`.
    pub fn new(name: impl Into<String>, net: InferenceNet) -> Self {
        SuperPointDetector {
            name: name.into(),
            net: Mutex::new(net),
            decode: DecodeConfig::default(),
            size_mode: SizeMode::Pad,
            max_memory: MemoryBudget::Auto,
        }
    }

    /// The precision the network computes in.
    pub fn precision(&self) -> crate::Precision {
        self.net.lock().map(|n| n.precision()).unwrap_or_default()
    }

    /// Run the network on one image.
    pub fn dense(&self, img: &GrayImage) -> Result<DenseResult> {
        Ok(self.dense_batch(&[img])?.pop().expect("one result per image"))
    }

    /// Images per forward pass in [`Self::dense_batch`]: 1 in bf16 (see there); in fp32 as many of
    /// `n` images of `width × height` as fit the memory budget together, at least 1.
    fn per_pass(&self, net: &InferenceNet, n: usize, width: usize, height: usize) -> usize {
        if net.precision() == crate::Precision::Bf16 {
            return 1;
        }
        let budget = self.max_memory.bytes();
        (1..=n.max(1))
            .rev()
            .find(|&k| batch_bytes(&net.arch, net.precision(), n, k, width, height) <= budget)
            .unwrap_or(1)
    }

    /// How many of `limit` consecutive images of `width × height` network-input pixels one call of
    /// [`Self::dense_batch`] can take within the memory budget, at least 1: their inputs and results
    /// are all kept until the call returns, beside one pass of one image at least (the call fits
    /// its passes to what is left; a single image that does not fit is computed in tiles).
    pub fn images_within_budget(&self, width: usize, height: usize, limit: usize) -> usize {
        let Ok(net) = self.net.lock() else { return 1 };
        let budget = self.max_memory.bytes();
        (1..=limit.max(1))
            .rev()
            .find(|&n| batch_bytes(&net.arch, net.precision(), n, 1, width, height) <= budget)
            .unwrap_or(1)
    }

    /// Run the network on images of one size, one result per image in order; errors when the
    /// sizes differ. In fp32 forward passes take as many images as fit the memory budget
    /// ([`Self::max_memory`]); in bf16 each image has its own pass, so that every image's result
    /// is exactly what [`Self::dense`] gives it alone. An image whose pass alone would exceed the
    /// budget is computed in overlapping tiles ([`crate::memory::plan_tiles`]) whose stitched maps
    /// equal the whole image's to the precision's rounding.
    pub fn dense_batch(&self, images: &[&GrayImage]) -> Result<Vec<DenseResult>> {
        let Some(first) = images.first() else { return Ok(Vec::new()) };
        if let Some(other) = images.iter().find(|i| i.dimensions() != first.dimensions()) {
            bail!(
                "a batch holds images of one size: {}×{} and {}×{}",
                first.width(),
                first.height(),
                other.width(),
                other.height()
            );
        }
        let net = self.net.lock().map_err(|_| anyhow::anyhow!("detector lock poisoned"))?;
        let mut inputs = Vec::with_capacity(images.len());
        let (mut width, mut height) = (0, 0);
        for img in images {
            // kept on the CPU until its pass: a batch's images are not all on the device at once
            let (x, w, h) = image_tensor(img, self.size_mode, Device::Cpu)?;
            (width, height) = (w, h);
            inputs.push(x);
        }
        let (_, _, padded_h, padded_w) = inputs[0].size4()?;
        let (padded_w, padded_h) = (padded_w as usize, padded_h as usize);
        let budget = self.max_memory.bytes();
        let alone = batch_bytes(&net.arch, net.precision(), 1, 1, padded_w, padded_h);
        let tiles = if alone > budget {
            plan_tiles(&net.arch, net.precision(), padded_w, padded_h, tile_margin(&net.arch), budget)?
        } else {
            Vec::new()
        };
        // bf16 rounds every activation to 8 mantissa bits, so a kernel whose summation order
        // depends on the batch size (oneDNN and cuDNN choose kernels and work splits by shape)
        // can move one rounding, and a point near the threshold comes and goes with its batch
        // neighbours. In bf16 each image therefore has a pass of its own: a batch gives each image
        // exactly what it gets alone. fp32 stacks the batch (docs/precision.md, "Batches").
        let per_pass =
            if tiles.is_empty() { self.per_pass(&net, inputs.len(), padded_w, padded_h) } else { 1 };
        let mut out = Vec::with_capacity(images.len());
        for pass in inputs.chunks(per_pass) {
            let start = Instant::now();
            let (prob_all, desc_all) = if tiles.is_empty() {
                let d = net.forward(&Tensor::cat(pass, 0).to_device(net.device()));
                (d.prob.to_device(Device::Cpu), d.desc.map(|t| t.to_device(Device::Cpu)))
            } else {
                forward_tiled(&net, &pass[0], &tiles)
            };
            let prob_all = prob_all.narrow(1, 0, height as i64).narrow(2, 0, width as i64);
            let seconds = start.elapsed().as_secs_f64() / pass.len() as f64;
            for i in 0..pass.len() as i64 {
                let prob: Vec<f32> = Vec::try_from(prob_all.get(i).contiguous().view([-1]))?;
                let desc = desc_all.as_ref().map(|t| t.get(i).contiguous());
                out.push(DenseResult { prob, width, height, desc, seconds, tiles: tiles.len().max(1) });
            }
        }
        Ok(out)
    }

    /// Detections from dense results: decoding, then descriptors sampled at the kept points.
    pub fn decode(&self, dense: &DenseResult, nms: u32, k: usize) -> Result<Detections> {
        self.decode_with(dense, nms, k, &self.decode)
    }

    fn decode_with(
        &self,
        dense: &DenseResult,
        nms: u32,
        k: usize,
        config: &DecodeConfig,
    ) -> Result<Detections> {
        let det = select(&dense.prob, dense.width, dense.height, nms, k, config);
        self.with_descriptors(dense, det)
    }

    /// The best `k` keypoints of `dense` under this detector's decoding, without descriptors
    /// (pixels of the network input). The first `n` of them are the same whatever `k ≥ n` is asked:
    /// candidates are taken best first and NMS only looks at those taken before.
    pub fn select(&self, dense: &DenseResult, nms: u32, k: usize) -> Detections {
        select(&dense.prob, dense.width, dense.height, nms, k, &self.decode)
    }

    /// `det` (pixels of the network input) with its descriptors sampled from `dense`; unchanged when
    /// the network has no descriptor head.
    pub fn with_descriptors(&self, dense: &DenseResult, mut det: Detections) -> Result<Detections> {
        if let Some(desc) = &dense.desc {
            let s = sample_descriptors(desc, &det.points);
            let dim = s.size()[1] as usize;
            det.descriptors =
                Some(Descriptors::Float { dim, data: Vec::try_from(s.contiguous().view([-1]))? });
        }
        Ok(det)
    }
}

/// The network's outputs on one padded image `x` `[1, 1, H, W]` (CPU) computed tile by tile:
/// each tile's forward pass on its rectangle, its core cut out and copied into full-size maps.
/// Returns `(prob [1, H, W], desc [1, 256, H/8, W/8])` on the CPU, as one pass over `x` would.
fn forward_tiled(net: &InferenceNet, x: &Tensor, tiles: &[Tile]) -> (Tensor, Option<Tensor>) {
    let (_, _, h, w) = x.size4().expect("[1, 1, H, W] image");
    let prob = Tensor::zeros([1, h, w], (Kind::Float, Device::Cpu));
    let desc = net
        .arch
        .descriptor
        .then(|| Tensor::zeros([1, crate::arch::DESC_DIM, h / 8, w / 8], (Kind::Float, Device::Cpu)));
    for t in tiles {
        let [tx, ty, tw, th] = [t.x, t.y, t.width, t.height].map(|v| v as i64);
        let [cx, cy, cw, ch] = [t.core_x, t.core_y, t.core_width, t.core_height].map(|v| v as i64);
        let part = x.narrow(2, ty, th).narrow(3, tx, tw).to_device(net.device());
        let d = net.forward(&part);
        drop(part);
        let core = d.prob.narrow(1, cy - ty, ch).narrow(2, cx - tx, cw).to_device(Device::Cpu);
        prob.narrow(1, cy, ch).narrow(2, cx, cw).copy_(&core);
        if let (Some(full), Some(td)) = (&desc, &d.desc) {
            let core =
                td.narrow(2, (cy - ty) / 8, ch / 8).narrow(3, (cx - tx) / 8, cw / 8).to_device(Device::Cpu);
            full.narrow(2, cy / 8, ch / 8).narrow(3, cx / 8, cw / 8).copy_(&core);
        }
    }
    (prob, desc)
}

impl Detector for SuperPointDetector {
    fn name(&self) -> &str {
        &self.name
    }
    fn has_descriptors(&self) -> bool {
        self.net.lock().map(|n| n.arch.descriptor).unwrap_or(false)
    }
    fn subpixel(&self) -> &str {
        if self.decode.subpixel {
            "2-D quadratic fit on the logarithm of the probability map's 3×3 neighbourhood, offset \
             clamped to ±0.5 px"
        } else {
            "none"
        }
    }
    fn detect(&self, image: &GrayImage, nms: u32, k: usize) -> Result<Detections> {
        let dense = self.dense(image)?;
        self.decode(&dense, nms, k)
    }
    fn detect_inside(&self, image: &GrayImage, nms: u32, k: usize, border: u32) -> Result<Detections> {
        let dense = self.dense(image)?;
        self.decode_with(&dense, nms, k, &DecodeConfig { border, ..self.decode })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::{Arch, Layout};
    use crate::SuperPointNet;

    fn detector() -> SuperPointDetector {
        tch::manual_seed(3);
        let net = SuperPointNet::new(Arch::superpoint(Layout::MagicLeap), Device::Cpu);
        let mut d = SuperPointDetector::new("fisheye-superpoint", InferenceNet::new(&net, true));
        d.decode.threshold = 0.0;
        d
    }

    fn noise(w: u32, h: u32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 37 + y * 91 + x * y * 13) % 251) as u8]))
    }

    /// A random MagicLeap-layout SuperPoint (seed `seed`) in bf16, threshold 0; `None` (the test
    /// skipped, saying why) where the CPU has no native bf16.
    fn bf16_detector(seed: i64) -> Option<SuperPointDetector> {
        if !test_support::require_bf16_hardware(crate::PrecisionChoice::Bf16.resolve(Device::Cpu)) {
            return None;
        }
        tch::manual_seed(seed);
        let net = SuperPointNet::new(Arch::superpoint(Layout::MagicLeap), Device::Cpu);
        let mut det = SuperPointDetector::new(
            "bf16",
            InferenceNet::new(&net, true).with_precision(crate::Precision::Bf16),
        );
        det.decode.threshold = 0.0;
        Some(det)
    }

    /// In bf16 a batch gives each image bit for bit what it gets alone (each image has its own
    /// pass), on images whose content differs from their neighbours'.
    #[test]
    fn in_bf16_a_batch_gives_each_image_exactly_what_it_gets_alone() {
        let Some(det) = bf16_detector(5) else { return };
        let imgs: Vec<GrayImage> = (0..5u32)
            .map(|k| {
                GrayImage::from_fn(77, 53, |x, y| {
                    image::Luma([((x * (5 + k) + y * (11 + k) + x * y * k) % 253) as u8])
                })
            })
            .collect();
        let refs: Vec<&GrayImage> = imgs.iter().collect();
        for (img, b) in imgs.iter().zip(det.dense_batch(&refs).unwrap()) {
            let alone = det.dense(img).unwrap();
            assert_eq!(b.prob, alone.prob, "bf16 probabilities depend on the batch");
            assert!(b.desc.as_ref().unwrap().equal(alone.desc.as_ref().unwrap()), "bf16 descriptors differ");
            assert_eq!(det.decode(&b, 4, 300).unwrap(), det.decode(&alone, 4, 300).unwrap());
        }
    }

    #[test]
    fn a_batch_gives_each_image_what_it_gets_alone() {
        let det = detector();
        // 61×43 is padded to 64×48: the batch crops each result back to the real pixels
        let imgs: Vec<GrayImage> = (0..3u32)
            .map(|k| {
                GrayImage::from_fn(61, 43, |x, y| {
                    image::Luma([((x * (7 + k) + y * 13 + x * y * k) % 251) as u8])
                })
            })
            .collect();
        let refs: Vec<&GrayImage> = imgs.iter().collect();
        let batch = det.dense_batch(&refs).unwrap();
        assert_eq!(batch.len(), 3);
        for (img, b) in imgs.iter().zip(&batch) {
            let alone = det.dense(img).unwrap();
            assert_eq!((b.width, b.height), (61, 43));
            let d = b.prob.iter().zip(&alone.prob).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max);
            assert!(d < 1e-5, "probabilities differ by {d}");
            let dd = (b.desc.as_ref().unwrap() - alone.desc.as_ref().unwrap()).abs().max().double_value(&[]);
            assert!(dd < 1e-5, "descriptors differ by {dd}");
        }
        assert_ne!(batch[0].prob, batch[1].prob, "the images are different");
        let other = noise(64, 48);
        let e = det.dense_batch(&[&imgs[0], &other]).unwrap_err().to_string();
        assert!(e.contains("61×43") && e.contains("64×48"), "{e}");
        assert!(det.dense_batch(&[]).unwrap().is_empty());
    }

    #[test]
    fn the_benchmark_border_rule_replaces_the_decoders_own() {
        let det = detector();
        let img = noise(64, 48);
        // the default decoder drops a 4 px frame: the 4 px rule gives the very same detections
        assert_eq!(det.detect_inside(&img, 4, 50, 4).unwrap(), det.detect(&img, 4, 50).unwrap());
        // border 0 keeps frame points the default drops; a wider border keeps none within 10 px
        let all = det.detect_inside(&img, 4, usize::MAX, 0).unwrap();
        assert!(all.points.iter().any(|p| p[0] < 4.0 || p[1] < 4.0 || p[0] >= 60.0 || p[1] >= 44.0));
        let wide = det.detect_inside(&img, 4, usize::MAX, 10).unwrap();
        assert!(!wide.is_empty());
        assert!(wide.points.iter().all(|p| p[0] >= 10.0 && p[1] >= 10.0 && p[0] < 54.0 && p[1] < 38.0));
    }

    #[test]
    fn subpixel_points_stay_in_their_pixels_and_carry_descriptors_sampled_there() {
        let mut det = detector();
        let img = noise(64, 48);
        let dense = det.dense(&img).unwrap();
        let plain = det.decode(&dense, 4, 40).unwrap();
        det.decode.subpixel = true;
        let refined = det.decode(&dense, 4, 40).unwrap();
        assert!(det.subpixel().contains("quadratic fit") && det.subpixel().contains("±0.5 px"));
        // the same points, order and scores; each moved within its own pixel, some off the integers
        assert_eq!((refined.len(), &refined.scores), (plain.len(), &plain.scores));
        for (r, p) in refined.points.iter().zip(&plain.points) {
            assert!((r[0] - p[0]).abs() <= 0.5 && (r[1] - p[1]).abs() <= 0.5, "{r:?} from {p:?}");
        }
        let moved = refined.points.iter().filter(|r| r[0].fract() != 0.0 || r[1].fract() != 0.0).count();
        assert!(moved > refined.len() / 2, "only {moved} of {} points moved", refined.len());
        // each descriptor is the bilinear sample at the refined position, not at the pixel
        let desc = dense.desc.as_ref().unwrap();
        let at = |pts: &[[f32; 2]]| {
            Vec::<f32>::try_from(sample_descriptors(desc, pts).contiguous().view([-1])).unwrap()
        };
        let Some(Descriptors::Float { data, .. }) = &refined.descriptors else { panic!("descriptors") };
        let want = at(&refined.points);
        assert!(data.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-6));
        let Some(Descriptors::Float { data: at_pixels, .. }) = &plain.descriptors else { panic!() };
        assert_eq!(at_pixels, &at(&plain.points));
        assert_ne!(data, at_pixels, "descriptors follow the points");
        // off: bit-identical to the decoder without the setting
        det.decode.subpixel = false;
        assert_eq!(det.decode(&dense, 4, 40).unwrap(), plain);
        assert!(plain.points.iter().all(|p| p[0].fract() == 0.0 && p[1].fract() == 0.0));
    }

    #[test]
    fn non_multiple_of_8_keeps_input_pixels() {
        let det = detector();
        let img = noise(45, 29);
        let dense = det.dense(&img).unwrap();
        assert_eq!((dense.width, dense.height, dense.prob.len()), (45, 29, 45 * 29));
        assert_eq!(dense.desc.as_ref().unwrap().size(), vec![256, 4, 6]);
        let d = det.detect(&img, 4, 50).unwrap();
        assert!(!d.is_empty());
        assert_eq!(det.name(), "fisheye-superpoint");
        assert!(det.has_descriptors());
        // every point is inside the input image (and off the 4-px border), scores equal the map
        for (p, s) in d.points.iter().zip(&d.scores) {
            assert!(p[0] >= 4.0 && p[0] < 41.0 && p[1] >= 4.0 && p[1] < 25.0, "{p:?}");
            assert_eq!(dense.prob[p[1] as usize * 45 + p[0] as usize], *s);
        }
        let Descriptors::Float { dim, data } = d.descriptors.as_ref().unwrap() else { panic!() };
        assert_eq!((*dim, data.len()), (256, 256 * d.len()));
        // crop mode keeps the first 40×24 pixels
        let mut c = detector();
        c.size_mode = SizeMode::Crop;
        let dc = c.dense(&img).unwrap();
        assert_eq!((dc.width, dc.height), (40, 24));
        assert!(c.detect(&img, 4, 50).unwrap().points.iter().all(|p| p[0] < 36.0 && p[1] < 20.0));
        assert!(det.detect(&noise(7, 30), 4, 5).unwrap_err().to_string().contains("7×30"));
    }

    #[test]
    fn padded_prob_map_matches_unpadded_where_padding_is_invisible() {
        // an image that is already a multiple of 8 padded by zeros to the right equals a zero
        // image region → compare the map of a 48×32 image with the map of its 44×32 crop + zero pad
        let det = detector();
        let mut img = noise(48, 32);
        for y in 0..32 {
            for x in 44..48 {
                img.put_pixel(x, y, image::Luma([0]));
            }
        }
        let full = det.dense(&img).unwrap();
        let cut = image::imageops::crop_imm(&img, 0, 0, 44, 32).to_image();
        let part = det.dense(&cut).unwrap();
        for y in 0..32 {
            for x in 0..44 {
                assert_eq!(full.prob[y * 48 + x], part.prob[y * 44 + x]);
            }
        }
    }

    /// How far bf16 maps of a tiled frame may lie from the whole frame's: a kernel chosen by shape
    /// may round an activation the other way (measured on AVX512-BF16: prob 5.3e-4, desc 1.5e-3).
    const BF16_TILE_TOLERANCE: f32 = 5e-3;

    /// A textured image without the short period of [`noise`]: smooth blobs plus fine noise.
    fn texture(w: u32, h: u32, salt: u32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let (fx, fy) = (x as f32, y as f32);
            let smooth = 96.0 * ((fx * 0.11 + salt as f32).sin() * (fy * 0.07).cos() + 1.0);
            let fine = (x.wrapping_mul(2_654_435_761).wrapping_add(y.wrapping_mul(40_503)).wrapping_add(salt)
                >> 27) as f32;
            image::Luma([(smooth + 2.0 * fine).min(255.0) as u8])
        })
    }

    fn max_abs(a: &[f32], b: &[f32]) -> f32 {
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max)
    }

    /// Each tile with the network's receptive field around its core computes the core's outputs
    /// from the same pixels as the whole frame: the stitched maps equal the untiled ones to fp32
    /// rounding, and so do the detections. With too small a margin the zero padding at the tiles'
    /// edges shows (the check can fail).
    #[test]
    fn a_frame_in_tiles_equals_the_whole_frame() {
        let mut det = detector();
        let img = texture(203, 141, 1);
        let whole = det.dense(&img).unwrap();
        assert_eq!(whole.tiles, 1);
        let net = det.net.lock().unwrap();
        let alone = batch_bytes(&net.arch, net.precision(), 1, 1, 208, 144);
        let arch = net.arch;
        drop(net);
        det.max_memory = MemoryBudget::Bytes(alone / 2);
        let tiled = det.dense(&img).unwrap();
        assert!(tiled.tiles >= 2, "the budget must force tiles");
        assert_eq!((tiled.width, tiled.height), (203, 141));
        let dp = max_abs(&tiled.prob, &whole.prob);
        let dd = (tiled.desc.as_ref().unwrap() - whole.desc.as_ref().unwrap()).abs().max().double_value(&[]);
        assert!(dp <= 1e-5 && dd <= 1e-5, "tiled vs whole: prob {dp:.2e}, desc {dd:.2e}");
        // the maps differ by rounding only; near-ties of the random network may swap places
        let (a, b) = (det.decode(&tiled, 4, 200).unwrap(), det.decode(&whole, 4, 200).unwrap());
        let common = a.points.iter().filter(|p| b.points.contains(p)).count();
        assert!(common * 100 >= 98 * b.points.len(), "{common} of {} keypoints in common", b.points.len());

        // the same tiles with an 8 px margin: the tiles' zero padding reaches the cores
        let (x, _, _) = image_tensor(&img, SizeMode::Pad, Device::Cpu).unwrap();
        let tiles = plan_tiles(&arch, crate::Precision::Fp32, 208, 144, 8, alone / 2).unwrap();
        let net = det.net.lock().unwrap();
        let (prob, _) = forward_tiled(&net, &x, &tiles);
        let short: Vec<f32> =
            Vec::try_from(prob.narrow(1, 0, 141).narrow(2, 0, 203).contiguous().view([-1])).unwrap();
        assert!(max_abs(&short, &whole.prob) > 1e-3, "a too small margin went unnoticed");
    }

    /// An fp32 batch larger than the budget is split into passes that fit; each image gets what
    /// it gets alone.
    #[test]
    fn a_batch_beyond_the_budget_is_split_into_passes() {
        let mut det = detector();
        let imgs: Vec<GrayImage> = (0..4).map(|k| texture(64, 48, k)).collect();
        let refs: Vec<&GrayImage> = imgs.iter().collect();
        let net = det.net.lock().unwrap();
        let (arch, p) = (net.arch, net.precision());
        drop(net);
        // room for the four results and a pass of two
        det.max_memory = MemoryBudget::Bytes(batch_bytes(&arch, p, 4, 2, 64, 48));
        assert_eq!(det.per_pass(&det.net.lock().unwrap(), 4, 64, 48), 2);
        // four results and a pass of two leave room for more results beside a pass of one
        assert!(det.images_within_budget(64, 48, 8) >= 4);
        let one = det.max_memory;
        det.max_memory = MemoryBudget::Bytes(batch_bytes(&arch, p, 1, 1, 64, 48));
        assert_eq!(det.images_within_budget(64, 48, 8), 1);
        det.max_memory = one;
        for (img, b) in imgs.iter().zip(det.dense_batch(&refs).unwrap()) {
            let alone = det.dense(img).unwrap();
            assert!(max_abs(&b.prob, &alone.prob) < 1e-5);
            assert_eq!(b.tiles, 1);
            assert!(b.seconds > 0.0);
        }
    }

    /// In bf16 the tiles' passes round like the whole frame's except where a kernel's summation
    /// order changes with the tile's shape: the stitched maps agree within bf16's rounding.
    #[test]
    fn in_bf16_a_frame_in_tiles_agrees_with_the_whole_frame() {
        let Some(mut det) = bf16_detector(3) else { return };
        let img = texture(203, 141, 2);
        let whole = det.dense(&img).unwrap();
        let arch = det.net.lock().unwrap().arch;
        let alone = batch_bytes(&arch, crate::Precision::Bf16, 1, 1, 208, 144);
        det.max_memory = MemoryBudget::Bytes(alone / 2);
        let tiled = det.dense(&img).unwrap();
        assert!(tiled.tiles >= 2);
        let dp = max_abs(&tiled.prob, &whole.prob);
        let dd = (tiled.desc.as_ref().unwrap() - whole.desc.as_ref().unwrap()).abs().max().double_value(&[]);
        eprintln!("bf16 tiled vs whole: prob {dp:.2e}, desc {dd:.2e}");
        assert!(
            dp <= BF16_TILE_TOLERANCE && dd <= f64::from(BF16_TILE_TOLERANCE),
            "prob {dp:.2e}, desc {dd:.2e}"
        );
    }
}
