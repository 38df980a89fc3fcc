//! Per-pixel coordinate maps: for each pixel `(col, row)` of an output grid, the position `[x, y]`
//! (pixels, `docs/conventions.md` §1) to sample in a source image; `[NaN, NaN]` where undefined.
//!
//! The *warp map* of a mapping lives on B's grid and holds `F⁻¹(x')` (it warps images A → B); the
//! *unwarp map* lives on A's grid and holds `F(x)` (it brings maps of B back to A).

use crate::ImageMapping;
use rayon::prelude::*;

/// The marker of an undefined entry.
pub const INVALID: [f32; 2] = [f32::NAN, f32::NAN];

/// A borrowed map, row-major (`i = row·W + col`), e.g. zero-copy from a LUT file.
#[derive(Clone, Copy, Debug)]
pub struct PixelMap<'a> {
    size: [u32; 2],
    xy: &'a [[f32; 2]],
}

impl<'a> PixelMap<'a> {
    /// Panics unless `xy.len() = W·H`.
    pub fn new(size: [u32; 2], xy: &'a [[f32; 2]]) -> Self {
        assert_eq!(xy.len(), size[0] as usize * size[1] as usize, "pixel map length is not W·H");
        PixelMap { size, xy }
    }
    /// `[width, height]` of the grid the map is defined on (the output image).
    pub fn size(&self) -> [u32; 2] {
        self.size
    }
    pub fn as_slice(&self) -> &'a [[f32; 2]] {
        self.xy
    }
    /// The source position of output pixel `(col, row)`, `None` when undefined.
    pub fn get(&self, col: u32, row: u32) -> Option<[f32; 2]> {
        let v = self.xy[row as usize * self.size[0] as usize + col as usize];
        (!v[0].is_nan()).then_some(v)
    }

    /// The map's local area scale `|det J|` at every pixel of its grid (row-major): how many
    /// source pixels¹ one output pixel covers, from central differences of the neighbouring
    /// entries (one-sided where a neighbour is outside the grid or undefined); 0 where the entry or
    /// both neighbours along a direction are undefined. For an unwarp map (`F(x)` on A's grid) it
    /// is the area in B of a pixel of A: below 1 where B shows A's content smaller.
    ///
    /// ¹ pixels of the image the map samples (B for an unwarp map, A for a warp map).
    pub fn area_scale(&self) -> Vec<f32> {
        let [w, h] = self.size;
        let at = |c: i64, r: i64| -> Option<[f32; 2]> {
            (c >= 0 && r >= 0 && c < w as i64 && r < h as i64).then(|| self.get(c as u32, r as u32)).flatten()
        };
        // the derivative along one grid direction (dc, dr) at (c, r)
        let diff = |c: i64, r: i64, dc: i64, dr: i64| -> Option<[f32; 2]> {
            let centre = at(c, r)?;
            match (at(c + dc, r + dr), at(c - dc, r - dr)) {
                (Some(p), Some(m)) => Some([(p[0] - m[0]) / 2.0, (p[1] - m[1]) / 2.0]),
                (Some(p), None) => Some([p[0] - centre[0], p[1] - centre[1]]),
                (None, Some(m)) => Some([centre[0] - m[0], centre[1] - m[1]]),
                (None, None) => None,
            }
        };
        let mut out = vec![0f32; w as usize * h as usize];
        out.par_chunks_mut(w.max(1) as usize).enumerate().for_each(|(row, line)| {
            for (col, o) in line.iter_mut().enumerate() {
                let (c, r) = (col as i64, row as i64);
                if let (Some(dx), Some(dy)) = (diff(c, r, 1, 0), diff(c, r, 0, 1)) {
                    *o = (dx[0] * dy[1] - dx[1] * dy[0]).abs();
                }
            }
        });
        out
    }
}

/// An owned map.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelMapBuf {
    size: [u32; 2],
    xy: Vec<[f32; 2]>,
}

impl PixelMapBuf {
    /// Panics unless `xy.len() = W·H`.
    pub fn new(size: [u32; 2], xy: Vec<[f32; 2]>) -> Self {
        assert_eq!(xy.len(), size[0] as usize * size[1] as usize, "pixel map length is not W·H");
        PixelMapBuf { size, xy }
    }

