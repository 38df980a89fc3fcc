//! Random 3-D scenes ray-cast through a fisheye camera: a ground plane, walls, boxes and street
//! canyons carrying photographs and procedural textures, under a sky, seen from a random pose with
//! a random exposure, white balance, vignetting and sensor noise.
//!
//! World frame as the camera frame at rest (`docs/conventions.md` §1): x right, y down, z forward; lengths in
//! metres. Everything a picture depends on comes from one seed ([`SceneParams::random`]), so a
//! picture is a pure function of (seed, textures, camera); rendering is single-threaded per
//! picture so that many pictures render in parallel without any shared state.

use super::render::Pose;
use fisheye_camera::{Camera, FisheyeCamera};
use image::{GrayImage, RgbImage};
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A texture with its mip levels (each half the size of the previous one, 2×2 box averages).
pub struct Texture {
    levels: Vec<Level>,
}

struct Level {
    w: i32,
    h: i32,
    /// 8-bit texels (a quarter of the memory of floats; photographs are many and large).
    px: Vec<[u8; 3]>,
}

impl Texture {
    /// The texture of a picture, with every mip level down to a few pixels.
    pub fn new(img: &RgbImage) -> Texture {
        let (w, h) = img.dimensions();
        let px: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        let mut levels = vec![Level { w: w.max(1) as i32, h: h.max(1) as i32, px }];
        loop {
            let last = levels.last().expect("level 0");
            if last.w < 8 || last.h < 8 {
                break;
            }
            let (nw, nh) = (last.w / 2, last.h / 2);
            let mut px = Vec::with_capacity((nw * nh) as usize);
            for y in 0..nh {
                for x in 0..nw {
                    let at = |dx: i32, dy: i32| last.px[((2 * y + dy) * last.w + 2 * x + dx) as usize];
                    let (a, b, c, d) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
                    px.push(
                        [0, 1, 2]
                            .map(|k| ((a[k] as u16 + b[k] as u16 + c[k] as u16 + d[k] as u16 + 2) / 4) as u8),
                    );
                }
            }
            levels.push(Level { w: nw, h: nh, px });
        }
        Texture { levels }
    }

    /// Size of level 0 `[w, h]`.
    pub fn size(&self) -> [u32; 2] {
        [self.levels[0].w as u32, self.levels[0].h as u32]
    }

    /// Bilinear sample at `(u, v)` in level-0 texels (repeating), on the mip level whose texels are
    /// about `footprint` level-0 texels wide.
    #[inline]
    fn sample(&self, u: f32, v: f32, footprint: f32) -> [f32; 3] {
        let lv = (footprint.max(1.0).log2() as usize).min(self.levels.len() - 1);
        let l = &self.levels[lv];
        let s = 1.0 / (1u32 << lv) as f32;
        let (x, y) = (u * s - 0.5, v * s - 0.5);
        let (xf, yf) = (x.floor(), y.floor());
        let (fx, fy) = (x - xf, y - yf);
        let x0 = (xf as i32).rem_euclid(l.w);
        let y0 = (yf as i32).rem_euclid(l.h);
        let x1 = if x0 + 1 == l.w { 0 } else { x0 + 1 };
        let y1 = if y0 + 1 == l.h { 0 } else { y0 + 1 };
        let (r0, r1) = ((y0 * l.w) as usize, (y1 * l.w) as usize);
        let f = |p: [u8; 3]| p.map(|v| v as f32);
        let (a, b, c, d) = (
            f(l.px[r0 + x0 as usize]),
            f(l.px[r0 + x1 as usize]),
            f(l.px[r1 + x0 as usize]),
            f(l.px[r1 + x1 as usize]),
        );
        [0, 1, 2].map(|k| (1.0 - fy) * ((1.0 - fx) * a[k] + fx * b[k]) + fy * ((1.0 - fx) * c[k] + fx * d[k]))
    }
}

/// How a face is textured: which texture, how many texels per metre, where it starts, a colour
/// tint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Surface {
    pub texture: usize,
    pub texels_per_m: f32,
    pub offset: [f32; 2],
    pub tint: [f32; 3],
}

/// A box standing upright, turned by `yaw` about the vertical (y) axis. Faces in the order
/// `+x, −x, +y (bottom), −y (top), +z, −z` of the box's own frame. A camera inside sees the inner
/// faces (a room), outside the outer ones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneBox {
    pub centre: [f32; 3],
    pub half: [f32; 3],
    pub yaw: f32,
    pub faces: [Surface; 6],
}

/// Kinds of scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// A street between two rows of buildings, parked boxes at the sides.
    Canyon,
    /// Inside a room or hall with furniture boxes.
    Room,
    /// An open square with free-standing buildings and walls.
    Plaza,
}

