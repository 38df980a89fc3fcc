//! A checkerboard seen under a random affine map and homography; interest points are all its grid
//! vertices that fall inside the image — border vertices included (a board corner is an L corner,
//! a border vertex a T junction, an inner vertex an X junction).

use super::{inside, levels_at, map_points, random_board_transform, stroke, ShapeConfig};
use crate::canvas::Canvas;
use crate::color::contrasting;
use crate::geometry::Pt;
use crate::raster::{draw_segment, fill_polygon};
use rand::Rng;

/// A `rows × cols` board: `vertices` holds the `(rows + 1)·(cols + 1)` grid vertices row by row
/// (vertex `(i, j)` at `i·(cols + 1) + j`, pixels), `colors` the `rows·cols` cell grey levels.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkerboard {
    pub rows: usize,
    pub cols: usize,
    pub vertices: Vec<Pt>,
    pub colors: Vec<f32>,
}

impl Checkerboard {
    /// Vertex `(i, j)` (row `i ≤ rows`, column `j ≤ cols`).
    pub fn vertex(&self, i: usize, j: usize) -> Pt {
        self.vertices[i * (self.cols + 1) + j]
    }

    /// Fill every cell; returns the vertices inside the canvas.
    pub fn draw(&self, c: &mut Canvas) -> Vec<Pt> {
        for i in 0..self.rows {
            for j in 0..self.cols {
                let quad = [
                    self.vertex(i, j),
                    self.vertex(i, j + 1),
                    self.vertex(i + 1, j + 1),
                    self.vertex(i + 1, j),
                ];
                fill_polygon(c, &quad, self.colors[i * self.cols + j]);
            }
        }
        self.vertices.iter().copied().filter(|&p| inside(p, c.width, c.height)).collect()
    }
}

/// The reference recipe: 3–6 rows and columns of square cells of side
/// `min((W − 1)/cols, (H − 1)/rows)` from the origin, distorted by [`random_board_transform`]
/// (parameters 0.05, 0.15). Each cell contrasts with its upper and left neighbours, and a border cell
/// also with the canvas at its outer vertices.
pub fn sample_checkerboard<R: Rng + ?Sized>(rng: &mut R, c: &Canvas, cfg: &ShapeConfig) -> Checkerboard {
    let rows = rng.random_range(3..7);
    let cols = rng.random_range(3..7);
    let s = ((c.width - 1) as f64 / cols as f64).min((c.height - 1) as f64 / rows as f64);
    let grid: Vec<Pt> =
        (0..=rows).flat_map(|i| (0..=cols).map(move |j| [j as f64 * s, i as f64 * s])).collect();
    let m = random_board_transform(rng, c, [0.05, 0.15]);
    let vertices = map_points(&m, &grid);
    let mut board = Checkerboard { rows, cols, vertices, colors: vec![0.0; rows * cols] };
    for i in 0..rows {
        for j in 0..cols {
            let mut avoid = Vec::new();
            if i > 0 {
                avoid.push(board.colors[(i - 1) * cols + j]);
            }
            if j > 0 {
                avoid.push(board.colors[i * cols + j - 1]);
            }
            let outer: Vec<Pt> = [(i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1)]
                .into_iter()
                .filter(|&(a, b)| a == 0 || b == 0 || a == rows || b == cols)
                .map(|(a, b)| board.vertex(a, b))
                .collect();
            avoid.extend(levels_at(c, &outer));
            board.colors[i * cols + j] = contrasting(rng, &avoid, cfg.min_contrast);
        }
    }
    board
}

/// The reference's extra strokes along random grid rows and columns between random vertices
/// (width 1–1.5 % of the smaller side); they run along cell edges, so they add no new corner.
pub fn draw_grid_lines<R: Rng + ?Sized>(rng: &mut R, c: &mut Canvas, b: &Checkerboard, cfg: &ShapeConfig) {
    let thickness = stroke(rng, c, [0.01, 0.015]);
    let mean = c.mean();
    let n_rows = rng.random_range(2..b.rows + 2);
    let n_cols = rng.random_range(2..b.cols + 2);
    for k in 0..n_rows + n_cols {
        let (p, q) = if k < n_rows {
            let i = rng.random_range(0..=b.rows);
            (b.vertex(i, rng.random_range(0..=b.cols)), b.vertex(i, rng.random_range(0..=b.cols)))
        } else {
            let j = rng.random_range(0..=b.cols);
            (b.vertex(rng.random_range(0..=b.rows), j), b.vertex(rng.random_range(0..=b.rows), j))
        };
        let color = contrasting(rng, &[mean], cfg.min_contrast);
        if p != q {
            draw_segment(c, p, q, thickness, color);
        }
    }
}
