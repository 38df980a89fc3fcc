//! Training pairs `(I, I′)`: `I′(x′) = bilinear(I, F⁻¹(x′))` with zero border for a mapping `F`
//! (a fisheye warp of the training bank or a random homography — one code path through
//! [`ImageMapping`]), the labels of `I` mapped through `F` (points whose image is undefined or falls
//! outside `I′` dropped), `I′`'s valid mask `M′` eroded by the border margin, the descriptor cell
//! correspondences through `F`, and independent photometric augmentation of both images.
//! With zoom augmentation each image of the pair is moreover an independent random crop of its
//! view scaled back to the full side (`SuperPointConfig::zoom`): the pair's mapping is then
//! `Z′ ∘ F ∘ Z⁻¹`, composed through the same trait. Frames padded to a square (`--crop none`) bring
//! the camera frame's region: a pixel of either view is valid only where it lies in the frame and
//! its source does too (the padding is no image, for the detector and the descriptor losses alike).
//! Pixels follow `docs/conventions.md` §1; images are `f32` grey in `[0, 1]`.

use super::config::{SuperPointConfig, WarpMode};
use super::images::TrainImage;
use anyhow::{Context, Result};
use fisheye_camera::FisheyeCamera;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use superpoint_net::loss::{cell_correspondence, CellCorrespondence};
use synthetic_shapes::{photometric, Canvas, PhotometricConfig};
use warp_lut::{
    derive_seed, remap_into, sample_homography, warp_points_inside, Composed, FisheyeWarp, Homography,
    HomographyConfig, ImageMapping, Mask, PixelMapBuf, WarpBank, WarpSampling,
};

/// Draws the mapping `F` of a pair.
#[derive(Clone, Debug)]
pub enum Warper {
    /// Uniformly one warp of the bank, through `camera` (the camera of the square training images).
    Fisheye { camera: FisheyeCamera, bank: WarpBank },
    /// A fresh random homography for `side × side` images.
    Homographic { config: HomographyConfig, side: u32 },
}

impl Warper {
    /// The warper of `cfg.mode`. Fisheye mode needs the camera of the `cfg.size`-square images; its
    /// bank is `cfg.bank_warps` warps drawn from `cfg.bank_seed` (the bank `adapt` uses by default).
    pub fn new(cfg: &SuperPointConfig, camera: Option<&FisheyeCamera>) -> Result<Warper> {
        Ok(match cfg.mode {
            WarpMode::Fisheye => {
                let camera = camera.context("fisheye training needs the camera of the training images")?;
                anyhow::ensure!(
                    fisheye_camera::Camera::size(camera) == [cfg.size, cfg.size],
                    "the training camera is {:?}, the pairs are {}×{}",
                    fisheye_camera::Camera::size(camera),
                    cfg.size,
                    cfg.size
                );
                let bank = training_bank(cfg.bank_seed, cfg.bank_warps, &cfg.sampling)?;
                Warper::Fisheye { camera: camera.clone(), bank }
            }
            WarpMode::Homographic => Warper::Homographic { config: cfg.homography.clone(), side: cfg.size },
        })
    }

    pub fn sample<R: Rng>(&self, rng: &mut R) -> Result<Box<dyn ImageMapping>> {
        Ok(match self {
            Warper::Fisheye { camera, bank } => {
                let w = bank.get(rng.random_range(0..bank.len()))?;
                Box::new(FisheyeWarp::new(camera.clone(), w)?)
            }
            Warper::Homographic { config, side } => Box::new(sample_homography(config, [*side, *side], rng)?),
        })
    }
}

/// The training bank of `docs/conventions.md` §4 (what `adapt` builds with the same seed and count).
pub fn training_bank(seed: u64, warps: usize, sampling: &WarpSampling) -> Result<WarpBank> {
    WarpBank::sample(seed, warps, sampling)
}

