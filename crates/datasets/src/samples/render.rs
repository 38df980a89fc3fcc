//! Ray-cast rendering of a textured box into a fisheye camera: the camera sits inside an axis-aligned
//! box whose six faces carry pictures; each fisheye pixel is unprojected to a ray, the ray is
//! intersected with the box and the face picture is sampled bilinearly there.
//!
//! World frame = camera frame at rest: x right, y down, z forward. Lengths in box units.

use super::sources::sample_rgb;
use fisheye_camera::{Camera, FisheyeCamera};
use image::{Rgb, RgbImage};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// An axis-aligned box `[-hx, hx] × [-hy, hy] × [-hz, hz]` with one picture per face.
pub struct BoxScene {
    /// Half sizes `[hx, hy, hz]`.
    pub half: [f64; 3],
    /// Face pictures in the order `+x, −x, +y (floor), −y (ceiling), +z (ahead), −z (behind)`.
    pub faces: [RgbImage; 6],
}

/// Where the camera is and how it is turned: a world point is `X = rotation · X_cam + centre`.
#[derive(Clone, Copy, Debug)]
pub struct Pose {
    pub rotation: Matrix3<f64>,
    pub centre: Vector3<f64>,
}

impl BoxScene {
    /// The colour seen along world ray `d` from `c` (inside the box): floats in `[0, 255]`.
    fn trace(&self, c: &Vector3<f64>, d: &Vector3<f64>) -> [f32; 3] {
        // Exit distance through each pair of planes; the nearest is the face hit.
        let mut best = (f64::INFINITY, 0usize);
        for axis in 0..3 {
            if d[axis].abs() < 1e-15 {
                continue;
            }
            let (plane, face) =
                if d[axis] > 0.0 { (self.half[axis], 2 * axis) } else { (-self.half[axis], 2 * axis + 1) };
            let t = (plane - c[axis]) / d[axis];
            if t > 0.0 && t < best.0 {
                best = (t, face);
            }
        }
        let (t, face) = best;
        let p = c + d * t;
        // Face coordinates (u, v) in [0, 1]: v runs downwards (+y) on the walls, u along the wall.
        let n = |v: f64, h: f64| 0.5 * (v / h + 1.0);
        let [hx, hy, hz] = self.half;
        let (u, v) = match face {
            0 => (n(p.z, hz), n(p.y, hy)),
            1 => (1.0 - n(p.z, hz), n(p.y, hy)),
            2 => (n(p.x, hx), 1.0 - n(p.z, hz)),
            3 => (n(p.x, hx), n(p.z, hz)),
            4 => (n(p.x, hx), n(p.y, hy)),
            _ => (1.0 - n(p.x, hx), n(p.y, hy)),
        };
        let img = &self.faces[face];
        sample_rgb(img, [u * img.width() as f64 - 0.5, v * img.height() as f64 - 0.5])
    }

    /// Render the scene into `camera` at `pose`, scaled by `gain`. Pixels whose ray is beyond
    /// `lens_theta` (radians from the optical axis) or outside the model's range stay black, as the
    /// dark surround of a real fisheye image does.
    pub fn render(&self, camera: &FisheyeCamera, pose: &Pose, lens_theta: f64, gain: f32) -> RgbImage {
        let [w, h] = camera.size();
        let mut out = RgbImage::new(w, h);
        let cos_lens = lens_theta.cos();
        out.par_chunks_mut(3 * w as usize).enumerate().for_each(|(y, row)| {
            for x in 0..w as usize {
                let Some(r) = camera.unproject([x as f64, y as f64]) else { continue };
                if r[2] < cos_lens {
                    continue;
                }
                let d = pose.rotation * Vector3::new(r[0], r[1], r[2]);
                let c = self.trace(&pose.centre, &d);
                let px = Rgb(c.map(|v| (v * gain + 0.5).floor().clamp(0.0, 255.0) as u8));
                row[3 * x..3 * x + 3].copy_from_slice(&px.0);
            }
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_hit_the_face_they_point_at() {
        let faces: [RgbImage; 6] =
            std::array::from_fn(|i| RgbImage::from_pixel(4, 4, Rgb([10 * i as u8 + 5, 0, 0])));
        let scene = BoxScene { half: [1.0, 1.0, 1.0], faces };
        let c = Vector3::zeros();
        for (d, face) in
            [([1.0, 0.1, 0.0], 0), ([-1.0, 0.0, 0.2], 1), ([0.0, 1.0, 0.0], 2), ([0.1, -1.0, 0.0], 3)]
        {
            assert_eq!(scene.trace(&c, &Vector3::from(d))[0], 10.0 * face as f32 + 5.0);
        }
        assert_eq!(scene.trace(&c, &Vector3::new(0.0, 0.0, 1.0))[0], 45.0);
        assert_eq!(scene.trace(&Vector3::new(0.0, 0.0, 0.9), &Vector3::new(0.0, 0.4, -1.0))[0], 55.0);
    }
}