/// A scene: what is where, the light and the sky.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub kind: SceneKind,
    /// The ground plane `y = ground_y` and its surface.
    pub ground: Option<(f32, Surface)>,
    pub boxes: Vec<SceneBox>,
    /// Unit vector towards the sun (y < 0: above).
    pub sun: [f32; 3],
    /// Share of light that does not depend on the face's orientation.
    pub ambient: f32,
    /// Sky colours at the horizon and at the zenith (0–255).
    pub sky: [[f32; 3]; 2],
    /// Distance over which haze takes half the contrast away (metres).
    pub haze_m: f32,
}

/// The photometric side of a picture: linear gain, white balance, vignetting (brightness factor
/// `1 − vignette·(θ/θ_edge)²`), a tone gamma, and sensor noise with standard deviation
/// `√(read² + shot·value)` grey levels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exposure {
    pub gain: f32,
    pub white_balance: [f32; 3],
    pub vignette: f32,
    pub gamma: f32,
    pub read_noise: f32,
    pub shot_noise: f32,
}

/// Everything one picture is made of.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneParams {
    pub scene: Scene,
    /// World point `X = rotation · X_cam + centre`.
    pub rotation: [[f32; 3]; 3],
    pub centre: [f32; 3],
    pub exposure: Exposure,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
}

/// The rays of a camera's pixels, computed once per camera and shared by every picture.
pub struct RayGrid {
    size: [u32; 2],
    /// Unit rays, NaN where the pixel is outside the lens or the model.
    rays: Vec<[f32; 3]>,
    /// Angle between a pixel's ray and its neighbour's (radians): the pixel's angular size.
    spread: Vec<f32>,
    /// `(θ/θ_edge)²` for the vignetting.
    theta2: Vec<f32>,
}

impl RayGrid {
    /// The rays of `camera`; pixels further than `lens_theta` from the axis (when given) are dark,
    /// as outside the image circle of a real fisheye lens.
    pub fn new(camera: &FisheyeCamera, lens_theta: Option<f64>) -> RayGrid {
        let [w, h] = camera.size();
        let mut rays = camera.unproject_grid();
        let limit = lens_theta.unwrap_or(std::f64::consts::PI).min(camera.theta_max()) as f32;
        let cos_limit = limit.cos();
        for r in rays.iter_mut() {
            if !(r[2] >= cos_limit) {
                *r = [f32::NAN; 3];
            }
        }
        let idx = |x: u32, y: u32| (y * w + x) as usize;
        let mut spread = vec![0f32; rays.len()];
        let mut theta2 = vec![0f32; rays.len()];
        for y in 0..h {
            for x in 0..w {
                let r = rays[idx(x, y)];
                if r[0].is_nan() {
                    continue;
                }
                let n = if x + 1 < w { rays[idx(x + 1, y)] } else { rays[idx(x.saturating_sub(1), y)] };
                let d = if n[0].is_nan() {
                    0.0
                } else {
                    (0..3).map(|k| (r[k] - n[k]).powi(2)).sum::<f32>().sqrt()
                };
                spread[idx(x, y)] = d.max(1e-4);
                let t = r[2].clamp(-1.0, 1.0).acos() / limit;
                theta2[idx(x, y)] = t * t;
            }
        }
        // Dark edge pixels take their neighbour's spread (unknown spread only where both are dark).
        RayGrid { size: [w, h], rays, spread, theta2 }
    }

    pub fn size(&self) -> [u32; 2] {
        self.size
    }
}

/// Split-mix hash of `(seed, i)`: the noise of pixel `i`, the same whatever thread renders it.
#[inline]
fn mix(seed: u64, i: u64) -> u64 {
    let mut z = seed ^ i.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// An approximately standard normal number from 64 random bits (sum of four uniforms, scaled).
#[inline]
fn normal(bits: u64) -> f32 {
    let s: u32 = (0..4).map(|k| ((bits >> (16 * k)) & 0xffff) as u32).sum();
    (s as f32 / 65535.0 - 2.0) * 3f32.sqrt()
}

struct Prepared<'a> {
    params: &'a SceneParams,
    /// (box index, cos yaw, sin yaw, least distance from the camera centre), nearest first: a ray
    /// stops looking once the next box cannot be nearer than what it already hit.
    order: Vec<(usize, f32, f32, f32)>,
}

