//! Pose pairs: the same rendered scene seen from two camera poses, with the true relative pose and
//! the depth of every pixel — the data of `eval-pose` (`docs/protocol.md`, `docs/data.md`).
//!
//! Every pair is one random 3-D scene of the fisheye set's **test split** (its photographs and
//! procedural textures; scene seeds from a stream of their own, so no pair shows a scene of the
//! test split's pictures) ray-cast twice — real parallax and occlusion, not a warp of one image:
//!
//! - **motion** pairs: one camera (the set's) at the scene's random pose and again after a motion
//!   as a vehicle or a hand makes it: a baseline of [`BASELINE_M`] in any horizontal direction
//!   (±[`MAX_CLIMB`] of it vertically), turned by up to [`MAX_ROTATION_DEG`] (yaw about the vertical,
//!   pitch and roll about the camera's own axes);
//! - **rig** pairs: two different cameras of one rig at the same instant — the set's camera
//!   looking ahead, and a Kannala–Brandt camera ([`rig_camera`]) mounted beside and behind it,
//!   turned to the right ([`rig_mount`]).
//!
//! A second pose is kept only where the camera stays in free space (the path from the first centre
//! and [`CLEARANCE_M`] around the second are clear of every surface) and at least
//! [`MIN_COVISIBLE`] of the first view's lens pixels show a surface point the second view sees;
//! otherwise the next scene of the pair's stream is drawn. Pair `i` of a kind depends only on the
//! set's seed, the test split's photographs, the cameras, the side and `i`, so a smaller set holds
//! the first pairs of a larger one.
//!
//! The ground truth is the geometry itself: [`GroundTruth`] traces any ray of either view (the
//! renderer's own intersection code), so the counterpart of a keypoint between pixel centres is as
//! exact as the one of a pixel centre, and [`PosePair::depth_maps`] gives what
//! [`scene::render_with_depth`] returned at generation time. The depth maps are not stored: they are
//! a pure function of the geometry in `pairs.json`.
//!
//! ```text
//! <root>/fsp-pose-pairs.json     marker: builder version, inputs (seed, side, cameras, photographs), counts
//! <root>/pairs.json              cameras, the rig mount, photographs, and every pair: its scene, both
//!                                views (pose, exposure), R, t, baseline, rotation, co-visible share
//! <root>/images/<pair>-a.png     8-bit grey pictures (black outside the lens)
//! <root>/images/<pair>-b.png
//! ```
//!
//! Frames: a camera frame is x right, y down, z forward; a view's pose maps its camera frame to the
//! world, `X_world = rotation · X_cam + centre` (metres). A point `X_a` of camera A is
//! `X_b = R·X_a + t` in camera B: `R = R_bᵀ R_a`, `t = R_bᵀ (c_a − c_b)` (`docs/conventions.md` §9).

use super::photos::{self, PhotoRecord};
use super::{camera_at, load_base_camera, procedural_textures, write_png_plain, FisheyeSetConfig, Split};
use crate::samples::scene::{self, DepthTracer, Exposure, PixelFormat, RayGrid, Scene, SceneParams};
use crate::samples::scene::{Texture, TexturePool};
use crate::samples::Outcome;
use anyhow::{bail, ensure, Context, Result};
use fisheye_camera::{inside_image, Camera, CameraModel, FisheyeCamera};
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Bumped whenever the builder's output changes, so sets built by older code are rebuilt.
pub const BUILDER_VERSION: u32 = 1;
/// The marker file at the root of a pose-pair set.
pub const MARKER: &str = "fsp-pose-pairs.json";
/// The manifest: cameras and every pair.
pub const MANIFEST: &str = "pairs.json";
/// The data's name in reports.
pub const NAME: &str = "fisheye-set/test-pose-pairs";

/// Baseline of a motion pair, metres (uniform).
pub const BASELINE_M: [f64; 2] = [0.3, 2.0];
/// Vertical share of a motion's direction: up to ± this much of the baseline (uniform, before
/// normalising the direction).
pub const MAX_CLIMB: f64 = 0.15;
/// Largest rotation between the two views of a motion pair, degrees (yaw U[−30°, 30°] about the
/// vertical, pitch U[−12°, 12°] and roll U[−6°, 6°] about the camera's axes; redrawn beyond).
pub const MAX_ROTATION_DEG: f64 = 30.0;
/// Free space the second camera centre keeps from every surface, and beyond the end of its path
/// from the first one, metres.
pub const CLEARANCE_M: f64 = 0.3;
/// Least share of the first view's lens pixels whose surface point the second view sees.
pub const MIN_COVISIBLE: f64 = 0.3;
/// Scenes a pair may try before the build gives up (each a new scene seed of its stream).
pub const ATTEMPTS: u64 = 64;

