//! Validity masks (`docs/conventions.md` §4) and their erosion.
//!
//! `M'(x') = 1` iff `F⁻¹(x')` is defined and inside A; `M(x) = 1` iff `F(x)` is defined and inside B.
//! Built from a map: the warp map gives `M'`, the unwarp map gives `M`.

use crate::{ImageMapping, PixelMap, PixelMapBuf};
use fisheye_camera::inside_image;
use image::{GrayImage, Luma};

/// A binary mask, row-major (`i = row·W + col`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    size: [u32; 2],
    data: Vec<bool>,
}

impl Mask {
    pub fn new(size: [u32; 2], data: Vec<bool>) -> Self {
        assert_eq!(data.len(), size[0] as usize * size[1] as usize, "mask length is not W·H");
        Mask { size, data }
    }

    /// True where `map` is defined and points inside a source image of `src_size` (`docs/conventions.md` §1 area
    /// `[−0.5, W−0.5) × [−0.5, H−0.5)`).
    pub fn from_map(map: PixelMap<'_>, src_size: [u32; 2]) -> Self {
        let data = map
            .as_slice()
            .iter()
            .map(|&[x, y]| !x.is_nan() && inside_image([x as f64, y as f64], src_size))
            .collect();
        Mask { size: map.size(), data }
    }

    /// `M'` of a mapping, on B's grid.
    pub fn warped<M: ImageMapping + ?Sized>(m: &M) -> Self {
        Self::from_map(PixelMapBuf::warp_map(m).view(), m.size_a())
    }

    /// `M` of a mapping, on A's grid.
    pub fn unwarped<M: ImageMapping + ?Sized>(m: &M) -> Self {
        Self::from_map(PixelMapBuf::unwarp_map(m).view(), m.size_b())
    }

    pub fn size(&self) -> [u32; 2] {
        self.size
    }
    pub fn as_slice(&self) -> &[bool] {
        &self.data
    }
    pub fn get(&self, col: u32, row: u32) -> bool {
        self.data[row as usize * self.size[0] as usize + col as usize]
    }
    /// Number of set pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }

    /// Erosion by a disk of radius `r` px: a pixel stays set iff every pixel of the image within
    /// Euclidean distance `r` is set. Pixels beyond the image frame do not erode (as the reference's
    /// 'SAME'-padded erosion): only the mapping's own border shrinks.
    pub fn eroded(&self, r: u32) -> Mask {
        let [w, h] = [self.size[0] as i64, self.size[1] as i64];
        let r = r as i64;
        let offsets: Vec<(i64, i64)> = (-r..=r)
            .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| dx * dx + dy * dy <= r * r)
            .collect();
        let mut out = self.data.clone();
        let set = |x: i64, y: i64| x >= 0 && y >= 0 && x < w && y < h && self.data[(y * w + x) as usize];
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                // Only unset pixels with a set 4-neighbour can clear anything: the unset pixel
                // nearest to a set one always has one (its step towards the set pixel is nearer
                // still, so it is set). Interior unset pixels are skipped, with the same result.
                if self.data[i] || !(set(x - 1, y) || set(x + 1, y) || set(x, y - 1) || set(x, y + 1)) {
                    continue;
                }
                // An unset pixel clears its disk.
                for &(dx, dy) in &offsets {
                    let (xx, yy) = (x + dx, y + dy);
                    if xx >= 0 && yy >= 0 && xx < w && yy < h {
                        out[(yy * w + xx) as usize] = false;
                    }
                }
            }
        }
        Mask { size: self.size, data: out }
    }

    /// 0 / 255 image, for viewing.
    pub fn to_image(&self) -> GrayImage {
        GrayImage::from_fn(self.size[0], self.size[1], |x, y| Luma([if self.get(x, y) { 255 } else { 0 }]))
    }

    /// 0.0 / 1.0 per pixel, row-major.
    pub fn to_f32(&self) -> Vec<f32> {
        self.data.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect()
    }

    /// Set where both masks are (the same size).
    pub fn and(&self, other: &Mask) -> Mask {
        assert_eq!(self.size, other.size, "masks of different sizes");
        Mask { size: self.size, data: self.data.iter().zip(&other.data).map(|(a, b)| *a && *b).collect() }
    }

    /// This mask seen through `map` (a map onto this mask's grid, as for warping an image): set where
    /// the bilinear sample of the 0/1 mask is at least ½ (0 outside it).
    pub fn resampled(&self, map: PixelMap<'_>) -> Mask {
        let mut out = vec![0f32; map.as_slice().len()];
        crate::remap_into(&self.to_f32(), self.size, map, &mut out);
        Mask { size: map.size(), data: out.iter().map(|&v| v >= 0.5).collect() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erosion_clears_a_disk_around_unset_pixels_but_not_at_the_frame() {
        let (w, h) = (15u32, 11u32);
        let mut data = vec![true; (w * h) as usize];
        data[(5 * w + 7) as usize] = false;
        let m = Mask::new([w, h], data).eroded(2);
        for y in 0..h {
            for x in 0..w {
                let (dx, dy) = (x as i64 - 7, y as i64 - 5);
                assert_eq!(m.get(x, y), dx * dx + dy * dy > 4, "({x}, {y})");
            }
        }
        // A full mask stays full, whatever the radius.
        assert_eq!(Mask::new([4, 4], vec![true; 16]).eroded(3).count(), 16);
        assert_eq!(Mask::new([4, 4], vec![true; 16]).eroded(0).count(), 16);
    }

    #[test]
    fn a_mask_seen_through_a_shift_moves_with_it() {
        // rows 2..6 set on a 4×8 grid; seen through x' = x, y' = y + 1: rows 3..7 set
        let m = Mask::new([4, 8], (0..32).map(|i| (2..6).contains(&(i / 4))).collect());
        let shift =
            crate::Homography::new([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]], [4, 8], [4, 8])
                .unwrap();
        let seen = m.resampled(PixelMapBuf::warp_map(&shift).view());
        for y in 0..8 {
            assert!((0..4).all(|x| seen.get(x, y) == (3..7).contains(&y)), "row {y}");
        }
        let top = Mask::new([4, 8], (0..32).map(|i| i < 16).collect());
        assert_eq!(seen.and(&top).count(), 4, "row 3 only");
    }

    /// Against the definition (a set pixel survives iff no unset pixel lies within r), on random
    /// blobs and holes.
    #[test]
    fn erosion_matches_the_definition_on_random_masks() {
        let (w, h) = (41i64, 29i64);
        let mut state = 77u64;
        for r in [1u32, 2, 3, 5] {
            let data: Vec<bool> = (0..w * h)
                .map(|i| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    let (x, y) = (i % w, i / w);
                    // a disk-shaped valid region with random holes
                    ((x - 20).pow(2) + (y - 14).pow(2) < 150) && (state >> 60) != 0
                })
                .collect();
            let m = Mask::new([w as u32, h as u32], data.clone());
            let e = m.eroded(r);
            let r = r as i64;
            for y in 0..h {
                for x in 0..w {
                    let survives = data[(y * w + x) as usize]
                        && (0..h).all(|yy| {
                            (0..w).all(|xx| {
                                data[(yy * w + xx) as usize] || (xx - x).pow(2) + (yy - y).pow(2) > r * r
                            })
                        });
                    assert_eq!(e.get(x as u32, y as u32), survives, "r {r} ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn from_map_uses_the_half_pixel_image_area() {
        let pts = vec![[-0.5f32, 0.0], [-0.51, 0.0], [9.49, 3.0], [9.5, 3.0], [f32::NAN, 1.0], [2.0, -0.5]];
        let map = PixelMapBuf::new([6, 1], pts);
        let m = Mask::from_map(map.view(), [10, 4]);
        assert_eq!(m.as_slice(), &[true, false, true, false, false, true]);
    }
}