/// Keypoints of `I` (pixels) mapped to `I′`; undefined or outside-`I′` images are dropped.
pub fn warp_keypoints(mapping: &dyn ImageMapping, points: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let p: Vec<[f64; 2]> = points.iter().map(|q| [q[0] as f64, q[1] as f64]).collect();
    warp_points_inside(mapping, &p).into_iter().flatten().map(|q| [q[0] as f32, q[1] as f32]).collect()
}

/// One training pair.
#[derive(Debug)]
pub struct Pair {
    /// `I`, `I′`: row-major `side × side` grey values in `[0, 1]` (augmented).
    pub image_a: Vec<f32>,
    pub image_b: Vec<f32>,
    pub keypoints_a: Vec<[f32; 2]>,
    pub keypoints_b: Vec<[f32; 2]>,
    /// `M′` eroded by the border margin, on `I′`'s grid (and only in the camera frame, when padded).
    pub valid_b: Mask,
    /// Padded frames: the pixels of `I` (its view) in the camera frame; `None`: all of them.
    pub valid_a: Option<Mask>,
    pub correspondence: CellCorrespondence,
}

/// Build the pair of `img` under `mapping` (`I → I′`, both the size of `img`). `rng` draws the
/// photometric augmentation (first for `I`, then for `I′`).
pub fn make_pair<R: Rng>(
    img: &TrainImage,
    mapping: &dyn ImageMapping,
    photometric: &PhotometricConfig,
    border_margin: u32,
    rng: &mut R,
) -> Pair {
    make_pair_of_views(img, None, mapping, None, photometric, border_margin, rng)
        .expect("a mapping from the image itself composes")
}

/// The camera frame inside padded training images (`SquareFraming::Pad`).
#[derive(Clone, Copy)]
pub struct FrameRegion<'a> {
    /// The frame's pixels on the grid of the training images.
    pub region: &'a Mask,
    /// The crop-and-zoom that made `I′` from the warped image (zoom augmentation), whose own frame
    /// is `region` seen through it.
    pub zoom_b: Option<&'a Homography>,
}

/// A random crop-and-zoom of a `side × side` image ([`Homography::crop_zoom`]): zoom uniform in
/// `range`, the crop's origin uniform over the positions that keep it inside the image.
pub fn sample_zoom<R: Rng>(range: [f64; 2], side: u32, rng: &mut R) -> Result<Homography> {
    let zoom = if range[1] > range[0] { rng.random_range(range[0]..=range[1]) } else { range[0] };
    let slack = side as f64 - side as f64 / zoom;
    let mut origin = || if slack > 0.0 { rng.random_range(0.0..=slack) } else { 0.0 };
    let o = [origin(), origin()];
    Homography::crop_zoom(side, zoom, o)
}