/// Focal length `fx = fy` of the rig's second camera (Kannala–Brandt) at 1024×1024, pixels.
pub const RIG_FOCAL: f64 = 297.0;
/// Its principal point at 1024×1024, pixels (`docs/conventions.md` §1).
pub const RIG_PRINCIPAL_POINT: [f64; 2] = [513.8, 509.1];
/// Its distortion `k1…k4` (`θ_d = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸)`).
pub const RIG_K: [f64; 4] = [0.03, -0.01, 0.002, 0.0];
/// Rays of the rig camera further than this from its axis are outside its lens (degrees).
pub const RIG_LENS_THETA_DEG: f64 = 95.0;
/// The rig camera's mounting in the first camera's frame ([`rig_mount`]): turned right by this
/// yaw about y, degrees,
pub const RIG_YAW_DEG: f64 = 70.0;
/// then tilted down by this pitch about its own x, degrees,
pub const RIG_PITCH_DEG: f64 = 10.0;
/// its centre at this point, metres (right, down, forward).
pub const RIG_CENTRE_M: [f64; 3] = [0.9, 0.1, -1.3];

/// Seed streams of the two kinds (within the test split's stream).
const MOTION_STREAM: u64 = 0x905E_0001;
const RIG_STREAM: u64 = 0x905E_0002;

/// The two kinds of pairs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PairKind {
    /// One camera, two poses.
    Motion,
    /// Two cameras of a rig, one instant.
    Rig,
}

impl PairKind {
    pub const ALL: [PairKind; 2] = [PairKind::Motion, PairKind::Rig];

    /// `"motion"` or `"rig"`, as in reports and `pairs.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            PairKind::Motion => "motion",
            PairKind::Rig => "rig",
        }
    }

    fn stream(self) -> u64 {
        match self {
            PairKind::Motion => MOTION_STREAM,
            PairKind::Rig => RIG_STREAM,
        }
    }
}

/// Everything that determines a pose-pair set.
#[derive(Clone, Debug, PartialEq)]
pub struct PosePairConfig {
    /// The fisheye set whose test split gives the photographs, the procedural textures, the seed
    /// and the camera (its train and validation counts do not matter).
    pub set: FisheyeSetConfig,
    /// Side of the square pictures, pixels.
    pub side: u32,
    /// Motion pairs.
    pub motion: usize,
    /// Rig pairs.
    pub rig: usize,
}

impl Default for PosePairConfig {
    /// 100 motion and 50 rig pairs at 512² from the default fisheye set's test split.
    fn default() -> Self {
        PosePairConfig { set: FisheyeSetConfig::default(), side: 512, motion: 100, rig: 50 }
    }
}

impl PosePairConfig {
    /// A tiny set from procedural textures only (tests: fast, no packages, no Python).
    pub fn tiny(seed: u64) -> Self {
        PosePairConfig { set: FisheyeSetConfig::tiny(seed), side: 96, motion: 3, rig: 2 }
    }

    fn count(&self, kind: PairKind) -> usize {
        match kind {
            PairKind::Motion => self.motion,
            PairKind::Rig => self.rig,
        }
    }

    fn validate(&self) -> Result<()> {
        ensure!(self.side >= 32, "pose pairs: the side must be at least 32 px (got {})", self.side);
        ensure!(self.motion + self.rig > 0, "pose pairs: no pairs asked for (0 motion and 0 rig pairs)");
        Ok(())
    }
}

/// The rig's second camera (Kannala–Brandt, [`RIG_FOCAL`] …) at `side × side`.
pub fn rig_camera(side: u32) -> Result<FisheyeCamera> {
    let model = CameraModel::KannalaBrandt {
        focal: [RIG_FOCAL; 2],
        principal_point: RIG_PRINCIPAL_POINT,
        skew: 0.0,
        k: RIG_K,
    };
    FisheyeCamera::from_model(model, [1024, 1024])?.resized([side, side])
}

/// The rig camera's pose in the first camera's frame: `X_a = rotation · X_rig + centre`.
pub fn rig_mount() -> (Matrix3<f64>, Vector3<f64>) {
    let r = Rotation3::from_axis_angle(&Vector3::y_axis(), RIG_YAW_DEG.to_radians())
        * Rotation3::from_axis_angle(&Vector3::x_axis(), -RIG_PITCH_DEG.to_radians());
    (r.into_inner(), Vector3::from(RIG_CENTRE_M))
}

/// A view's pose and photometry (its scene is the pair's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct ViewRecord {
    image: String,
    /// `main` (the set's camera) or `rig`.
    camera: String,
    rotation: [[f32; 3]; 3],
    centre: [f32; 3],
    exposure: Exposure,
    noise_seed: u64,
}

