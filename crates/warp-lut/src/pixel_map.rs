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
