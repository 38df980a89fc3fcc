//! The orthographic image of a box: three faces of one colour, edges in contrasting colours;
//! interest points are the six silhouette corners and the front corner where the three faces meet.

use super::{levels_at, min_dim, stroke, ShapeConfig};
use crate::canvas::Canvas;
use crate::color::contrasting;
use crate::geometry::{convex_hull, Pt};
use crate::raster::{draw_segment, fill_polygon};
use nalgebra::{Matrix3, Vector3};
use rand::Rng;

/// A projected box: `corners[v]` is the image of the box corner whose coordinates are
/// `(v & 1, v >> 1 & 1, v >> 2 & 1)` times its side lengths (so adjacent corners differ in one bit);
/// `front` is the corner where the three visible faces meet.
#[derive(Clone, Debug, PartialEq)]
pub struct Cube {
    pub corners: [Pt; 8],
    pub front: usize,
    pub face_color: f32,
    pub edge_colors: [f32; 9],
    pub thickness: f64,
}

impl Cube {
    /// The three visible faces, each as four corner indices starting at `front`.
    pub fn faces(&self) -> [[usize; 4]; 3] {
        let f = self.front;
        [0usize, 1, 2].map(|k| {
            let (a, b) = (1 << ((k + 1) % 3), 1 << ((k + 2) % 3));
            [f, f ^ a, f ^ a ^ b, f ^ b]
        })
    }

    /// The corners that are seen: every corner except the one opposite `front`.
    pub fn visible_corners(&self) -> Vec<Pt> {
        (0..8).filter(|&v| v != 7 - self.front).map(|v| self.corners[v]).collect()
    }

    /// Fill the faces, stroke the nine visible edges; returns [`Cube::visible_corners`].
    pub fn draw(&self, c: &mut Canvas) -> Vec<Pt> {
        let faces = self.faces();
        for face in &faces {
            fill_polygon(c, &face.map(|v| self.corners[v]), self.face_color);
        }
        let mut edges: Vec<(usize, usize)> = Vec::new();
        for face in &faces {
            for j in 0..4 {
                let (a, b) = (face[j].min(face[(j + 1) % 4]), face[j].max(face[(j + 1) % 4]));
                if !edges.contains(&(a, b)) {
                    edges.push((a, b));
                }
            }
        }
        for (k, &(a, b)) in edges.iter().enumerate() {
            draw_segment(c, self.corners[a], self.corners[b], self.thickness, self.edge_colors[k % 9]);
        }
        self.visible_corners()
    }
}

fn rot(axis: usize, a: f64) -> Matrix3<f64> {
    let (s, co) = a.sin_cos();
    match axis {
        0 => Matrix3::new(1.0, 0.0, 0.0, 0.0, co, -s, 0.0, s, co),
        1 => Matrix3::new(co, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, co),
        _ => Matrix3::new(co, -s, 0.0, s, co, 0.0, 0.0, 0.0, 1.0),
    }
}

/// The reference recipe: sides `0.2·m + U·2m/3` (`m` the smaller side), rotations about z, x and y
/// by `U[π/10, 4π/10)` each, per-axis scale `U[0.4, 1)`, centre within ±20 % of the image centre,
/// orthographic projection along z. The front corner is the inner vertex of the silhouette nearer
/// the viewer (smaller z); views whose silhouette is not a hexagon are resampled.
pub fn sample_cube<R: Rng + ?Sized>(rng: &mut R, c: &Canvas, cfg: &ShapeConfig) -> Cube {
    let m = min_dim(c);
    let (w, h) = (c.width as f64, c.height as f64);
    loop {
        let l = [0; 3].map(|_| 0.2 * m + rng.random::<f64>() * 2.0 * m / 3.0);
        let angles =
            [0; 3].map(|_| rng.random::<f64>() * 0.3 * std::f64::consts::PI + 0.1 * std::f64::consts::PI);
        let scale = Matrix3::from_diagonal(&Vector3::from_fn(|_, _| 0.4 + rng.random::<f64>() * 0.6));
        let t = [w * 0.5 + rng.random_range(-0.2..0.2) * w, h * 0.5 + rng.random_range(-0.2..0.2) * h];
        let r = scale * rot(2, angles[0]) * rot(0, angles[1]) * rot(1, angles[2]);
        let p3: [Vector3<f64>; 8] = std::array::from_fn(|v| {
            r * Vector3::new(
                (v & 1) as f64 * l[0],
                ((v >> 1) & 1) as f64 * l[1],
                ((v >> 2) & 1) as f64 * l[2],
            )
        });
        let corners: [Pt; 8] = p3.map(|q| [q.x + t[0], q.y + t[1]]);
        let hull = convex_hull(&corners);
        if hull.len() != 6 {
            continue;
        }
        let inner: Vec<usize> = (0..8).filter(|v| !hull.contains(v)).collect();
        if inner.len() != 2 || inner[0] != 7 - inner[1] {
            continue;
        }
        let front = if p3[inner[0]].z <= p3[inner[1]].z { inner[0] } else { inner[1] };
        let silhouette: Vec<Pt> = hull.iter().map(|&v| corners[v]).collect();
        let face_color = contrasting(rng, &levels_at(c, &silhouette), cfg.min_contrast);
        let edge_colors =
            [0; 9].map(|_| (face_color + 0.5 + rng.random_range(-0.25f32..0.25)).rem_euclid(1.0));
        let thickness = stroke(rng, c, [0.003, 0.015]);
        return Cube { corners, front, face_color, edge_colors, thickness };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn faces_meet_at_front_and_cover_all_but_the_back_corner() {
        let cube =
            Cube { corners: [[0.0; 2]; 8], front: 7, face_color: 0.5, edge_colors: [0.0; 9], thickness: 1.0 };
        let faces = cube.faces();
        let mut seen: Vec<usize> = faces.iter().flatten().copied().collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen, vec![1, 2, 3, 4, 5, 6, 7]);
        for (k, face) in faces.iter().enumerate() {
            // Each face keeps one coordinate bit equal to the front corner's; consecutive corners differ by one bit.
            assert!(face.iter().all(|&v| (v >> k) & 1 == 1), "face {k}: {face:?}");
            for j in 0..4 {
                assert_eq!((face[j] ^ face[(j + 1) % 4]).count_ones(), 1);
            }
        }
    }

    #[test]
    fn sampled_cubes_have_seven_visible_corners_with_the_back_one_hidden() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let canvas = Canvas::filled(160, 120, 0.5);
        for _ in 0..50 {
            let cube = sample_cube(&mut rng, &canvas, &ShapeConfig::default());
            let vis = cube.visible_corners();
            assert_eq!(vis.len(), 7);
            let hull = convex_hull(&cube.corners);
            assert!(!hull.contains(&cube.front) && !hull.contains(&(7 - cube.front)));
        }
    }
}