/// One pair as `pairs.json` holds it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct PairRecord {
    name: String,
    kind: PairKind,
    scene_seed: u64,
    /// `X_b = R·X_a + t`, row-major.
    rotation: [[f64; 3]; 3],
    /// Metres.
    translation: [f64; 3],
    baseline_m: f64,
    rotation_deg: f64,
    covisible: f64,
    /// Photographs (indices into the manifest's list) the scene may show.
    photos: Vec<usize>,
    a: ViewRecord,
    b: ViewRecord,
    scene: Scene,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Manifest {
    name: String,
    builder_version: u32,
    seed: u64,
    side: u32,
    motion: usize,
    rig: usize,
    /// Camera files by name (`main`, `rig`).
    cameras: BTreeMap<String, Value>,
    /// Lens limit of each camera's pictures, degrees from the axis (`null`: the model's range).
    lens_theta_deg: BTreeMap<String, Option<f64>>,
    rig_mount: Value,
    photos: Vec<PhotoRecord>,
    procedural_textures: Vec<Value>,
    pairs: Vec<PairRecord>,
}

/// One view of a pair: its camera, lens limit, picture and the scene seen from its pose.
#[derive(Clone)]
pub struct View {
    pub camera: Arc<FisheyeCamera>,
    /// Rays further than this from the axis (radians) are outside the lens: black, no ground truth.
    pub lens_theta: Option<f64>,
    /// The picture file (8-bit grey PNG).
    pub image: PathBuf,
    /// The scene, this view's pose (`rotation`, `centre`) and exposure.
    pub params: SceneParams,
}

impl View {
    /// `cos` of the lens limit as the renderer compares it (`f32`, the model's range included).
    fn lens_cos(&self) -> f32 {
        (self.lens_theta.unwrap_or(std::f64::consts::PI).min(self.camera.theta_max()) as f32).cos()
    }

    /// The unit ray of pixel `x` when it is inside the lens.
    pub fn ray(&self, x: [f64; 2]) -> Option<[f64; 3]> {
        let r = self.camera.unproject(x)?;
        ((r[2] as f32) >= self.lens_cos()).then_some(r)
    }

    /// The camera's pixels inside the lens, 255, else 0, eroded by `erode` px (a pixel stays set when
    /// every pixel within that distance is): where keypoints can have ground truth.
    pub fn lens_mask(&self, erode: u32) -> image::GrayImage {
        let [w, h] = self.camera.size();
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| self.ray([x as f64, y as f64]).is_some())
            .collect();
        warp_lut::Mask::new([w, h], data).eroded(erode).to_image()
    }

    /// The world pose as `f64`: `X_world = rotation · X_cam + centre`.
    fn pose(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let p = self.params.pose();
        (p.rotation, p.centre)
    }
}

/// Two views of one scene and their true relative pose.
#[derive(Clone)]
pub struct PosePair {
    pub name: String,
    pub kind: PairKind,
    pub scene_seed: u64,
    pub a: View,
    pub b: View,
    /// `X_b = R·X_a + t`.
    pub rotation: Matrix3<f64>,
    /// Metres.
    pub translation: Vector3<f64>,
    /// Share of A's lens pixels whose surface point B sees (on a grid, at generation).
    pub covisible: f64,
    /// The photographs the scene may show, each by the first 12 hex digits of its SHA-256 (as
    /// [`super::picture_photos`] names them): what a clustered bootstrap resamples.
    pub photos: Vec<String>,
}

/// The relative pose of two world poses `(R_a, c_a)`, `(R_b, c_b)` (`X_world = R·X_cam + c`):
/// `X_b = R·X_a + t` with `R = R_bᵀ R_a`, `t = R_bᵀ (c_a − c_b)`.
pub fn relative_pose(
    a: &(Matrix3<f64>, Vector3<f64>),
    b: &(Matrix3<f64>, Vector3<f64>),
) -> (Matrix3<f64>, Vector3<f64>) {
    (b.0.transpose() * a.0, b.0.transpose() * (a.1 - b.1))
}

impl PosePair {
    /// The unit direction of the translation (what an essential matrix can recover).
    pub fn translation_direction(&self) -> Vector3<f64> {
        self.translation.normalize()
    }

    /// The camera baseline, metres.
    pub fn baseline(&self) -> f64 {
        self.translation.norm()
    }

    /// Tracers of both views, for ground truth at any pixel.
    pub fn ground_truth(&self) -> GroundTruth<'_> {
        GroundTruth { pair: self, a: DepthTracer::new(&self.a.params), b: DepthTracer::new(&self.b.params) }
    }

    /// The depth maps of A and B (`scene::render_with_depth`'s: metres along each pixel's ray, NaN
    /// for the sky and outside the lens), re-traced from the geometry.
    pub fn depth_maps(&self) -> [Vec<f32>; 2] {
        [&self.a, &self.b].map(|v| scene::depth_map(&v.params, &RayGrid::new(&v.camera, v.lens_theta)))
    }
}

