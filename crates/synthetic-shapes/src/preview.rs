//! A preview sheet: images side by side in a grid, each with its interest points drawn.

use crate::Sample;
use image::{Rgb, RgbImage};

/// Tile `samples` in rows of `columns` (1 px gap) and mark every keypoint with a green ring of
/// radius 2 px centred on the nearest pixel.
pub fn preview_grid(samples: &[Sample], columns: usize) -> RgbImage {
    let columns = columns.max(1);
    let (w, h) = samples.first().map(|s| s.image.dimensions()).unwrap_or((1, 1));
    let rows = samples.len().div_ceil(columns).max(1);
    let gap = 1u32;
    let mut out = RgbImage::from_pixel(
        columns as u32 * (w + gap) - gap,
        rows as u32 * (h + gap) - gap,
        Rgb([40, 40, 40]),
    );
    for (i, s) in samples.iter().enumerate() {
        let (ox, oy) = ((i % columns) as u32 * (w + gap), (i / columns) as u32 * (h + gap));
        let g = s.to_gray8();
        for (x, y, p) in g.enumerate_pixels() {
            out.put_pixel(ox + x, oy + y, Rgb([p[0]; 3]));
        }
        for kp in &s.keypoints {
            let (cx, cy) = ((kp[0] + 0.5).floor() as i64, (kp[1] + 0.5).floor() as i64);
            for dy in -2i64..=2 {
                for dx in -2i64..=2 {
                    let d2 = dx * dx + dy * dy;
                    let (x, y) = (cx + dx, cy + dy);
                    if (3..=5).contains(&d2) && x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
                        out.put_pixel(ox + x as u32, oy + y as u32, Rgb([0, 255, 0]));
                    }
                }
            }
        }
    }
    out
}