impl<'a> Prepared<'a> {
    fn new(params: &'a SceneParams) -> Self {
        let o = params.centre;
        let mut order: Vec<(usize, f32, f32, f32)> = params
            .scene
            .boxes
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let d = (0..3).map(|k| (b.centre[k] - o[k]).powi(2)).sum::<f32>().sqrt();
                let r = (0..3).map(|k| b.half[k].powi(2)).sum::<f32>().sqrt();
                (i, b.yaw.cos(), b.yaw.sin(), (d - r).max(0.0))
            })
            .collect();
        order.sort_by(|a, b| a.3.total_cmp(&b.3));
        Prepared { params, order }
    }

    /// The first surface along world ray `d` (unit) from `o`: its distance (metres; `∞` for the
    /// sky) and what shading it needs. `o` must be the picture's camera centre: the boxes are
    /// visited in their order of distance from it.
    #[inline]
    fn nearest(&self, o: [f32; 3], d: [f32; 3]) -> (f32, Option<Hit>) {
        let s = &self.params.scene;
        let mut best_t = f32::INFINITY;
        let mut hit: Option<Hit> = None;
        if let Some((gy, surf)) = s.ground {
            if d[1] > 1e-6 {
                let t = (gy - o[1]) / d[1];
                if t > 0.0 {
                    best_t = t;
                    hit = Some(Hit {
                        surface: surf,
                        u: o[0] + t * d[0],
                        v: o[2] + t * d[2],
                        cos: d[1],
                        normal: [0.0, -1.0, 0.0],
                    });
                }
            }
        }
        for &(bi, c, sn, least) in &self.order {
            if least >= best_t {
                break;
            }
            let b = &s.boxes[bi];
            let rel = [o[0] - b.centre[0], o[1] - b.centre[1], o[2] - b.centre[2]];
            // Into the box frame (rotation by −yaw about y).
            let lo = [c * rel[0] - sn * rel[2], rel[1], sn * rel[0] + c * rel[2]];
            let ld = [c * d[0] - sn * d[2], d[1], sn * d[0] + c * d[2]];
            let (mut t_in, mut f_in, mut t_out, mut f_out) =
                (f32::NEG_INFINITY, 0usize, f32::INFINITY, 0usize);
            let mut miss = false;
            for a in 0..3 {
                let h = b.half[a];
                if ld[a].abs() < 1e-9 {
                    if lo[a].abs() > h {
                        miss = true;
                        break;
                    }
                    continue;
                }
                let inv = 1.0 / ld[a];
                let (t1, t2) = ((-h - lo[a]) * inv, (h - lo[a]) * inv);
                let (near, far) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
                let (fin, fout) = if ld[a] < 0.0 { (2 * a, 2 * a + 1) } else { (2 * a + 1, 2 * a) };
                if near > t_in {
                    t_in = near;
                    f_in = fin;
                }
                if far < t_out {
                    t_out = far;
                    f_out = fout;
                }
            }
            if miss || t_in > t_out || t_out <= 1e-4 {
                continue;
            }
            let (t, face) = if t_in > 1e-4 { (t_in, f_in) } else { (t_out, f_out) };
            if t >= best_t {
                continue;
            }
            best_t = t;
            let p = [lo[0] + t * ld[0], lo[1] + t * ld[1], lo[2] + t * ld[2]];
            let axis = face / 2;
            let (u, v) = match axis {
                0 => (p[2], p[1]),
                1 => (p[0], p[2]),
                _ => (p[0], p[1]),
            };
            // Face normal in the box frame, then in the world; the visible side faces the ray.
            let sign = if face % 2 == 0 { 1.0 } else { -1.0 };
            let mut nl = [0.0f32; 3];
            nl[axis] = sign;
            let nw = [c * nl[0] + sn * nl[2], nl[1], -sn * nl[0] + c * nl[2]];
            let cos = nw[0] * d[0] + nw[1] * d[1] + nw[2] * d[2];
            let vis = if cos > 0.0 { nw.map(|x| -x) } else { nw };
            hit = Some(Hit { surface: b.faces[face], u, v, cos: cos.abs(), normal: vis });
        }
        (best_t, hit)
    }

    /// Colour (0–255, linear light) seen along world ray `d` from `o` (the camera centre), and the
    /// distance to the surface it comes from (`∞` for the sky); `spread` is the pixel's angle.
    #[inline]
    fn trace(&self, o: [f32; 3], d: [f32; 3], spread: f32, textures: &[Texture]) -> ([f32; 3], f32) {
        let s = &self.params.scene;
        let (best_t, hit) = self.nearest(o, d);
        let sky = || {
            let up = (-d[1]).clamp(0.0, 1.0).sqrt();
            let [hz, zn] = s.sky;
            let sun_dot = (d[0] * s.sun[0] + d[1] * s.sun[1] + d[2] * s.sun[2]).max(0.0);
            let glow = 90.0 * sun_dot.powi(32);
            [0, 1, 2].map(|k| hz[k] + (zn[k] - hz[k]) * up + glow)
        };
        let Some(Hit { surface: surf, u, v, cos, normal: n }) = hit else { return (sky(), best_t) };
        let tex = &textures[surf.texture.min(textures.len() - 1)];
        let footprint = best_t * spread / cos.max(0.15) * surf.texels_per_m;
        let c = tex.sample(
            u * surf.texels_per_m + surf.offset[0],
            v * surf.texels_per_m + surf.offset[1],
            footprint,
        );
        let lambert = (n[0] * s.sun[0] + n[1] * s.sun[1] + n[2] * s.sun[2]).max(0.0);
        let light = s.ambient + (1.0 - s.ambient) * lambert * 1.3;
        let haze = (-best_t / s.haze_m).exp2();
        let hz = s.sky[0];
        ([0, 1, 2].map(|k| c[k] * surf.tint[k] * light * haze + hz[k] * (1.0 - haze)), best_t)
    }
}

