//! Drawing on RGB images: lines, keypoint marks, two images side by side with match lines (the
//! paper's Figure 4 style). One rasteriser serves the benchmark figures, `detect --viz` and `match`;
//! their captions and every chart are drawn by the `figures` crate.

use image::{GrayImage, Rgb, RgbImage};
use std::ops::{Add, Mul, Sub};

pub const GREEN: Rgb<u8> = Rgb([40, 220, 60]);
pub const RED: Rgb<u8> = Rgb([230, 40, 40]);

/// Coordinates the rasteriser accepts (`f32` for keypoints, `f64` for plots), computed in their own
/// precision.
pub trait Coord: Copy + PartialOrd + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    const ZERO: Self;
    const HALF: Self;
    fn of(n: usize) -> Self;
    fn div(self, o: Self) -> Self;
    fn abs(self) -> Self;
    fn ceil(self) -> Self;
    fn floor(self) -> Self;
    fn steps(self) -> usize;
    fn index(self) -> u32;
}

macro_rules! coord {
    ($t:ty) => {
        impl Coord for $t {
            const ZERO: Self = 0.0;
            const HALF: Self = 0.5;
            fn of(n: usize) -> Self {
                n as $t
            }
            fn div(self, o: Self) -> Self {
                self / o
            }
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            fn ceil(self) -> Self {
                <$t>::ceil(self)
            }
            fn floor(self) -> Self {
                <$t>::floor(self)
            }
            fn steps(self) -> usize {
                self as usize
            }
            fn index(self) -> u32 {
                self as u32
            }
        }
    };
}
coord!(f32);
coord!(f64);

/// Which pixel a continuous position lands on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Snap {
    /// The nearest pixel centre (centres at integers, `docs/conventions.md` §1): keypoints.
    Centre,
    /// The pixel whose square `[i, i + 1)` holds the position: plots on a continuous canvas.
    Floor,
}

/// Set the pixel at `(x, y)` if it lies inside the image.
pub fn put<T: Coord>(img: &mut RgbImage, x: T, y: T, colour: Rgb<u8>, snap: Snap) {
    let (x, y) = match snap {
        Snap::Centre => ((x + T::HALF).floor(), (y + T::HALF).floor()),
        Snap::Floor => (x, y),
    };
    if x >= T::ZERO && y >= T::ZERO && x.index() < img.width() && y.index() < img.height() {
        img.put_pixel(x.index(), y.index(), colour);
    }
}

/// A line from `p` to `q`, one sample per pixel step along the longer axis, clipped to the image.
pub fn line<T: Coord>(img: &mut RgbImage, p: [T; 2], q: [T; 2], colour: Rgb<u8>, snap: Snap) {
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    let longer = if dx.abs() >= dy.abs() { dx.abs() } else { dy.abs() };
    let steps = longer.ceil().steps().max(1);
    for s in 0..=steps {
        let t = T::of(s).div(T::of(steps));
        put(img, p[0] + t * dx, p[1] + t * dy, colour, snap);
    }
}

/// A small cross (arms of 2 px) marking a keypoint.
pub fn mark(img: &mut RgbImage, p: [f32; 2], colour: Rgb<u8>) {
    for d in -2..=2 {
        put(img, p[0] + d as f32, p[1], colour, Snap::Centre);
        put(img, p[0], p[1] + d as f32, colour, Snap::Centre);
    }
}

/// A ring of radius `r` px around the pixel nearest to `p`.
pub fn ring(img: &mut RgbImage, p: [f32; 2], r: f32, colour: Rgb<u8>) {
    let ri = r.ceil() as i64 + 1;
    let (cx, cy) = ((p[0] + 0.5).floor() as i64, (p[1] + 0.5).floor() as i64);
    for dy in -ri..=ri {
        for dx in -ri..=ri {
            let d = ((dx * dx + dy * dy) as f32).sqrt();
            let (x, y) = (cx + dx, cy + dy);
            if (d - r).abs() < 0.75
                && x >= 0
                && y >= 0
                && (x as u32) < img.width()
                && (y as u32) < img.height()
            {
                img.put_pixel(x as u32, y as u32, colour);
            }
        }
    }
}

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

/// Matches drawn between `a` (left) and `b` (right): `matches[i] = (point in a, point in b, correct)`,
/// correct ones green, others red, each end marked with a cross.
pub fn match_figure(a: &GrayImage, b: &GrayImage, matches: &[([f32; 2], [f32; 2], bool)]) -> RgbImage {
    let mut out = side_by_side(a, b);
    let off = a.width() as f32;
    for &(p, q, ok) in matches {
        let q = [q[0] + off, q[1]];
        let c = if ok { GREEN } else { RED };
        line(&mut out, p, q, c, Snap::Centre);
        mark(&mut out, p, c);
        mark(&mut out, q, c);
    }
    out
}

/// Fully saturated colour of hue `h` (turns, any real).
pub fn hue(h: f32) -> Rgb<u8> {
    let h = h.rem_euclid(1.0) * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    Rgb([(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8])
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

    #[test]
    fn snapping_rules() {
        let mut img = RgbImage::new(4, 4);
        put(&mut img, 1.6f64, 1.6, GREEN, Snap::Floor);
        put(&mut img, 1.6f32, 1.6, RED, Snap::Centre);
        assert_eq!((*img.get_pixel(1, 1), *img.get_pixel(2, 2)), (GREEN, RED));
        put(&mut img, -0.4f32, 9.0, RED, Snap::Centre);
        ring(&mut img, [0.0, 0.0], 2.0, RED);
        assert_eq!(*img.get_pixel(2, 0), RED);
    }
}
