//! Pose pairs: the ground truth (R, t and depth) checked against the rendered pictures.
//!
//! - Through the rendered depth maps: a pixel `p` of A with depth `d` maps to B by
//!   `X = d·π_A⁻¹(p)`, `X' = R X + t`, `q = π_B(X')`; where B's own depth map (rendered from B's pose)
//!   agrees within 5 % at the four pixels around `q` (the point is visible, not occluded), B's depth
//!   rendered at `q` gives a 3-D point that comes back within 0.5 px of `p` — and most pixels are
//!   visible; `q` is also where the world poses of the two renderings put the point.
//! - Independently of any depth: noise-free renderings of both views at one exposure agree best
//!   (least squared grey-level difference over the textured visible points) at counterparts within
//!   0.5 px of the true ones, and worse one pixel beside them.

use datasets::fisheye_set::pose_pairs::{self, PairKind, PosePair, PosePairConfig, PosePairSet};
use datasets::samples::scene::{self, PixelFormat, RayGrid};
use fisheye_camera::Camera;
use nalgebra::Vector3;

fn tiny_set() -> (tempfile::TempDir, PosePairSet, PosePairConfig) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = PosePairConfig { side: 128, motion: 3, rig: 2, ..PosePairConfig::tiny(5) };
    let (set, _) = pose_pairs::ensure(&tmp.path().join("pairs"), &cfg).unwrap();
    (tmp, set, cfg)
}

/// B's depth map around `q`: the four pixel centres nearest it, when all lie in the image.
fn around(map: &[f32], size: [u32; 2], q: [f64; 2]) -> Option<[f64; 4]> {
    let (x0, y0) = (q[0].floor(), q[1].floor());
    if x0 < 0.0 || y0 < 0.0 || x0 + 1.0 >= size[0] as f64 || y0 + 1.0 >= size[1] as f64 {
        return None;
    }
    let at = |dx: usize, dy: usize| map[(y0 as usize + dy) * size[0] as usize + x0 as usize + dx] as f64;
    Some([at(0, 0), at(1, 0), at(0, 1), at(1, 1)])
}

/// What the depth-map reprojection of one pair found.
struct Reprojection {
    /// A's pixels with a depth whose point projects inside B's image and lens.
    candidates: usize,
    /// Those B sees: B's depth map at the four pixels around the projection agrees within 5 %.
    visible: usize,
    /// Largest distance, among the visible ones, between A's pixel and where B's own point at the
    /// projection (B's depth rendered there) comes back in A, pixels.
    worst_px: f64,
    /// Largest distance between the projection by the pair's (R, t) and by the world poses the
    /// pictures were rendered from, pixels.
    worst_pose_px: f64,
}

fn reproject(pair: &PosePair, depth_a: &[f32], depth_b: &[f32]) -> Reprojection {
    let [w, h] = pair.a.camera.size();
    let size_b = pair.b.camera.size();
    let (r, t) = (pair.rotation, pair.translation);
    let pose = |v: &pose_pairs::View| {
        let p = v.params.pose();
        (p.rotation, p.centre)
    };
    let ((ra, ca), (rb, cb)) = (pose(&pair.a), pose(&pair.b));
    let gt = pair.ground_truth();
    let mut out = Reprojection { candidates: 0, visible: 0, worst_px: 0.0, worst_pose_px: 0.0 };
    let dist = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    for y in 0..h {
        for x in 0..w {
            let p = [x as f64, y as f64];
            let d = depth_a[(y * w + x) as usize] as f64;
            let Some(ray) = pair.a.ray(p) else { continue };
            if !d.is_finite() {
                continue;
            }
            let xa = Vector3::from(ray) * d;
            let xb = r * xa + t;
            let Some(q) = pair.b.camera.project([xb[0], xb[1], xb[2]]) else { continue };
            if pair.b.ray(q).is_none() {
                continue;
            }
            let Some(near) = around(depth_b, size_b, q) else { continue };
            out.candidates += 1;
            if !near.iter().all(|&v| (v - xb.norm()).abs() <= 0.05 * xb.norm()) {
                continue; // occluded in B, or at the edge of what B sees
            }
            out.visible += 1;
            // the same point through the world poses the pictures were rendered from
            let world = ra * xa + ca;
            let via_world = rb.transpose() * (world - cb);
            let q2 = pair.b.camera.project([via_world[0], via_world[1], via_world[2]]).unwrap();
            out.worst_pose_px = out.worst_pose_px.max(dist(q, q2));
            // B's depth rendered at q: its 3-D point, taken back into A
            let back = match gt.point(true, q) {
                Some(yb) => {
                    let ya = r.transpose() * (yb - t);
                    pair.a.camera.project([ya[0], ya[1], ya[2]]).map_or(f64::INFINITY, |p2| dist(p, p2))
                }
                None => f64::INFINITY,
            };
            out.worst_px = out.worst_px.max(back);
        }
    }
    out
}