/// What the first surface along a ray is: its picture, texture coordinates (metres along the face),
/// `|cos|` of the incidence and the normal of its visible side.
#[derive(Clone, Copy)]
struct Hit {
    surface: Surface,
    u: f32,
    v: f32,
    cos: f32,
    normal: [f32; 3],
}

/// What a rendered picture holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PixelFormat {
    /// 8-bit grey (`0.299 R + 0.587 G + 0.114 B`).
    Grey,
    /// 8-bit raw RGGB Bayer mosaic (RobotCar mono cameras): noise is added to the raw samples.
    BayerRggb,
}

/// Render `params` through `grid` (pixels outside the lens are 0). Single-threaded.
pub fn render(params: &SceneParams, textures: &[Texture], grid: &RayGrid, format: PixelFormat) -> GrayImage {
    render_into(params, textures, grid, format, None)
}

/// [`render`], and the depth of every pixel: the distance in metres from the camera centre along
/// the pixel's unit ray to the surface it shows (so a point of the camera frame is `depth · ray`),
/// row-major `i = row·W + col`; NaN where the ray meets the sky or the pixel is outside the lens.
pub fn render_with_depth(
    params: &SceneParams,
    textures: &[Texture],
    grid: &RayGrid,
    format: PixelFormat,
) -> (GrayImage, Vec<f32>) {
    let mut depth = vec![f32::NAN; grid.rays.len()];
    let img = render_into(params, textures, grid, format, Some(&mut depth));
    (img, depth)
}

fn render_into(
    params: &SceneParams,
    textures: &[Texture],
    grid: &RayGrid,
    format: PixelFormat,
    mut depth: Option<&mut [f32]>,
) -> GrayImage {
    assert!(!textures.is_empty(), "render: no textures");
    let [w, h] = grid.size;
    let prepared = Prepared::new(params);
    let r = params.rotation;
    let o = params.centre;
    let e = params.exposure;
    let inv_gamma = 1.0 / e.gamma;
    let tone: Vec<f32> = (0..=1024).map(|j| 255.0 * (j as f32 / 510.0).powf(inv_gamma)).collect();
    let mut out = GrayImage::new(w, h);
    for (i, px) in out.as_mut().iter_mut().enumerate() {
        let ray = grid.rays[i];
        if ray[0].is_nan() {
            continue;
        }
        let d = [
            r[0][0] * ray[0] + r[0][1] * ray[1] + r[0][2] * ray[2],
            r[1][0] * ray[0] + r[1][1] * ray[1] + r[1][2] * ray[2],
            r[2][0] * ray[0] + r[2][1] * ray[1] + r[2][2] * ray[2],
        ];
        let (c, t) = prepared.trace(o, d, grid.spread[i], textures);
        if let Some(depth) = depth.as_deref_mut() {
            depth[i] = if t.is_finite() { t } else { f32::NAN };
        }
        let g = e.gain * (1.0 - e.vignette * grid.theta2[i]).max(0.0);
        let lin = match format {
            PixelFormat::Grey => {
                (0.299 * c[0] * e.white_balance[0]
                    + 0.587 * c[1] * e.white_balance[1]
                    + 0.114 * c[2] * e.white_balance[2])
                    * g
            }
            PixelFormat::BayerRggb => {
                let (x, y) = (i as u32 % w, i as u32 / w);
                let k = crate::bayer::rggb_channel(x, y);
                c[k] * e.white_balance[k] * g
            }
        };
        // Tone curve on [0, 255] (tabulated every half level; beyond 512 the output saturates),
        // then sensor noise.
        let x = (lin.max(0.0) * 2.0).min(1023.0);
        let j = x as usize;
        let v = tone[j] + (x - j as f32) * (tone[j + 1] - tone[j]);
        let sigma = (e.read_noise * e.read_noise + e.shot_noise * v).sqrt();
        let v = v + sigma * normal(mix(params.noise_seed, i as u64));
        *px = (v + 0.5).floor().clamp(0.0, 255.0) as u8;
    }
    out
}