/// Both views' geometry, traced: the ground truth of a pair at any pixel.
pub struct GroundTruth<'a> {
    pair: &'a PosePair,
    a: DepthTracer<'a>,
    b: DepthTracer<'a>,
}

/// Relative tolerance of the visibility test: a point counts as seen from B when B's ray towards it
/// first meets a surface within 0.1 % (+ 1 mm) of the point's distance.
const VISIBLE_REL: f64 = 1e-3;
const VISIBLE_ABS_M: f64 = 1e-3;

impl<'a> GroundTruth<'a> {
    /// The surface point that pixel `x` of A (`second` false) or B shows, in that camera's frame
    /// (metres): `depth · π⁻¹(x)`; `None` outside the lens or for the sky.
    pub fn point(&self, second: bool, x: [f64; 2]) -> Option<Vector3<f64>> {
        let (view, tracer) = if second { (&self.pair.b, &self.b) } else { (&self.pair.a, &self.a) };
        let r = view.ray(x)?;
        let d = tracer.depth(r.map(|v| v as f32))?;
        Some(Vector3::from(r) * d as f64)
    }

    /// Whether B sees the point `x_b` of its frame (metres): inside its image and lens, and not
    /// hidden behind another surface. Returns its pixel in B.
    pub fn seen_from_b(&self, x_b: &Vector3<f64>) -> Option<[f64; 2]> {
        let view = &self.pair.b;
        let q = view.camera.project([x_b[0], x_b[1], x_b[2]])?;
        let dist = x_b.norm();
        let ray = x_b / dist;
        if !inside_image(q, view.camera.size()) || (ray[2] as f32) < view.lens_cos() {
            return None;
        }
        let d = self.b.depth([ray[0] as f32, ray[1] as f32, ray[2] as f32])? as f64;
        ((d - dist).abs() <= VISIBLE_REL * dist + VISIBLE_ABS_M).then_some(q)
    }

    /// The counterpart in B of pixel `x_a` of A: where B sees the surface point that `x_a` shows
    /// (`X_b = R·X_a + t`, `π_B(X_b)`), when B sees it; `None` for the sky, outside either lens or
    /// image, or occluded in B.
    pub fn counterpart(&self, x_a: [f64; 2]) -> Option<[f64; 2]> {
        let x = self.point(false, x_a)?;
        self.seen_from_b(&(self.pair.rotation * x + self.pair.translation))
    }

    /// Share of A's lens pixels, on a grid of `step` px, whose counterpart B sees.
    pub fn covisible(&self, step: u32) -> f64 {
        let [w, h] = self.pair.a.camera.size();
        let (mut lens, mut seen) = (0usize, 0usize);
        for y in (step / 2..h).step_by(step as usize) {
            for x in (step / 2..w).step_by(step as usize) {
                let px = [x as f64, y as f64];
                if self.pair.a.ray(px).is_none() {
                    continue;
                }
                lens += 1;
                seen += self.counterpart(px).is_some() as usize;
            }
        }
        if lens == 0 {
            0.0
        } else {
            seen as f64 / lens as f64
        }
    }
}

/// A pose-pair set on disk, read.
pub struct PosePairSet {
    pub root: PathBuf,
    /// Its name in reports ([`NAME`]).
    pub name: String,
    /// The pairs: motion pairs first, then rig pairs.
    pub pairs: Vec<PosePair>,
    /// The test split's photographs the scenes are textured with.
    pub photos: Vec<PhotoRecord>,
    /// The SHA-256 of `pairs.json` (pins every scene, pose and camera).
    pub manifest_sha256: String,
    /// Pairs of each kind in the set (more than `pairs` holds when fewer were asked for).
    pub available: BTreeMap<PairKind, usize>,
}