    /// Fill a `size` grid with `f(col, row)` (rows in parallel); `None` → NaN.
    pub fn from_fn(size: [u32; 2], f: impl Fn([f64; 2]) -> Option<[f64; 2]> + Sync) -> Self {
        let mut xy = vec![INVALID; size[0] as usize * size[1] as usize];
        xy.par_chunks_mut(size[0].max(1) as usize).enumerate().for_each(|(row, line)| {
            for (col, o) in line.iter_mut().enumerate() {
                *o = to_f32(f([col as f64, row as f64]));
            }
        });
        PixelMapBuf { size, xy }
    }

    /// The warp map of `m`: `m.inverse(x')` for every pixel `x'` of B.
    pub fn warp_map<M: ImageMapping + ?Sized>(m: &M) -> Self {
        Self::from_fn(m.size_b(), |p| m.inverse(p))
    }

    /// The unwarp map of `m`: `m.forward(x)` for every pixel `x` of A.
    pub fn unwarp_map<M: ImageMapping + ?Sized>(m: &M) -> Self {
        Self::from_fn(m.size_a(), |p| m.forward(p))
    }

    pub fn view(&self) -> PixelMap<'_> {
        PixelMap { size: self.size, xy: &self.xy }
    }
    pub fn size(&self) -> [u32; 2] {
        self.size
    }
    pub fn into_vec(self) -> Vec<[f32; 2]> {
        self.xy
    }
}

/// `Some(p)` → `p` as `f32`, `None` → NaN.
#[inline]
pub fn to_f32(p: Option<[f64; 2]>) -> [f32; 2] {
    match p {
        Some([x, y]) => [x as f32, y as f32],
        None => INVALID,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Homography;

    #[test]
    fn area_scale_of_a_homography_is_its_jacobian_determinant() {
        // x' = H x: |det J(x)| = |det H| / (h₃·x)³ (an independent closed form)
        let h = [[1.3, 0.1, 4.0], [-0.05, 0.9, 2.0], [0.0008, -0.0006, 1.0]];
        let m = Homography::new(h, [40, 30], [60, 50]).unwrap();
        let unwarp = PixelMapBuf::unwarp_map(&m);
        let scale = unwarp.view().area_scale();
        let det_h = h[0][0] * (h[1][1] * h[2][2] - h[1][2] * h[2][1])
            - h[0][1] * (h[1][0] * h[2][2] - h[1][2] * h[2][0])
            + h[0][2] * (h[1][0] * h[2][1] - h[1][1] * h[2][0]);
        for (row, col) in [(0u32, 0u32), (15, 20), (29, 39), (7, 33)] {
            let (x, y) = (col as f64, row as f64);
            let wz = h[2][0] * x + h[2][1] * y + h[2][2];
            let expected = det_h.abs() / wz.powi(3).abs();
            let got = scale[(row * 40 + col) as usize] as f64;
            // central differences are exact to second order inside, one-sided ones at the edges
            let tol = if row == 0 || col == 0 || row == 29 || col == 39 { 5e-3 } else { 1e-4 };
            assert!((got - expected).abs() < tol * expected, "({col}, {row}): {got} vs {expected}");
        }
    }

    #[test]
    fn area_scale_is_zero_where_undefined_and_one_sided_beside_a_hole() {
        // a map that doubles x and keeps y, with its middle column undefined
        let (w, h) = (5u32, 3u32);
        let xy = (0..w * h)
            .map(|i| if i % w == 2 { INVALID } else { [2.0 * (i % w) as f32, (i / w) as f32] })
            .collect();
        let map = PixelMapBuf::new([w, h], xy);
        let scale = map.view().area_scale();
        for row in 0..h as usize {
            assert_eq!(scale[row * 5 + 2], 0.0);
            for col in [0, 1, 3, 4] {
                assert!((scale[row * 5 + col] - 2.0).abs() < 1e-6, "{col},{row}: {}", scale[row * 5 + col]);
            }
        }
        // nothing defined: nothing covered
        assert!(PixelMapBuf::new([2, 2], vec![INVALID; 4]).view().area_scale().iter().all(|&s| s == 0.0));
    }
}