#[test]
fn rendered_depth_reprojects_to_the_true_counterpart_where_both_see_it() {
    let (_tmp, set, cfg) = tiny_set();
    let (textures, _) = pose_pairs::textures(&cfg).unwrap();
    assert_eq!(set.pairs.len(), 5);
    assert_eq!(set.pairs.iter().filter(|p| p.kind == PairKind::Rig).count(), 2);
    for pair in &set.pairs {
        // the renderer's depth maps, and the same from the geometry alone
        let rendered: Vec<Vec<f32>> = [&pair.a, &pair.b]
            .iter()
            .map(|v| {
                let grid = RayGrid::new(&v.camera, v.lens_theta);
                let (img, depth) = scene::render_with_depth(&v.params, &textures, &grid, PixelFormat::Grey);
                let stored = image::open(&v.image).unwrap().to_luma8();
                assert_eq!(img, stored, "{}: the stored picture is the rendering", pair.name);
                depth
            })
            .collect();
        let traced = pair.depth_maps();
        for (r, t) in rendered.iter().zip(&traced) {
            assert!(r.iter().zip(t).all(|(a, b)| a == b || (a.is_nan() && b.is_nan())), "{}", pair.name);
        }
        let rep = reproject(pair, &rendered[0], &rendered[1]);
        let share = rep.visible as f64 / rep.candidates as f64;
        assert!(rep.candidates > 1000, "{}: {} candidates", pair.name, rep.candidates);
        assert!(share > 0.3, "{}: only {:.2} of the projected pixels are visible in B", pair.name, share);
        assert!(rep.worst_px <= 0.5, "{}: a visible pixel comes back {:.3} px away", pair.name, rep.worst_px);
        assert!(
            rep.worst_pose_px < 1e-3,
            "{}: (R, t) is {:.2e} px off the poses",
            pair.name,
            rep.worst_pose_px
        );
        // the ground truth of any pixel agrees with the depth maps
        let gt = pair.ground_truth();
        let (mut agree, mut total) = (0, 0);
        for y in (3..128).step_by(9) {
            for x in (3..128).step_by(9) {
                let p = [x as f64, y as f64];
                let Some(q) = gt.counterpart(p) else { continue };
                total += 1;
                let d = rendered[0][(y * 128 + x) as usize] as f64;
                let xb = pair.rotation * (Vector3::from(pair.a.ray(p).unwrap()) * d) + pair.translation;
                let q2 = pair.b.camera.project([xb[0], xb[1], xb[2]]).unwrap();
                agree += (((q[0] - q2[0]).powi(2) + (q[1] - q2[1]).powi(2)).sqrt() < 1e-3) as usize;
            }
        }
        assert!(total > 20 && agree == total, "{}: {agree} of {total}", pair.name);
    }
}