impl PosePairSet {
    /// Read the set in `root`.
    pub fn open(root: &Path) -> Result<PosePairSet> {
        let path = root.join(MANIFEST);
        let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
        let m: Manifest =
            serde_json::from_slice(&bytes).with_context(|| format!("parsing {}", path.display()))?;
        let mut cameras = BTreeMap::new();
        for (name, doc) in &m.cameras {
            let cam = fisheye_camera::io::camera_from_json(doc)
                .with_context(|| format!("camera {name} of {}", path.display()))?;
            let lens = m.lens_theta_deg.get(name).copied().flatten().map(f64::to_radians);
            cameras.insert(name.clone(), (Arc::new(cam), lens));
        }
        let images = root.join("images");
        let view = |v: &ViewRecord, scene: &Scene| -> Result<View> {
            let (camera, lens_theta) = cameras
                .get(&v.camera)
                .with_context(|| format!("{}: no camera {}", path.display(), v.camera))?;
            Ok(View {
                camera: camera.clone(),
                lens_theta: *lens_theta,
                image: images.join(&v.image),
                params: SceneParams {
                    scene: scene.clone(),
                    rotation: v.rotation,
                    centre: v.centre,
                    exposure: v.exposure,
                    noise_seed: v.noise_seed,
                },
            })
        };
        let pairs = m
            .pairs
            .iter()
            .map(|p| {
                Ok(PosePair {
                    name: p.name.clone(),
                    kind: p.kind,
                    scene_seed: p.scene_seed,
                    a: view(&p.a, &p.scene)?,
                    b: view(&p.b, &p.scene)?,
                    rotation: Matrix3::from_fn(|i, j| p.rotation[i][j]),
                    translation: Vector3::from(p.translation),
                    covisible: p.covisible,
                    photos: p
                        .photos
                        .iter()
                        .map(|&i| {
                            let photo = m.photos.get(i).with_context(|| {
                                format!(
                                    "{}: pair {} names photograph {i} of {}",
                                    path.display(),
                                    p.name,
                                    m.photos.len()
                                )
                            })?;
                            Ok(photo.sha256.chars().take(12).collect())
                        })
                        .collect::<Result<_>>()?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(PosePairSet {
            root: root.to_path_buf(),
            name: m.name,
            pairs,
            photos: m.photos,
            manifest_sha256: photos::sha256_hex(&bytes),
            available: BTreeMap::from([(PairKind::Motion, m.motion), (PairKind::Rig, m.rig)]),
        })
    }

    /// The first `motion` motion pairs and the first `rig` rig pairs.
    fn truncated(mut self, motion: usize, rig: usize) -> Self {
        let mut seen = BTreeMap::<PairKind, usize>::new();
        self.pairs.retain(|p| {
            let n = seen.entry(p.kind).or_default();
            *n += 1;
            *n <= if p.kind == PairKind::Motion { motion } else { rig }
        });
        self
    }
}

/// Where the default pose pairs live: `<cache>/pose-pairs`.
pub fn default_root() -> PathBuf {
    crate::env::cache_dir().join("pose-pairs")
}

/// What a build of `cfg` starts from.
struct Inputs {
    found: photos::FoundPhotos,
    /// The test split's photographs.
    test: Vec<PhotoRecord>,
    base: Option<FisheyeCamera>,
    /// The marker's `inputs`: everything but the counts.
    want: Value,
}

impl Inputs {
    fn of(cfg: &PosePairConfig) -> Result<Self> {
        cfg.validate()?;
        let found = photos::find(&cfg.set.photos, cfg.set.test_fraction, cfg.set.validation_fraction)?;
        let test: Vec<PhotoRecord> =
            found.records.iter().filter(|r| r.split == Split::Test).cloned().collect();
        let base = load_base_camera(&cfg.set)?;
        let camera = match &base {
            Some(cam) => fisheye_camera::io::camera_to_json(cam, &Default::default())?,
            None => Value::from("the RobotCar-layout sample camera"),
        };
        let want = json!({
            "builder_version": BUILDER_VERSION,
            "seed": cfg.set.seed,
            "side": cfg.side,
            "camera": camera,
            "procedural_textures": cfg.set.procedural_textures,
            "photos": test.iter().map(|r| &r.sha256).collect::<Vec<_>>(),
        });
        Ok(Inputs { found, test, base, want })
    }
}

fn read_marker(root: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(root.join(MARKER)).ok()?).ok()
}

/// Whether the set at `root` was built from `want` with at least `cfg`'s pairs of each kind.
fn covers(root: &Path, want: &Value, cfg: &PosePairConfig) -> bool {
    read_marker(root).is_some_and(|m| {
        m["inputs"] == *want
            && m["motion"].as_u64().is_some_and(|n| n as usize >= cfg.motion)
            && m["rig"].as_u64().is_some_and(|n| n as usize >= cfg.rig)
    })
}

/// Make sure `root` holds the pairs of `cfg`: reuse it when it was built from the same inputs with at
/// least as many pairs of each kind (its first pairs are then the ones asked for), else build it
/// (all or nothing). Returns the set cut to `cfg`'s counts.
pub fn ensure(root: &Path, cfg: &PosePairConfig) -> Result<(PosePairSet, Outcome)> {
    let inputs = Inputs::of(cfg)?;
    let outcome = if covers(root, &inputs.want, cfg) {
        Outcome::Reused
    } else {
        for n in &inputs.found.notes {
            eprintln!("pose pairs: {n}");
        }
        build_with(root, cfg, &inputs)?;
        Outcome::Built
    };
    Ok((PosePairSet::open(root)?.truncated(cfg.motion, cfg.rig), outcome))
}

/// The cameras of a build, each with its lens limit, and the rig's mount.
struct Rig {
    main: (FisheyeCamera, Option<f64>),
    second: (FisheyeCamera, Option<f64>),
    mount: (Matrix3<f64>, Vector3<f64>),
}

/// The textures the pairs of `cfg` are rendered with — the test split's photographs, then its
/// procedural textures — and their pool; with the descriptions of the procedural ones.
fn load_textures(
    cfg: &PosePairConfig,
    test: &[PhotoRecord],
) -> Result<(Vec<Texture>, TexturePool, Vec<Value>)> {
    let loaded = photos::load(test)?;
    let procedural = procedural_textures(&cfg.set, Split::Test);
    let textures: Vec<Texture> = loaded
        .par_iter()
        .map(|p| Texture::new(&p.image))
        .chain(procedural.par_iter().map(|(_, img)| Texture::new(img)))
        .collect();
    let pool = TexturePool { photos: loaded.len(), procedural: procedural.len() };
    Ok((textures, pool, procedural.into_iter().map(|(v, _)| v).collect()))
}

/// The textures of `cfg`'s pairs (the photographs found now, as a build would find them): to render
/// a pair's views again, e.g. with another exposure or with [`scene::render_with_depth`].
pub fn textures(cfg: &PosePairConfig) -> Result<(Vec<Texture>, TexturePool)> {
    let inputs = Inputs::of(cfg)?;
    let (textures, pool, _) = load_textures(cfg, &inputs.test)?;
    Ok((textures, pool))
}

fn build_with(root: &Path, cfg: &PosePairConfig, inputs: &Inputs) -> Result<()> {
    let t0 = Instant::now();
    let (textures, pool, procedural) = load_textures(cfg, &inputs.test)?;
    let rig = Rig {
        main: camera_at(inputs.base.as_ref(), cfg.side)?,
        second: (rig_camera(cfg.side)?, Some(RIG_LENS_THETA_DEG.to_radians())),
        mount: rig_mount(),
    };
    let grids = [RayGrid::new(&rig.main.0, rig.main.1), RayGrid::new(&rig.second.0, rig.second.1)];
    let jobs: Vec<(PairKind, usize)> =
        PairKind::ALL.iter().flat_map(|&k| (0..cfg.count(k)).map(move |i| (k, i))).collect();
    let fill = |tmp: &Path| -> Result<()> {
        let images = tmp.join("images");
        std::fs::create_dir_all(&images).with_context(|| format!("creating {}", images.display()))?;
        let records: Vec<PairRecord> = jobs
            .par_iter()
            .map(|&(kind, i)| {
                let (record, [a, b]) = make_pair(cfg, kind, i, &pool, &textures, &rig, &grids)?;
                write_png_plain(&images.join(&record.a.image), &a)?;
                write_png_plain(&images.join(&record.b.image), &b)?;
                Ok(record)
            })
            .collect::<Result<_>>()?;
        let camera_json = |c: &FisheyeCamera| fisheye_camera::io::camera_to_json(c, &Default::default());
        let manifest = Manifest {
            name: NAME.into(),
            builder_version: BUILDER_VERSION,
            seed: cfg.set.seed,
            side: cfg.side,
            motion: cfg.motion,
            rig: cfg.rig,
            cameras: BTreeMap::from([
                ("main".to_string(), camera_json(&rig.main.0)?),
                ("rig".to_string(), camera_json(&rig.second.0)?),
            ]),
            lens_theta_deg: BTreeMap::from([
                ("main".to_string(), rig.main.1.map(f64::to_degrees)),
                ("rig".to_string(), rig.second.1.map(f64::to_degrees)),
            ]),
            rig_mount: json!({
                "rotation": rows(&rig.mount.0),
                "centre_m": [rig.mount.1[0], rig.mount.1[1], rig.mount.1[2]],
                "yaw_deg": RIG_YAW_DEG,
                "pitch_down_deg": RIG_PITCH_DEG,
                "meaning": "X_main = rotation · X_rig + centre_m",
            }),
            photos: inputs.test.clone(),
            procedural_textures: procedural.clone(),
            pairs: records,
        };
        let mut text = serde_json::to_string_pretty(&manifest)?;
        text.push('\n');
        atomic_file::write_bytes(&tmp.join(MANIFEST), text.as_bytes())?;
        let marker = json!({"inputs": inputs.want, "motion": cfg.motion, "rig": cfg.rig});
        let mut text = serde_json::to_string_pretty(&marker)?;
        text.push('\n');
        atomic_file::write_bytes(&tmp.join(MARKER), text.as_bytes())
    };
    atomic_file::replace_dir_unless(root, MARKER, fill, |dest| covers(dest, &inputs.want, cfg))
        .with_context(|| format!("building the pose pairs in {}", root.display()))?;
    eprintln!(
        "pose pairs: {} motion and {} rig pairs at {}² in {:.1} s ({} test photographs, {} procedural textures) in {}",
        cfg.motion,
        cfg.rig,
        cfg.side,
        t0.elapsed().as_secs_f64(),
        pool.photos,
        pool.procedural,
        root.display()
    );
    Ok(())
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

fn f32_rows(m: &Matrix3<f64>) -> [[f32; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)] as f32))
}

/// The scene seed of attempt `attempt` of pair `i` of `kind`.
fn pair_seed(set_seed: u64, kind: PairKind, i: usize, attempt: u64) -> u64 {
    let stream = warp_lut::derive_seed(warp_lut::derive_seed(set_seed, Split::Test.stream()), kind.stream());
    warp_lut::derive_seed(stream, ((i as u64) << 8) | attempt)
}

/// Pair `i` of `kind`: the first attempt whose second pose is in free space and sees enough.
#[allow(clippy::too_many_arguments)]
fn make_pair(
    cfg: &PosePairConfig,
    kind: PairKind,
    i: usize,
    pool: &TexturePool,
    textures: &[Texture],
    rig: &Rig,
    grids: &[RayGrid; 2],
) -> Result<(PairRecord, [image::GrayImage; 2])> {
    let name = format!("{}-{i:03}", kind.as_str());
    for attempt in 0..ATTEMPTS {
        let seed = pair_seed(cfg.set.seed, kind, i, attempt);
        let a = SceneParams::random(seed, pool, textures);
        let mut rng = ChaCha8Rng::seed_from_u64(warp_lut::derive_seed(seed, 1));
        let pose_a = {
            let p = a.pose();
            (p.rotation, p.centre)
        };
        let (pose_b, b_camera) = match kind {
            PairKind::Motion => (motion_pose(&mut rng, &pose_a), &rig.main),
            PairKind::Rig => ((pose_a.0 * rig.mount.0, pose_a.0 * rig.mount.1 + pose_a.1), &rig.second),
        };
        let mut b = a.clone();
        b.rotation = f32_rows(&pose_b.0);
        b.centre = [pose_b.1[0] as f32, pose_b.1[1] as f32, pose_b.1[2] as f32];
        b.exposure = second_exposure(&mut rng, &a.exposure, kind);
        b.noise_seed = rng.random();
        if !free_path(&a, &b) {
            continue;
        }
        let view =
            |params: &SceneParams, (camera, lens): &(FisheyeCamera, Option<f64>), image: String| View {
                camera: Arc::new(camera.clone()),
                lens_theta: *lens,
                image: PathBuf::from(image),
                params: params.clone(),
            };
        let (va, vb) =
            (view(&a, &rig.main, format!("{name}-a.png")), view(&b, b_camera, format!("{name}-b.png")));
        // the relative pose from the f32 poses the renderer uses
        let (r, t) = relative_pose(&va.pose(), &vb.pose());
        let pair = PosePair {
            name: name.clone(),
            kind,
            scene_seed: seed,
            a: va,
            b: vb,
            rotation: r,
            translation: t,
            covisible: 0.0,
            photos: vec![],
        };
        let covisible = pair.ground_truth().covisible((cfg.side / 64).max(1));
        if covisible < MIN_COVISIBLE {
            continue;
        }
        let grid_b = &grids[(kind == PairKind::Rig) as usize];
        let img_a = scene::render(&a, textures, &grids[0], PixelFormat::Grey);
        let img_b = scene::render(&b, textures, grid_b, PixelFormat::Grey);
        let record_view = |v: &View, params: &SceneParams, camera: &str| ViewRecord {
            image: v.image.display().to_string(),
            camera: camera.into(),
            rotation: params.rotation,
            centre: params.centre,
            exposure: params.exposure,
            noise_seed: params.noise_seed,
        };
        let record = PairRecord {
            name: name.clone(),
            kind,
            scene_seed: seed,
            rotation: rows(&r),
            translation: [t[0], t[1], t[2]],
            baseline_m: t.norm(),
            rotation_deg: rotation_angle_deg(&r),
            covisible,
            photos: a.textures_used().into_iter().filter(|&k| k < pool.photos).collect(),
            a: record_view(&pair.a, &a, "main"),
            b: record_view(&pair.b, &b, if kind == PairKind::Rig { "rig" } else { "main" }),
            scene: a.scene.clone(),
        };
        return Ok((record, [img_a, img_b]));
    }
    bail!(
        "pose pairs: none of {ATTEMPTS} scenes gave {name} a second pose in free space that sees at least {:.0} % \
         of the first view",
        100.0 * MIN_COVISIBLE
    )
}

/// The angle of a rotation matrix, degrees (`metrics` is no dependency of this crate).
fn rotation_angle_deg(r: &Matrix3<f64>) -> f64 {
    ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
}

/// A motion of the first pose (module documentation).
fn motion_pose(rng: &mut ChaCha8Rng, a: &(Matrix3<f64>, Vector3<f64>)) -> (Matrix3<f64>, Vector3<f64>) {
    let baseline = rng.random_range(BASELINE_M[0]..BASELINE_M[1]);
    let azimuth = rng.random_range(0.0..std::f64::consts::TAU);
    let climb = rng.random_range(-MAX_CLIMB..MAX_CLIMB);
    let dir = Vector3::new(azimuth.cos(), climb, azimuth.sin()).normalize();
    let centre = a.1 + dir * baseline;
    loop {
        let deg = |rng: &mut ChaCha8Rng, m: f64| rng.random_range(-m..m).to_radians();
        let (yaw, pitch, roll) = (deg(rng, 30.0), deg(rng, 12.0), deg(rng, 6.0));
        let r = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw).into_inner()
            * a.0
            * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch).into_inner()
            * Rotation3::from_axis_angle(&Vector3::z_axis(), roll).into_inner();
        if rotation_angle_deg(&(r.transpose() * a.0)) <= MAX_ROTATION_DEG {
            return (r, centre);
        }
    }
}

