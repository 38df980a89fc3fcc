use crate::FieldOfView;
use rayon::prelude::*;

/// Points per rayon task in the bulk operations.
const CHUNK: usize = 4096;

/// `[NaN; N]`: the bulk operations' marker of an invalid result.
const NAN2: [f64; 2] = [f64::NAN; 2];
const NAN3: [f64; 3] = [f64::NAN; 3];

/// A central camera: a bijection between (part of) the unit sphere and (part of) an image.
///
/// The bulk methods (`*_points`, `unproject_grid*`) run the single-point methods in parallel (rayon)
/// and mark invalid results with NaN in every component.
pub trait Camera: Send + Sync {
    /// Project a 3-D point in the camera frame to pixel coordinates `[x, y]`.
    /// `None` when the point is outside the model's valid range.
    fn project(&self, p: [f64; 3]) -> Option<[f64; 2]>;
    /// Unproject a pixel `[x, y]` to a unit ray in the camera frame. `None` when the pixel is outside
    /// the model's invertible range (the pixel need not lie inside the image).
    fn unproject(&self, px: [f64; 2]) -> Option<[f64; 3]>;
    /// Image size `[width, height]` in pixels.
    fn size(&self) -> [u32; 2];

    /// [`Camera::project`] of every point into `out` (same length); invalid → `[NaN, NaN]`.
    fn project_points_into(&self, points: &[[f64; 3]], out: &mut [[f64; 2]]) {
        assert_eq!(points.len(), out.len(), "project_points_into: input and output lengths differ");
        points.par_chunks(CHUNK).zip(out.par_chunks_mut(CHUNK)).for_each(|(src, dst)| {
            for (p, o) in src.iter().zip(dst) {
                *o = self.project(*p).unwrap_or(NAN2);
            }
        });
    }

    /// [`Camera::project`] of every point; invalid → `[NaN, NaN]`.
    fn project_points(&self, points: &[[f64; 3]]) -> Vec<[f64; 2]> {
        let mut out = vec![NAN2; points.len()];
        self.project_points_into(points, &mut out);
        out
    }

    /// [`Camera::unproject`] of every pixel into `out` (same length); invalid → `[NaN; 3]`.
    fn unproject_points_into(&self, pixels: &[[f64; 2]], out: &mut [[f64; 3]]) {
        assert_eq!(pixels.len(), out.len(), "unproject_points_into: input and output lengths differ");
        pixels.par_chunks(CHUNK).zip(out.par_chunks_mut(CHUNK)).for_each(|(src, dst)| {
            for (p, o) in src.iter().zip(dst) {
                *o = self.unproject(*p).unwrap_or(NAN3);
            }
        });
    }

    /// [`Camera::unproject`] of every pixel; invalid → `[NaN; 3]`.
    fn unproject_points(&self, pixels: &[[f64; 2]]) -> Vec<[f64; 3]> {
        let mut out = vec![NAN3; pixels.len()];
        self.unproject_points_into(pixels, &mut out);
        out
    }

    /// Unit rays of every pixel centre `(col, row)` of the image, row-major (`i = row·W + col`),
    /// written into `out` (length `W·H`), as `f32`; invalid pixels → `[NaN; 3]`.
    fn unproject_grid_into(&self, out: &mut [[f32; 3]]) {
        let [w, h] = self.size();
        assert_eq!(out.len(), w as usize * h as usize, "unproject_grid_into: output is not W·H long");
        out.par_chunks_mut(w as usize).enumerate().for_each(|(row, dst)| {
            for (col, o) in dst.iter_mut().enumerate() {
                *o = match self.unproject([col as f64, row as f64]) {
                    Some([x, y, z]) => [x as f32, y as f32, z as f32],
                    None => [f32::NAN; 3],
                };
            }
        });
    }

    /// Unit rays of every pixel centre, row-major, `f32`, invalid → NaN (see [`Camera::unproject_grid_into`]).
    fn unproject_grid(&self) -> Vec<[f32; 3]> {
        let [w, h] = self.size();
        let mut out = vec![[f32::NAN; 3]; w as usize * h as usize];
        self.unproject_grid_into(&mut out);
        out
    }

    /// Unit rays of every pixel centre, row-major, `f64`, invalid → NaN.
    fn unproject_grid_f64(&self) -> Vec<[f64; 3]> {
        let [w, h] = self.size();
        let mut out = vec![NAN3; w as usize * h as usize];
        out.par_chunks_mut(w as usize).enumerate().for_each(|(row, dst)| {
            for (col, o) in dst.iter_mut().enumerate() {
                *o = self.unproject([col as f64, row as f64]).unwrap_or(NAN3);
            }
        });
        out
    }

    /// The field of view the image covers, from its valid pixels, in degrees: horizontal, vertical and
    /// diagonal along lines through the principal point, and the largest angle from the optical axis.
    /// Definitions and conventions in [`FieldOfView`]; not the model's range `2·θ_max`.
    fn field_of_view(&self) -> FieldOfView {
        crate::fov::field_of_view(self)
    }

    /// Fraction of the image's pixel centres that can be unprojected.
    fn valid_pixel_fraction(&self) -> f64 {
        let [w, h] = self.size();
        let valid: usize = (0..h)
            .into_par_iter()
            .map(|row| (0..w).filter(|&col| self.unproject([col as f64, row as f64]).is_some()).count())
            .sum();
        valid as f64 / (w as f64 * h as f64)
    }
}

/// True when `px` lies in the image area `[-0.5, W-0.5) × [-0.5, H-0.5)` (`docs/conventions.md` §1).
pub fn inside_image(px: [f64; 2], size: [u32; 2]) -> bool {
    px[0] >= -0.5 && px[0] < size[0] as f64 - 0.5 && px[1] >= -0.5 && px[1] < size[1] as f64 - 0.5
}