/// The depth map of [`render_with_depth`] alone, from the geometry (no textures, no shading): the
/// same values, for ground truth without the pictures. Single-threaded.
pub fn depth_map(params: &SceneParams, grid: &RayGrid) -> Vec<f32> {
    let tracer = DepthTracer::new(params);
    grid.rays
        .iter()
        .map(|ray| if ray[0].is_nan() { f32::NAN } else { tracer.depth(*ray).unwrap_or(f32::NAN) })
        .collect()
}

/// The geometry of one picture seen from its camera centre: the distance along any ray to the first
/// surface, exactly as [`render_with_depth`] measures it (the same intersection code), for ground
/// truth at any point — a keypoint between pixel centres, a ray of another camera.
pub struct DepthTracer<'a> {
    prepared: Prepared<'a>,
}

impl<'a> DepthTracer<'a> {
    /// The tracer of `params` from its camera centre `params.centre`.
    pub fn new(params: &'a SceneParams) -> Self {
        DepthTracer { prepared: Prepared::new(params) }
    }

    /// Distance in metres from the camera centre along the unit *world* direction `d` to the first
    /// surface; `None` for the sky.
    pub fn depth_world(&self, d: [f32; 3]) -> Option<f32> {
        let t = self.prepared.nearest(self.prepared.params.centre, d).0;
        t.is_finite().then_some(t)
    }

    /// The same along the unit ray `ray` of the camera frame (turned into the world by the
    /// picture's rotation).
    pub fn depth(&self, ray: [f32; 3]) -> Option<f32> {
        let r = self.prepared.params.rotation;
        self.depth_world(std::array::from_fn(|i| r[i][0] * ray[0] + r[i][1] * ray[1] + r[i][2] * ray[2]))
    }
}

/// How the random scenes are drawn: textures `0..photos` are photographs, the rest procedural.
#[derive(Clone, Copy, Debug)]
pub struct TexturePool {
    pub photos: usize,
    pub procedural: usize,
}

impl TexturePool {
    fn pick(&self, rng: &mut ChaCha8Rng) -> usize {
        let n = self.photos + self.procedural;
        if self.photos > 0 && (self.procedural == 0 || rng.random_bool(0.65)) {
            rng.random_range(0..self.photos)
        } else if self.procedural > 0 {
            self.photos + rng.random_range(0..self.procedural)
        } else {
            rng.random_range(0..n.max(1))
        }
    }
}

fn surface(rng: &mut ChaCha8Rng, pool: &TexturePool, textures: &[Texture], metres: f32) -> Surface {
    let texture = pool.pick(rng);
    // The texture spans `metres`-ish metres along its longer side (a photograph on a facade, a
    // ground texture tiled every few metres).
    let side = textures.get(texture).map(|t| t.size()[0].max(t.size()[1])).unwrap_or(256) as f32;
    let span = metres * rng.random_range(0.6..1.6);
    let tint_base: f32 = rng.random_range(0.8..1.1);
    Surface {
        texture,
        texels_per_m: side / span,
        offset: [rng.random_range(0.0..side), rng.random_range(0.0..side)],
        tint: [0, 1, 2].map(|_| tint_base * rng.random_range(0.9..1.1)),
    }
}

fn faces(
    rng: &mut ChaCha8Rng,
    pool: &TexturePool,
    textures: &[Texture],
    span: std::ops::Range<f32>,
) -> [Surface; 6] {
    let metres = rng.random_range(span);
    // Usually one texture per box (as a building's facades), sometimes one per face.
    let shared = surface(rng, pool, textures, metres);
    let each = rng.random_bool(0.35);
    std::array::from_fn(|_| if each { surface(rng, pool, textures, metres) } else { shared })
}

fn boxed(centre: [f32; 3], half: [f32; 3], yaw: f32, faces: [Surface; 6]) -> SceneBox {
    SceneBox { centre, half, yaw, faces }
}