/// The second view's photometry: the same light and tone, another gain (±10 % for a motion; a
/// camera of its own on a rig: ±20 %, its own vignetting and white balance), new sensor noise.
fn second_exposure(rng: &mut ChaCha8Rng, a: &Exposure, kind: PairKind) -> Exposure {
    let mut e = *a;
    match kind {
        PairKind::Motion => e.gain *= rng.random_range(0.9..1.1),
        PairKind::Rig => {
            e.gain *= rng.random_range(0.8..1.2);
            e.vignette = rng.random_range(0.0..0.6);
            e.white_balance = [rng.random_range(0.85..1.15), 1.0, rng.random_range(0.85..1.15)];
        }
    }
    e
}

/// Whether B's centre is in the free space A is in: the path from A's centre is clear to
/// [`CLEARANCE_M`] beyond B, and no surface is within [`CLEARANCE_M`] of B along the world axes.
fn free_path(a: &SceneParams, b: &SceneParams) -> bool {
    let (ca, cb) = (Vector3::from(a.centre).cast::<f64>(), Vector3::from(b.centre).cast::<f64>());
    let step = cb - ca;
    let len = step.norm();
    if len > 0.0 {
        let d = step / len;
        let ahead = DepthTracer::new(a).depth_world([d[0] as f32, d[1] as f32, d[2] as f32]);
        if ahead.is_some_and(|t| (t as f64) < len + CLEARANCE_M) {
            return false;
        }
    }
    let tb = DepthTracer::new(b);
    let axes = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    axes.iter().all(|&d| tb.depth_world(d).is_none_or(|t| (t as f64) >= CLEARANCE_M))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_relative_pose_maps_a_world_point_between_the_frames() {
        let ra = Rotation3::from_euler_angles(0.1, -0.4, 0.2).into_inner();
        let rb = Rotation3::from_euler_angles(-0.2, 0.3, 0.05).into_inner();
        let (ca, cb) = (Vector3::new(1.0, -0.5, 2.0), Vector3::new(2.2, -0.4, 1.1));
        let w = Vector3::new(5.0, 1.0, -3.0);
        let (xa, xb) = (ra.transpose() * (w - ca), rb.transpose() * (w - cb));
        let (r, t) = relative_pose(&(ra, ca), &(rb, cb));
        assert!((r * xa + t - xb).norm() < 1e-12);
        // the rig mount: its centre in A's frame is B's centre, its axes B's axes
        let (m, c) = rig_mount();
        let (r, t) = relative_pose(&(Matrix3::identity(), Vector3::zeros()), &(m, c));
        assert!((r * c + t).norm() < 1e-12, "B's centre is B's origin");
        assert!((r * (m * Vector3::z()) - Vector3::z()).norm() < 1e-12, "B's axis is B's z");
        assert!((m * Vector3::z())[0] > 0.9, "B looks to the right");
    }

    #[test]
    fn seeds_differ_by_kind_index_and_attempt_and_from_the_test_pictures() {
        let s = |k, i, a| pair_seed(0, k, i, a);
        let all = [
            s(PairKind::Motion, 0, 0),
            s(PairKind::Motion, 1, 0),
            s(PairKind::Motion, 0, 1),
            s(PairKind::Rig, 0, 0),
            super::super::scene_seed(0, Split::Test, 0),
        ];
        for i in 0..all.len() {
            for j in 0..i {
                assert_ne!(all[i], all[j]);
            }
        }
    }

    #[test]
    fn the_rig_camera_is_a_fisheye_of_the_asked_side() {
        let cam = rig_camera(512).unwrap();
        assert_eq!(cam.size(), [512, 512]);
        assert!(cam.theta_max() > RIG_LENS_THETA_DEG.to_radians());
        let edge = cam.project([1.0, 0.0, -0.05]).unwrap();
        assert!(inside_image(edge, [512, 512]), "a ray beyond 90° is inside the image: {edge:?}");
    }
}