#[test]
fn the_pictures_agree_best_within_half_a_pixel_of_the_true_counterparts() {
    let (_tmp, set, cfg) = tiny_set();
    let (textures, _) = pose_pairs::textures(&cfg).unwrap();
    for pair in &set.pairs {
        // both views at one exposure, without noise or vignetting
        let render = |v: &pose_pairs::View| {
            let mut params = v.params.clone();
            params.exposure = pair.a.params.exposure;
            params.exposure.vignette = 0.0;
            params.exposure.read_noise = 0.0;
            params.exposure.shot_noise = 0.0;
            let grid = RayGrid::new(&v.camera, v.lens_theta);
            scene::render(&params, &textures, &grid, PixelFormat::Grey)
        };
        let (a, b) = (render(&pair.a), render(&pair.b));
        let bilinear = |q: [f64; 2]| -> Option<f64> {
            let (x0, y0) = (q[0].floor(), q[1].floor());
            if x0 < 0.0 || y0 < 0.0 || x0 + 1.0 >= 128.0 || y0 + 1.0 >= 128.0 {
                return None;
            }
            let at = |dx: u32, dy: u32| b.get_pixel(x0 as u32 + dx, y0 as u32 + dy)[0] as f64;
            let (fx, fy) = (q[0] - x0, q[1] - y0);
            Some(
                (1.0 - fy) * ((1.0 - fx) * at(0, 0) + fx * at(1, 0))
                    + fy * ((1.0 - fx) * at(0, 1) + fx * at(1, 1)),
            )
        };
        let gt = pair.ground_truth();
        // textured visible points: A's 3×3 neighbourhood spans at least 20 grey levels
        let mut points = Vec::new();
        for y in 2..126u32 {
            for x in 2..126u32 {
                let nb: Vec<u8> = (0..9).map(|k| a.get_pixel(x + k % 3 - 1, y + k / 3 - 1)[0]).collect();
                let (lo, hi) = (nb.iter().min().unwrap(), nb.iter().max().unwrap());
                if hi - lo < 20 {
                    continue;
                }
                if let Some(q) = gt.counterpart([x as f64, y as f64]) {
                    points.push((a.get_pixel(x, y)[0] as f64, q));
                }
            }
        }
        assert!(points.len() > 200, "{}: {} textured visible points", pair.name, points.len());
        let msd = |shift: [f64; 2]| {
            let (mut s, mut n) = (0.0, 0usize);
            for (va, q) in &points {
                if let Some(vb) = bilinear([q[0] + shift[0], q[1] + shift[1]]) {
                    s += (va - vb).powi(2);
                    n += 1;
                }
            }
            s / n as f64
        };
        // where the pictures agree best, on a grid of 1/8 px over ±1 px
        let mut best = (f64::INFINITY, [0.0, 0.0]);
        for i in -8..=8 {
            for j in -8..=8 {
                let shift = [i as f64 / 8.0, j as f64 / 8.0];
                let v = msd(shift);
                if v < best.0 {
                    best = (v, shift);
                }
            }
        }
        let off = (best.1[0].powi(2) + best.1[1].powi(2)).sqrt();
        let at_truth = msd([0.0, 0.0]);
        assert!(
            off <= 0.5,
            "{}: best agreement {off:.2} px from the truth ({best:?}; {at_truth:.1} there)",
            pair.name
        );
        for shift in [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]] {
            assert!(at_truth < msd(shift), "{}: a 1 px shift {shift:?} agrees better", pair.name);
        }
    }
}

#[test]
fn a_smaller_set_is_the_first_pairs_of_a_larger_one_and_reuses_it() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("pairs");
    let big = PosePairConfig { side: 64, motion: 3, rig: 1, ..PosePairConfig::tiny(9) };
    let (set, outcome) = pose_pairs::ensure(&root, &big).unwrap();
    assert_eq!(outcome, datasets::samples::Outcome::Built);
    let small = PosePairConfig { motion: 2, rig: 0, ..big.clone() };
    let (sub, outcome) = pose_pairs::ensure(&root, &small).unwrap();
    assert_eq!(outcome, datasets::samples::Outcome::Reused);
    let names: Vec<&str> = sub.pairs.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["motion-000", "motion-001"]);
    assert_eq!(sub.pairs[1].scene_seed, set.pairs[1].scene_seed);
    // built alone, the smaller set has the same pairs
    let other = tmp.path().join("other");
    let (alone, _) = pose_pairs::ensure(&other, &small).unwrap();
    for (x, y) in alone.pairs.iter().zip(&sub.pairs) {
        assert_eq!(x.scene_seed, y.scene_seed);
        assert_eq!(std::fs::read(&x.a.image).unwrap(), std::fs::read(&y.a.image).unwrap());
        assert_eq!(std::fs::read(&x.b.image).unwrap(), std::fs::read(&y.b.image).unwrap());
    }
    // the motions are within the documented ranges
    for p in &set.pairs {
        let angle = ((p.rotation.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
        match p.kind {
            PairKind::Motion => {
                assert!((0.3..=2.0).contains(&p.baseline()), "{}: baseline {}", p.name, p.baseline());
                assert!(angle <= pose_pairs::MAX_ROTATION_DEG + 1e-3, "{}: {angle}°", p.name);
            }
            PairKind::Rig => assert!((angle - 71.0).abs() < 2.0, "{}: rig rotation {angle}°", p.name),
        }
        assert!(p.covisible >= pose_pairs::MIN_COVISIBLE);
    }
}