impl SceneParams {
    /// A random scene, pose and exposure for `seed`, textured from `pool` (indices into `textures`).
    /// `fov_deg` is the camera's field of view, for the exposure of its edge.
    pub fn random(seed: u64, pool: &TexturePool, textures: &[Texture]) -> SceneParams {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let kind = match rng.random_range(0..10u32) {
            0..=3 => SceneKind::Canyon,
            4..=6 => SceneKind::Plaza,
            _ => SceneKind::Room,
        };
        let eye_h: f32 = rng.random_range(1.0..2.6);
        // Camera at the origin's height 0, ground `eye_h` below (y down).
        let ground_span = rng.random_range(2.0..8.0);
        let ground_surface = surface(&mut rng, pool, textures, ground_span);
        // A room has its own floor (its box's bottom face), not the ground plane.
        let ground = (kind != SceneKind::Room).then_some((eye_h, ground_surface));
        let mut boxes = Vec::new();
        let mut centre = [0.0f32, 0.0, 0.0];
        match kind {
            SceneKind::Canyon => {
                let half_width: f32 = rng.random_range(3.0..9.0);
                for side in [-1.0f32, 1.0] {
                    let mut z = -70.0f32;
                    while z < 70.0 {
                        let len: f32 = rng.random_range(5.0..18.0);
                        let height: f32 = rng.random_range(5.0..25.0);
                        let setback: f32 = rng.random_range(0.0..2.0);
                        let depth = 6.0;
                        let x = side * (half_width + setback + depth);
                        let f = faces(&mut rng, pool, textures, 4.0..12.0);
                        boxes.push(boxed(
                            [x, eye_h - height / 2.0, z + len / 2.0],
                            [depth, height / 2.0, len / 2.0],
                            0.0,
                            f,
                        ));
                        z += len;
                    }
                    // Parked boxes along the kerb.
                    for _ in 0..rng.random_range(1..5) {
                        let z = rng.random_range(-25.0..25.0);
                        let (hw, hh, hl) = (
                            rng.random_range(0.7..1.1),
                            rng.random_range(0.6..1.0),
                            rng.random_range(1.5..2.6),
                        );
                        let x = side * (half_width - hw - rng.random_range(0.1..0.6));
                        let f = faces(&mut rng, pool, textures, 1.5..4.0);
                        boxes.push(boxed([x, eye_h - hh, z], [hw, hh, hl], rng.random_range(-0.1..0.1), f));
                    }
                }
                centre[0] = rng.random_range(-(half_width - 2.0).max(0.5)..(half_width - 2.0).max(0.6));
                centre[2] = rng.random_range(-8.0..8.0);
            }
            SceneKind::Plaza => {
                for _ in 0..rng.random_range(4..11) {
                    let dist: f32 = rng.random_range(4.0..35.0);
                    let ang: f32 = rng.random_range(0.0..std::f32::consts::TAU);
                    let (hx, hz) = (rng.random_range(0.5..8.0), rng.random_range(0.3..8.0));
                    let height: f32 = rng.random_range(1.0..20.0);
                    let f = faces(&mut rng, pool, textures, 2.0..10.0);
                    let c = [dist * ang.cos(), eye_h - height / 2.0, dist * ang.sin()];
                    boxes.push(boxed(
                        c,
                        [hx, height / 2.0, hz],
                        rng.random_range(0.0..std::f32::consts::PI),
                        f,
                    ));
                }
                // Drop boxes that would hold the camera.
                boxes.retain(|b| {
                    let (c, s) = (b.yaw.cos(), b.yaw.sin());
                    let (rx, rz) = (-b.centre[0], -b.centre[2]);
                    let (lx, lz) = (c * rx - s * rz, s * rx + c * rz);
                    lx.abs() > b.half[0] + 0.5 || lz.abs() > b.half[2] + 0.5
                });
            }
            SceneKind::Room => {
                let (hx, hz) = (rng.random_range(3.0..12.0f32), rng.random_range(3.0..15.0f32));
                let height: f32 = rng.random_range(2.6f32..8.0).max(eye_h + 0.5);
                let f = faces(&mut rng, pool, textures, 2.0..6.0);
                let yaw = rng.random_range(0.0..std::f32::consts::PI);
                boxes.push(boxed([0.0, eye_h - height / 2.0, 0.0], [hx, height / 2.0, hz], yaw, f));
                for _ in 0..rng.random_range(2..8) {
                    let (bx, bz) = (rng.random_range(0.2..1.5f32), rng.random_range(0.2..1.5f32));
                    let bh: f32 = rng.random_range(0.3..2.2);
                    let (px, pz) = (rng.random_range(-hx..hx), rng.random_range(-hz..hz));
                    if px.abs() < bx + 0.6 && pz.abs() < bz + 0.6 {
                        continue;
                    }
                    let (c, s) = (yaw.cos(), yaw.sin());
                    let cx = c * px + s * pz;
                    let cz = -s * px + c * pz;
                    let f = faces(&mut rng, pool, textures, 0.8..2.5);
                    boxes.push(boxed(
                        [cx, eye_h - bh / 2.0, cz],
                        [bx, bh / 2.0, bz],
                        rng.random_range(0.0..3.2),
                        f,
                    ));
                }
            }
        }
        let elevation: f32 = rng.random_range(0.15..1.2);
        let azimuth: f32 = rng.random_range(0.0..std::f32::consts::TAU);
        let sun = [elevation.cos() * azimuth.cos(), -elevation.sin(), elevation.cos() * azimuth.sin()];
        let zenith =
            [rng.random_range(40.0..120.0), rng.random_range(80.0..170.0), rng.random_range(150.0..250.0)];
        let horizon =
            [rng.random_range(160.0..240.0), rng.random_range(170.0..240.0), rng.random_range(180.0..250.0)];
        let scene = Scene {
            kind,
            ground,
            boxes,
            sun,
            ambient: rng.random_range(0.35..0.7),
            sky: [horizon, zenith],
            haze_m: rng.random_range(40.0..250.0),
        };
        // Pose: any heading, the camera tilted down a little on average, small roll.
        let yaw: f32 = rng.random_range(0.0..std::f32::consts::TAU);
        let down: f32 = rng.random_range(-15f32..40.0).to_radians();
        let roll: f32 = rng.random_range(-12f32..12.0).to_radians();
        let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), -down)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
        let m: Matrix3<f32> = rot.into_inner();
        let rotation = std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
        let exposure = Exposure {
            gain: rng.random_range(0.75..1.7),
            white_balance: [rng.random_range(0.85..1.15), 1.0, rng.random_range(0.85..1.15)],
            vignette: rng.random_range(0.0..0.6),
            gamma: rng.random_range(0.8..1.25),
            read_noise: rng.random_range(0.5..4.0),
            shot_noise: rng.random_range(0.0..0.08),
        };
        SceneParams { scene, rotation, centre, exposure, noise_seed: rng.random() }
    }

    /// The textures this picture may show (ground and faces), sorted, each once.
    pub fn textures_used(&self) -> Vec<usize> {
        let mut t: Vec<usize> = self.scene.ground.iter().map(|g| g.1.texture).collect();
        t.extend(self.scene.boxes.iter().flat_map(|b| b.faces.iter().map(|f| f.texture)));
        t.sort_unstable();
        t.dedup();
        t
    }

    /// The camera pose as a [`Pose`] (f64).
    pub fn pose(&self) -> Pose {
        Pose {
            rotation: Matrix3::from_fn(|i, j| self.rotation[i][j] as f64),
            centre: Vector3::new(self.centre[0] as f64, self.centre[1] as f64, self.centre[2] as f64),
        }
    }
}

