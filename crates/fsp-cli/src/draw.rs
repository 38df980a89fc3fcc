//! Figures: two images side by side with match lines (the paper's Figure 4 style), keypoint overlays.

use image::{GrayImage, Rgb, RgbImage};

pub const GREEN: Rgb<u8> = Rgb([40, 220, 60]);
pub const RED: Rgb<u8> = Rgb([230, 40, 40]);

/// `a` and `b` side by side (b to the right of a, top-aligned), in colour.
pub fn side_by_side(a: &GrayImage, b: &GrayImage) -> RgbImage {
    let (w, h) = (a.width() + b.width(), a.height().max(b.height()));
    let mut out = RgbImage::new(w, h);
    for (x, y, p) in a.enumerate_pixels() {
        out.put_pixel(x, y, Rgb([p[0]; 3]));
    }
    for (x, y, p) in b.enumerate_pixels() {
        out.put_pixel(a.width() + x, y, Rgb([p[0]; 3]));
    }
    out
}

/// A line from `p` to `q` (pixels), clipped to the image.
pub fn line(img: &mut RgbImage, p: [f32; 2], q: [f32; 2], colour: Rgb<u8>) {
    let steps = ((q[0] - p[0]).abs().max((q[1] - p[1]).abs()).ceil() as usize).max(1);
    for s in 0..=steps {
        let t = s as f32 / steps as f32;
        put(img, p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), colour);
    }
}

/// A small cross marking a keypoint.
pub fn mark(img: &mut RgbImage, p: [f32; 2], colour: Rgb<u8>) {
    for d in -2..=2 {
        put(img, p[0] + d as f32, p[1], colour);
        put(img, p[0], p[1] + d as f32, colour);
    }
}

fn put(img: &mut RgbImage, x: f32, y: f32, colour: Rgb<u8>) {
    let (x, y) = ((x + 0.5).floor(), (y + 0.5).floor());
    if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, colour);
    }
}

/// Matches drawn between `a` (left) and `b` (right): `matches[i] = (point in a, point in b, correct)`,
/// correct ones green, others red.
pub fn match_figure(a: &GrayImage, b: &GrayImage, matches: &[([f32; 2], [f32; 2], bool)]) -> RgbImage {
    let mut out = side_by_side(a, b);
    let off = a.width() as f32;
    for &(p, q, ok) in matches {
        let q = [q[0] + off, q[1]];
        let c = if ok { GREEN } else { RED };
        line(&mut out, p, q, c);
        mark(&mut out, p, c);
        mark(&mut out, q, c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn match_lines_start_and_end_at_the_points() {
        let a = GrayImage::new(10, 8);
        let b = GrayImage::new(12, 8);
        let fig = match_figure(&a, &b, &[([1.0, 2.0], [3.0, 5.0], true), ([7.0, 7.0], [0.0, 0.0], false)]);
        assert_eq!(fig.dimensions(), (22, 8));
        assert_eq!(*fig.get_pixel(1, 2), GREEN);
        assert_eq!(*fig.get_pixel(13, 5), GREEN);
        assert_eq!(*fig.get_pixel(10, 0), RED);
        assert_eq!(*fig.get_pixel(2, 7), Rgb([0, 0, 0]), "pixels off every line and mark stay black");
    }
}