/// Build the pair whose first image is `img` seen through `to_a` (a crop-and-zoom of `I`; `None`: `I`
/// itself) and whose second is `img` seen through `to_b` (`I → I′`). Labels of `I′` are `img`'s labels
/// mapped through `to_b`; the cell correspondences follow `to_b ∘ to_a⁻¹`.
pub fn make_pair_of_views<R: Rng>(
    img: &TrainImage,
    to_a: Option<&Homography>,
    to_b: &dyn ImageMapping,
    frame: Option<FrameRegion>,
    photometric: &PhotometricConfig,
    border_margin: u32,
    rng: &mut R,
) -> Result<Pair> {
    let (w, h) = img.image.dimensions();
    let source: Vec<f32> = img.image.as_raw().iter().map(|&v| v as f32 / 255.0).collect();
    let view = |mapping: &dyn ImageMapping| {
        let map = PixelMapBuf::warp_map(mapping);
        let mut out = vec![0f32; source.len()];
        remap_into(&source, [w, h], map.view(), &mut out);
        (out, map)
    };
    let (b, map_b) = view(to_b);
    let (a, map_a, keypoints_a, correspondence) = match to_a {
        None => (source.clone(), None, img.keypoints.clone(), cell_correspondence(to_b)),
        Some(z) => {
            let a_to_b = Composed::new(z.inverted(), to_b)?;
            let (a, map_a) = view(z);
            (a, Some(map_a), warp_keypoints(z, &img.keypoints), cell_correspondence(&a_to_b))
        }
    };
    let mut valid_b = Mask::from_map(map_b.view(), [w, h]);
    let mut valid_a = None;
    if let Some(f) = frame {
        // the frame seen through a view's map (the frame itself for `I` as it is)
        let seen = |map: Option<&PixelMapBuf>| {
            map.map_or_else(|| f.region.clone(), |m| f.region.resampled(m.view()))
        };
        // I′'s pixels whose source is in the frame, and which lie in I′'s own frame
        let own = seen(f.zoom_b.map(PixelMapBuf::warp_map).as_ref());
        valid_b = valid_b.and(&seen(Some(&map_b))).and(&own);
        valid_a = Some(seen(map_a.as_ref()));
    }
    let valid_b = valid_b.eroded(border_margin);
    let augment = |data: Vec<f32>, rng: &mut R| {
        let mut c = Canvas { width: w as usize, height: h as usize, data };
        photometric::apply(rng, &mut c, photometric);
        c.data
    };
    let image_a = augment(a, rng);
    let image_b = augment(b, rng);
    Ok(Pair {
        image_a,
        image_b,
        keypoints_b: warp_keypoints(to_b, &img.keypoints),
        keypoints_a,
        valid_b,
        valid_a,
        correspondence,
    })
}

/// Which image, and which random stream, sample number `s = step·batch + j` uses: images are
/// visited in a fresh random order each epoch (`⌊s / n⌋`), the order and the sample's own stream
/// derived from `seed` alone, so any step's batch is known without replaying earlier ones.
pub fn schedule(seed: u64, n_images: usize, sample: u64) -> (usize, ChaCha8Rng) {
    let n = n_images as u64;
    let (epoch, pos) = (sample / n, sample % n);
    let mut order: Vec<usize> = (0..n_images).collect();
    let mut shuffle = ChaCha8Rng::seed_from_u64(derive_seed(derive_seed(seed, 0x5e_0001), epoch));
    rand::seq::SliceRandom::shuffle(order.as_mut_slice(), &mut shuffle);
    let rng = ChaCha8Rng::seed_from_u64(derive_seed(derive_seed(seed, 0x5e_0002), sample));
    (order[pos as usize], rng)
}

