//! The drawing primitives of the SuperPoint synthetic dataset. Each one draws on a background
//! [`Canvas`] and returns its ground-truth interest points (pixels, `docs/conventions.md` §1): junctions and corners
//! only — line ends, polygon corners, star centres and tips, every checkerboard vertex (border ones
//! included), stripe ends, the visible cube corners; ellipses and noise have none.
//!
//! Every colour is chosen to contrast with the canvas where the shape's corners lie (see
//! [`crate::color`]), so no corner is invisible. Sizes follow the reference recipes as fractions of
//! the smaller image side.

mod checkerboard;
mod cube;
mod ellipses;
mod lines;
mod noise;
mod polygon;
mod star;
mod stripes;

pub use checkerboard::{draw_grid_lines, sample_checkerboard, Checkerboard};
pub use cube::{sample_cube, Cube};
pub use polygon::{sample_polygon_vertices, Polygon};

use crate::canvas::Canvas;
use crate::geometry::{affine_from_3, apply, homography_from_4, Pt};
use nalgebra::Matrix3;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The shape types of the dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    Lines,
    Polygon,
    MultiplePolygons,
    Ellipses,
    Star,
    Checkerboard,
    Stripes,
    Cube,
    GaussianNoise,
}

impl ShapeKind {
    /// Every type, in a fixed order.
    pub const ALL: [ShapeKind; 9] = [
        ShapeKind::Lines,
        ShapeKind::Polygon,
        ShapeKind::MultiplePolygons,
        ShapeKind::Ellipses,
        ShapeKind::Star,
        ShapeKind::Checkerboard,
        ShapeKind::Stripes,
        ShapeKind::Cube,
        ShapeKind::GaussianNoise,
    ];

    /// The snake-case name used in configs, file names and the command line.
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Lines => "lines",
            ShapeKind::Polygon => "polygon",
            ShapeKind::MultiplePolygons => "multiple_polygons",
            ShapeKind::Ellipses => "ellipses",
            ShapeKind::Star => "star",
            ShapeKind::Checkerboard => "checkerboard",
            ShapeKind::Stripes => "stripes",
            ShapeKind::Cube => "cube",
            ShapeKind::GaussianNoise => "gaussian_noise",
        }
    }

    /// Parse a name as written by [`ShapeKind::name`].
    pub fn from_name(s: &str) -> Option<ShapeKind> {
        ShapeKind::ALL.into_iter().find(|k| k.name() == s)
    }

    /// Whether this type has ground-truth points at all.
    pub fn has_points(self) -> bool {
        !matches!(self, ShapeKind::Ellipses | ShapeKind::GaussianNoise)
    }
}

impl std::fmt::Display for ShapeKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Parameters shared by all primitives.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShapeConfig {
    /// Minimum grey-level difference (in `[0, 1]`) between a shape and the canvas at its corners,
    /// and between neighbouring checkerboard cells or stripes.
    pub min_contrast: f32,
    /// Grey-level amplitude of the textures filling the "multiple polygons".
    pub texture_amplitude: f32,
}

impl Default for ShapeConfig {
    fn default() -> Self {
        ShapeConfig { min_contrast: 0.2, texture_amplitude: 0.08 }
    }
}

/// Draw one primitive of type `kind` on `canvas`; returns its interest points (not yet filtered
/// to the image).
pub fn draw<R: Rng + ?Sized>(
    kind: ShapeKind,
    rng: &mut R,
    canvas: &mut Canvas,
    cfg: &ShapeConfig,
) -> Vec<Pt> {
    match kind {
        ShapeKind::Lines => lines::draw_lines(rng, canvas, cfg),
        ShapeKind::Polygon => polygon::draw_polygon(rng, canvas, cfg),
        ShapeKind::MultiplePolygons => polygon::draw_multiple_polygons(rng, canvas, cfg),
        ShapeKind::Ellipses => ellipses::draw_ellipses(rng, canvas, cfg),
        ShapeKind::Star => star::draw_star(rng, canvas, cfg),
        ShapeKind::Checkerboard => {
            let board = sample_checkerboard(rng, canvas, cfg);
            let pts = board.draw(canvas);
            draw_grid_lines(rng, canvas, &board, cfg);
            pts
        }
        ShapeKind::Stripes => stripes::draw_stripes(rng, canvas, cfg),
        ShapeKind::Cube => sample_cube(rng, canvas, cfg).draw(canvas),
        ShapeKind::GaussianNoise => noise::draw_noise(rng, canvas),
    }
}

/// Whether `p` lies inside a `width × height` image: `[−0.5, W − 0.5) × [−0.5, H − 0.5)` (`docs/conventions.md` §1).
pub fn inside(p: Pt, width: usize, height: usize) -> bool {
    fisheye_camera::inside_image(p, [width as u32, height as u32])
}

fn min_dim(c: &Canvas) -> f64 {
    c.width.min(c.height) as f64
}

/// Canvas grey levels at the points of `pts` that fall inside it.
fn levels_at(c: &Canvas, pts: &[Pt]) -> Vec<f32> {
    pts.iter().filter(|p| inside(**p, c.width, c.height)).map(|&p| c.sample_nearest(p)).collect()
}

/// A stroke width drawn from `ratio` × the smaller side, at least 1 px.
fn stroke<R: Rng + ?Sized>(rng: &mut R, c: &Canvas, ratio: [f64; 2]) -> f64 {
    (rng.random_range(ratio[0]..ratio[1]) * min_dim(c)).max(1.0)
}

/// The reference recipe's "not too far-fetched" distortion: an affine map then a homography, each
/// fitted to random jitters of a square of half-size `min_dim / 3` around the image centre; jitter
/// amplitude `alpha = max_dim · (p0 + U·p1)` px for the affine part and half of it for the homography.
fn random_board_transform<R: Rng + ?Sized>(rng: &mut R, c: &Canvas, params: [f64; 2]) -> Matrix3<f64> {
    let (w, h) = (c.width as f64, c.height as f64);
    let alpha = w.max(h) * (params[0] + rng.random::<f64>() * params[1]);
    let (cx, cy, s) = (w / 2.0, h / 2.0, min_dim(c) / 3.0);
    let square: [Pt; 4] = [[cx + s, cy + s], [cx + s, cy - s], [cx - s, cy - s], [cx - s, cy + s]];
    let mut jitter = |amp: f64| -> [Pt; 4] {
        square.map(|p| [p[0] + rng.random_range(-amp..=amp), p[1] + rng.random_range(-amp..=amp)])
    };
    let a_dst = jitter(alpha);
    let affine = affine_from_3([square[0], square[1], square[2]], [a_dst[0], a_dst[1], a_dst[2]]);
    let h_dst = jitter(alpha / 2.0);
    let persp = homography_from_4(square, h_dst);
    match (affine, persp) {
        (Some(a), Some(p)) => p * a,
        _ => Matrix3::identity(),
    }
}

/// Map every point with `m`, keeping the order; a point sent to infinity becomes NaN (so it is
/// never [`inside`] the image).
fn map_points(m: &Matrix3<f64>, pts: &[Pt]) -> Vec<Pt> {
    pts.iter().map(|&p| apply(m, p).unwrap_or([f64::NAN; 2])).collect()
}