/// Brick or tile walls: a grid of `rows × cols` blocks with mortar lines, each block's colour
/// jittered around a base colour, with fine value noise. Deterministic in `seed`.
pub fn brick_texture(side: u32, seed: u64) -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows = rng.random_range(4..20u32);
    let cols = rng.random_range(2..10u32);
    let stagger = rng.random_bool(0.6);
    let base =
        [rng.random_range(60.0..220.0f32), rng.random_range(50.0..200.0), rng.random_range(40.0..190.0)];
    let mortar = [rng.random_range(80.0..230.0f32); 3];
    let jitter = rng.random_range(5.0..40.0f32);
    let bh = side as f32 / rows as f32;
    let bw = side as f32 / cols as f32;
    let m = (bh * rng.random_range(0.06..0.15)).max(1.0);
    let colours: Vec<[f32; 3]> = (0..(rows * (cols + 1)))
        .map(|_| {
            let j: f32 = rng.random_range(-jitter..jitter);
            [0, 1, 2].map(|k| base[k] + j + rng.random_range(-6.0..6.0))
        })
        .collect();
    let nseed: u64 = rng.random();
    RgbImage::from_fn(side, side, |x, y| {
        let (xf, yf) = (x as f32, y as f32);
        let row = (yf / bh) as u32;
        let shift = if stagger && row % 2 == 1 { bw / 2.0 } else { 0.0 };
        let xs = xf + shift;
        let col = (xs / bw) as u32;
        let (in_y, in_x) = (yf - row as f32 * bh, xs - col as f32 * bw);
        let n = normal(mix(nseed, (y * side + x) as u64)) * 6.0;
        let c =
            if in_y < m || in_x < m { mortar } else { colours[(row * (cols + 1) + col.min(cols)) as usize] };
        image::Rgb(c.map(|v| (v + n).clamp(0.0, 255.0) as u8))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    fn flat(v: u8) -> Texture {
        Texture::new(&RgbImage::from_pixel(16, 16, Rgb([v, v, v])))
    }

    fn plain_surface(texture: usize) -> Surface {
        Surface { texture, texels_per_m: 16.0, offset: [0.0; 2], tint: [1.0; 3] }
    }

    #[test]
    fn mip_levels_average_and_sampling_wraps() {
        let img = RgbImage::from_fn(16, 16, |x, _| Rgb([if x % 2 == 0 { 0 } else { 200 }, 0, 0]));
        let t = Texture::new(&img);
        assert_eq!(t.levels.iter().map(|l| l.w).collect::<Vec<_>>(), [16, 8, 4]);
        assert!(t.levels[1].px.iter().all(|p| p[0] == 100));
        // Level 0 at a texel centre; one period later the same value.
        assert_eq!(t.sample(1.5, 0.5, 1.0)[0], 200.0);
        assert_eq!(t.sample(17.5, 16.5, 1.0)[0], 200.0);
        assert_eq!(t.sample(1.5, 0.5, 2.5)[0], 100.0);
    }

    #[test]
    fn rays_see_the_nearest_face_ground_and_sky() {
        let textures = vec![flat(10), flat(50), flat(90)];
        let mut faces = [plain_surface(1); 6];
        faces[1] = plain_surface(2); // −x face of the box, seen from the camera at x < box
        let scene = Scene {
            kind: SceneKind::Plaza,
            ground: Some((1.5, plain_surface(0))),
            boxes: vec![boxed([5.0, 0.0, 0.0], [1.0, 1.0, 1.0], 0.0, faces)],
            sun: [0.0, 0.0, 1.0],
            ambient: 1.0,
            sky: [[200.0; 3], [100.0; 3]],
            haze_m: f32::INFINITY,
        };
        let params = SceneParams {
            scene,
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            centre: [0.0; 3],
            exposure: Exposure {
                gain: 1.0,
                white_balance: [1.0; 3],
                vignette: 0.0,
                gamma: 1.0,
                read_noise: 0.0,
                shot_noise: 0.0,
            },
            noise_seed: 0,
        };
        let p = Prepared::new(&params);
        assert_eq!(p.trace([0.0; 3], [1.0, 0.0, 0.0], 1e-3, &textures).0[0], 90.0);
        assert_eq!(p.trace([0.0; 3], [0.0, 1.0, 0.0], 1e-3, &textures).0[0], 10.0);
        // Straight up: the zenith colour.
        assert_eq!(p.trace([0.0; 3], [0.0, -1.0, 0.0], 1e-3, &textures).0[0], 100.0);
        // From inside the box its inner faces are seen: +x face (texture 1).
        assert_eq!(p.trace([5.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1e-3, &textures).0[0], 50.0);
    }

    #[test]
    fn ray_spread_is_the_pixel_angle() {
        // Near the axis a pixel spans 1/p'(0) = 1/k1 radians; k1 of the sample camera at 256² is 264/4.
        let camera = super::super::robotcar_set::sample_camera(256).unwrap();
        let grid = RayGrid::new(&camera, Some(98f64.to_radians()));
        let pp = camera.principal_point().map(|c| c.round() as u32);
        let i = (pp[1] * 256 + pp[0]) as usize;
        let want = 4.0 / 264.0;
        assert!((grid.spread[i] - want).abs() < 0.02 * want, "{} vs {want}", grid.spread[i]);
        assert!(grid.theta2[i] < 1e-3);
        // Outside the 98° circle: no ray.
        assert!(grid.rays[0][0].is_nan());
    }

    #[test]
    fn random_scenes_are_deterministic_and_render_structure() {
        let textures: Vec<Texture> = (0..3).map(|k| Texture::new(&brick_texture(64, k))).collect();
        let pool = TexturePool { photos: 1, procedural: 2 };
        let camera = super::super::robotcar_set::sample_camera(64).unwrap();
        let grid = RayGrid::new(&camera, Some(98f64.to_radians()));
        let a = SceneParams::random(11, &pool, &textures);
        assert_eq!(a, SceneParams::random(11, &pool, &textures));
        assert_ne!(a, SceneParams::random(12, &pool, &textures));
        let img = render(&a, &textures, &grid, PixelFormat::Grey);
        assert_eq!(img, render(&a, &textures, &grid, PixelFormat::Grey));
        // Corners are outside the lens circle; the centre has content with some contrast.
        assert_eq!(img.get_pixel(0, 0)[0], 0);
        let centre: Vec<f32> = (16..48)
            .flat_map(|y| (16..48).map(move |x| (x, y)))
            .map(|(x, y)| img.get_pixel(x, y)[0] as f32)
            .collect();
        let mean = centre.iter().sum::<f32>() / centre.len() as f32;
        let var = centre.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / centre.len() as f32;
        assert!(mean > 5.0 && var > 4.0, "mean {mean}, var {var}");
    }
}