/// The pairs of one step: samples `step·batch … step·batch + batch − 1`.
pub fn step_pairs(
    images: &[TrainImage],
    warper: &Warper,
    cfg: &SuperPointConfig,
    frame: Option<&Mask>,
    step: u64,
) -> Result<Vec<Pair>> {
    use rayon::prelude::*;
    let first = step * cfg.batch as u64;
    (first..first + cfg.batch as u64)
        .into_par_iter()
        .map(|s| {
            let (i, mut rng) = schedule(cfg.seed, images.len(), s);
            let mapping = warper.sample(&mut rng)?;
            let (photometric, margin) = (&cfg.photometric, cfg.valid_border_margin);
            if cfg.zoom == [1.0, 1.0] {
                let frame = frame.map(|region| FrameRegion { region, zoom_b: None });
                return make_pair_of_views(
                    &images[i],
                    None,
                    mapping.as_ref(),
                    frame,
                    photometric,
                    margin,
                    &mut rng,
                );
            }
            let z_a = sample_zoom(cfg.zoom, cfg.size, &mut rng)?;
            let z_b = sample_zoom(cfg.zoom, cfg.size, &mut rng)?;
            let to_b = Composed::new(mapping.as_ref(), &z_b)?;
            let frame = frame.map(|region| FrameRegion { region, zoom_b: Some(&z_b) });
            make_pair_of_views(&images[i], Some(&z_a), &to_b, frame, photometric, margin, &mut rng)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::GrayImage;
    use superpoint_net::loss::LabelTies;
    use superpoint_net::tch::Kind;
    use warp_lut::Homography;

    fn shift(dx: f64, dy: f64, side: u32) -> Homography {
        Homography::new([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]], [side, side], [side, side])
            .unwrap()
    }

    #[test]
    fn labels_follow_a_known_homography() {
        // Scale by 2 about the origin plus a shift: x' = 2x + 3, y' = 2y − 1, hand-computed.
        let h = Homography::new([[2.0, 0.0, 3.0], [0.0, 2.0, -1.0], [0.0, 0.0, 1.0]], [64, 64], [64, 64])
            .unwrap();
        let kp = [[1.0, 1.0], [10.5, 20.0], [30.0, 5.0], [0.0, 0.2]];
        let got = warp_keypoints(&h, &kp);
        // (30, 5) → (63, 9) is inside (x < 63.5); (0, 0.2) → (3, −0.6) is outside (y < −0.5)
        assert_eq!(got, vec![[5.0, 1.0], [24.0, 39.0], [63.0, 9.0]]);
    }

    fn test_image(side: u32) -> TrainImage {
        let image = GrayImage::from_fn(side, side, |x, y| image::Luma([((x * 7 + y * 3) % 200) as u8 + 20]));
        TrainImage { name: "t".into(), image, keypoints: vec![[4.0, 4.0], [20.0, 9.0], [30.0, 30.0]] }
    }

    #[test]
    fn padded_frames_keep_the_padding_out_of_both_views_and_the_pair_mask() {
        // a 32² training image whose camera frame is rows 8..24 (padding above and below), shifted
        // down by 4 px: I′(x, y + 4) = I(x, y)
        let img = test_image(32);
        let h = shift(0.0, 4.0, 32);
        let region = Mask::new([32, 32], (0..32 * 32).map(|i| (8..24).contains(&(i / 32))).collect());
        let frame = FrameRegion { region: &region, zoom_b: None };
        let off = PhotometricConfig::disabled();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let p = make_pair_of_views(&img, None, &h, Some(frame), &off, 0, &mut rng).unwrap();
        assert_eq!(p.valid_a.as_ref(), Some(&region), "I's valid pixels are its frame");
        // I′ row y comes from row y − 4: in the frame for y in 12..28, and I′'s own frame is 8..24
        for y in 0..32 {
            assert_eq!(p.valid_b.get(5, y), (12..24).contains(&y), "row {y}");
        }
        // without the frame, everything of I′ with a source is valid
        let whole = make_pair(&img, &h, &off, 0, &mut ChaCha8Rng::seed_from_u64(1));
        assert!(whole.valid_a.is_none() && whole.valid_b.get(5, 30));
        // the batch: A cells off the frame (cell rows 0 and 3) pair with nothing, nor detect
        let b = crate::superpoint::batch::batch_tensors(std::slice::from_ref(&p), 32, LabelTies::First, true);
        let mask = b.pair_mask.unwrap();
        for (row, want) in [(0, false), (1, true), (2, true), (3, false)] {
            let sum = mask.get(0).narrow(0, row * 4, 4).sum(Kind::Float).double_value(&[]);
            assert_eq!(sum > 0.0, want, "A cell row {row}: {sum}");
        }
        let a_valid = b.a.valid.get(0);
        assert_eq!(a_valid.sum(Kind::Float).double_value(&[]), 8.0, "cell rows 1 and 2 of 4 × 4");
    }

    #[test]
    fn pair_of_a_shift_moves_pixels_labels_masks_and_cells() {
        let img = test_image(32);
        let h = shift(8.0, 0.0, 32);
        let off = PhotometricConfig::disabled();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let p = make_pair(&img, &h, &off, 3, &mut rng);
        // I′(x + 8, y) = I(x, y); the left 8 columns of I′ come from outside I → 0 and masked
        for y in 0..32usize {
            for x in 0..24usize {
                assert_eq!(p.image_b[y * 32 + x + 8], p.image_a[y * 32 + x], "({x}, {y})");
            }
            assert_eq!(p.image_b[y * 32], 0.0);
        }
        assert_eq!(p.image_a[0], 20.0 / 255.0);
        // M′: columns ≥ 8 valid, eroded by 3 px → columns ≥ 11 (the image frame itself does not erode)
        for x in 0..32 {
            assert_eq!(p.valid_b.get(x, 16), x >= 11, "column {x}");
            assert!(p.valid_b.get(x, 0) == (x >= 11));
        }
        assert_eq!(p.keypoints_b, vec![[12.0, 4.0], [28.0, 9.0]]);
        // cell (i, j) of I ↔ cell (i, j + 1) of I′: 4×4 cells, 12 positives
        let pos = &p.correspondence.positive;
        assert_eq!(pos.size(), vec![16, 16]);
        assert_eq!(pos.sum(Kind::Float).double_value(&[]), 12.0);
        assert_eq!(pos.double_value(&[0, 1]), 1.0);
        assert_eq!(pos.double_value(&[5, 6]), 1.0);
    }

    #[test]
    fn zoomed_views_follow_the_composed_mapping() {
        // a smooth image, so bilinear samples of the two views agree closely where they correspond
        let side = 64;
        let image = GrayImage::from_fn(side, side, |x, y| {
            let (x, y) = (x as f64, y as f64);
            image::Luma([(128.0 + 60.0 * (x / 9.0).sin() * (y / 7.0).cos()) as u8])
        });
        let img =
            TrainImage { name: "z".into(), image, keypoints: vec![[20.0, 20.0], [40.0, 30.0], [2.0, 60.0]] };
        let z_a = Homography::crop_zoom(side, 2.0, [10.0, 12.0]).unwrap();
        let z_b = Homography::crop_zoom(side, 1.5, [4.0, 0.0]).unwrap();
        let f = shift(3.0, -2.0, side);
        let to_b = Composed::new(&f, &z_b).unwrap();
        let off = PhotometricConfig::disabled();
        let p = make_pair_of_views(&img, Some(&z_a), &to_b, None, &off, 0, &mut ChaCha8Rng::seed_from_u64(0))
            .unwrap();
        // labels: A's through the zoom (the point at (2, 60) is outside the crop), B's through F then Z′
        let expect_a: Vec<[f32; 2]> = vec![[20.5, 16.5], [60.5, 36.5]];
        assert_eq!(p.keypoints_a, expect_a);
        let kb = |q: [f64; 2]| {
            let r = [(q[0] + 3.0 + 0.5 - 4.0) * 1.5 - 0.5, (q[1] - 2.0 + 0.5) * 1.5 - 0.5];
            [r[0] as f32, r[1] as f32]
        };
        let expect_b: Vec<[f32; 2]> = vec![kb([20.0, 20.0]), kb([40.0, 30.0])];
        assert_eq!(p.keypoints_b.len(), 2, "{:?}", p.keypoints_b);
        for (g, e) in p.keypoints_b.iter().zip(&expect_b) {
            assert!((g[0] - e[0]).abs() < 1e-4 && (g[1] - e[1]).abs() < 1e-4, "{g:?} vs {e:?}");
        }
        // pixels: A(x) = B(M(x)) with M = Z′ ∘ F ∘ Z⁻¹, wherever M(x) is well inside B
        let m = Composed::new(z_a.inverted(), &to_b).unwrap();
        let bilinear = |img: &[f32], q: [f64; 2]| {
            let (x0, y0) = (q[0].floor() as usize, q[1].floor() as usize);
            let (fx, fy) = (q[0] - x0 as f64, q[1] - y0 as f64);
            let v = |x: usize, y: usize| img[y * side as usize + x] as f64;
            (1.0 - fy) * ((1.0 - fx) * v(x0, y0) + fx * v(x0 + 1, y0))
                + fy * ((1.0 - fx) * v(x0, y0 + 1) + fx * v(x0 + 1, y0 + 1))
        };
        let mut checked = 0;
        for y in (2..62).step_by(5) {
            for x in (2..62).step_by(5) {
                let q = m.forward([x as f64, y as f64]).unwrap();
                if q.iter().all(|&v| (2.0..61.0).contains(&v)) {
                    let a = p.image_a[y * side as usize + x] as f64;
                    assert!((a - bilinear(&p.image_b, q)).abs() < 0.06, "({x}, {y}) → {q:?}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 30, "{checked}");
        // cells: the correspondences are those of M, not of F
        assert_eq!(p.correspondence.positive.size(), vec![64, 64]);
        let direct = cell_correspondence(&m);
        assert!(p.correspondence.positive.equal(&direct.positive));
        assert!(!p.correspondence.positive.equal(&cell_correspondence(&f).positive));
    }

    #[test]
    fn zoom_off_draws_nothing_and_zoom_on_stays_inside_the_image() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let z = sample_zoom([1.0, 1.0], 64, &mut rng).unwrap();
        assert_eq!(z.forward([10.0, 20.0]), Some([10.0, 20.0]));
        for _ in 0..50 {
            let z = sample_zoom([1.0, 3.0], 64, &mut rng).unwrap().inverted();
            for c in [[-0.5, -0.5], [63.5, 63.5], [-0.5, 63.5]] {
                let q = z.forward(c).unwrap();
                assert!(q.iter().all(|&v| (-0.5 - 1e-9..=63.5 + 1e-9).contains(&v)), "{q:?}");
            }
        }
    }

    #[test]
    fn augmentation_changes_values_not_geometry() {
        let img = test_image(32);
        let h = shift(0.0, 0.0, 32);
        let on = super::super::config::rpautrat_photometric();
        let p = make_pair(&img, &h, &on, 0, &mut ChaCha8Rng::seed_from_u64(3));
        assert_ne!(p.image_a, p.image_b, "independent augmentation of the two images");
        assert!(p.image_a.iter().chain(&p.image_b).all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(p.keypoints_a, p.keypoints_b);
        // same seed → same pair
        let q = make_pair(&img, &h, &on, 0, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!((p.image_a, p.image_b), (q.image_a, q.image_b));
    }

    #[test]
    fn schedule_visits_every_image_once_per_epoch_and_is_pure() {
        let n = 7;
        for epoch in 0..3u64 {
            let mut seen: Vec<usize> =
                (0..n as u64).map(|s| schedule(5, n, epoch * n as u64 + s).0).collect();
            seen.sort();
            assert_eq!(seen, (0..n).collect::<Vec<_>>());
        }
        let (i, mut r1) = schedule(5, n, 11);
        let (j, mut r2) = schedule(5, n, 11);
        assert_eq!(i, j);
        assert_eq!(r1.random::<u64>(), r2.random::<u64>());
        assert_ne!(schedule(5, n, 12).1.random::<u64>(), schedule(5, n, 11).1.random::<u64>());
    }

    #[test]
    fn fisheye_pairs_use_the_bank_and_drop_outside_labels() {
        let cam = FisheyeCamera::new(&[100.0, 0.0, -5.0, 0.0], [31.5, 31.5], 1.0, [64, 64]).unwrap();
        let cfg = SuperPointConfig { size: 64, bank_warps: 5, batch: 3, ..Default::default() };
        let warper = Warper::new(&cfg, Some(&cam)).unwrap();
        let mut img = test_image(64);
        img.keypoints = (0..64).map(|i| [i as f32, (i * 5 % 64) as f32]).collect();
        let pairs = step_pairs(std::slice::from_ref(&img), &warper, &cfg, None, 2).unwrap();
        assert_eq!(pairs.len(), 3);
        for p in &pairs {
            assert!(p.keypoints_b.len() < img.keypoints.len());
            assert!(p.keypoints_b.iter().all(|q| q.iter().all(|&v| (-0.5..63.5).contains(&v))));
            assert!(p.valid_b.count() > 0 && p.valid_b.count() < 64 * 64);
        }
        assert!(Warper::new(&cfg, None).is_err());
    }
}
