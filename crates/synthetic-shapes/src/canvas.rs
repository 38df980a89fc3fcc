//! A grey `f32` canvas (row-major, values nominally in `[0, 1]`) and the filters the generator uses:
//! alpha compositing of a coverage function, box blur and Gaussian blur (both separable, borders
//! reflected without repeating the edge pixel, as OpenCV's `BORDER_REFLECT_101`).
//!
//! Pixel `(x, y)` is column `x`, row `y`; its centre is at integer coordinates and it covers
//! `[x − 0.5, x + 0.5) × [y − 0.5, y + 0.5)` (`docs/conventions.md` §1).

/// A grey image of `width × height` `f32` values, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// An inclusive pixel rectangle `[x0, x1] × [y0, y1]`, already clipped to a canvas.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Canvas {
    /// A canvas filled with `value`.
    pub fn filled(width: usize, height: usize, value: f32) -> Self {
        Canvas { width, height, data: vec![value; width * height] }
    }

    #[inline]
    pub fn get(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    #[inline]
    pub fn set(&mut self, x: usize, y: usize, v: f32) {
        self.data[y * self.width + x] = v;
    }

    /// Mean of all values.
    pub fn mean(&self) -> f32 {
        (self.data.iter().map(|&v| v as f64).sum::<f64>() / self.data.len().max(1) as f64) as f32
    }

    /// Value at the pixel nearest to the continuous position `p` (pixels), clamped to the canvas.
    pub fn sample_nearest(&self, p: [f64; 2]) -> f32 {
        let x = (p[0] + 0.5).floor().clamp(0.0, (self.width - 1) as f64) as usize;
        let y = (p[1] + 0.5).floor().clamp(0.0, (self.height - 1) as f64) as usize;
        self.get(x, y)
    }

    /// Bilinear value at `p` (pixels); `None` outside `[0, W−1] × [0, H−1]`.
    pub fn sample_bilinear(&self, p: [f64; 2]) -> Option<f32> {
        let (w, h) = (self.width as f64, self.height as f64);
        if !(p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= w - 1.0 && p[1] <= h - 1.0) {
            return None;
        }
        let x0 = (p[0].floor() as usize).min(self.width.saturating_sub(2));
        let y0 = (p[1].floor() as usize).min(self.height.saturating_sub(2));
        let x1 = (x0 + 1).min(self.width - 1);
        let y1 = (y0 + 1).min(self.height - 1);
        let fx = (p[0] - x0 as f64) as f32;
        let fy = (p[1] - y0 as f64) as f32;
        let top = self.get(x0, y0) * (1.0 - fx) + self.get(x1, y0) * fx;
        let bottom = self.get(x0, y1) * (1.0 - fx) + self.get(x1, y1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }

    /// The pixels whose centres lie in the continuous box `[min, max]` grown by `margin` px, clipped to
    /// the canvas; `None` when that box misses the canvas.
    pub fn rect_around(&self, min: [f64; 2], max: [f64; 2], margin: f64) -> Option<PixelRect> {
        let x0 = (min[0] - margin).ceil().max(0.0);
        let y0 = (min[1] - margin).ceil().max(0.0);
        let x1 = (max[0] + margin).floor().min((self.width - 1) as f64);
        let y1 = (max[1] + margin).floor().min((self.height - 1) as f64);
        (x0 <= x1 && y0 <= y1 && x1 >= 0.0 && y1 >= 0.0).then_some(PixelRect {
            x0: x0 as usize,
            y0: y0 as usize,
            x1: x1 as usize,
            y1: y1 as usize,
        })
    }

    /// Composite colour `color` over the canvas inside `rect`: `v ← v·(1 − a) + color·a`, with
    /// `a = coverage(x, y)` in `[0, 1]` evaluated at the pixel centre `(x, y)`.
    pub fn paint(&mut self, rect: PixelRect, color: f32, coverage: impl Fn(f64, f64) -> f32) {
        self.paint_with(rect, coverage, |_, _| color);
    }

    /// Like [`Canvas::paint`] but with a colour per pixel (`color(x, y)`), e.g. a texture.
    pub fn paint_with(
        &mut self,
        rect: PixelRect,
        coverage: impl Fn(f64, f64) -> f32,
        color: impl Fn(usize, usize) -> f32,
    ) {
        for y in rect.y0..=rect.y1 {
            for x in rect.x0..=rect.x1 {
                let a = coverage(x as f64, y as f64);
                if a > 0.0 {
                    let i = y * self.width + x;
                    self.data[i] = self.data[i] * (1.0 - a) + color(x, y) * a;
                }
            }
        }
    }

    /// Clamp every value into `[0, 1]`.
    pub fn clamp01(&mut self) {
        for v in &mut self.data {
            *v = v.clamp(0.0, 1.0);
        }
    }

    /// Box (mean) filter with a `k × k` kernel, anchor at `k / 2` (OpenCV `blur`).
    pub fn box_blur(&mut self, k: usize) {
        if k <= 1 {
            return;
        }
        let before = k / 2;
        let after = k - 1 - before;
        let norm = 1.0 / k as f64;
        separable(self, |line, out| {
            // Running sum over the reflected line.
            let n = line.len() as isize;
            let mut acc = 0.0f64;
            for o in -(before as isize)..=(after as isize) {
                acc += line[reflect101(o, n)] as f64;
            }
            for (i, o) in out.iter_mut().enumerate() {
                *o = (acc * norm) as f32;
                let i = i as isize;
                acc += line[reflect101(i + after as isize + 1, n)] as f64;
                acc -= line[reflect101(i - before as isize, n)] as f64;
            }
        });
    }

    /// Gaussian filter of standard deviation `sigma` px (kernel radius `ceil(3σ)`).
    pub fn gaussian_blur(&mut self, sigma: f64) {
        let kernel = gaussian_kernel(sigma);
        self.convolve_separable(&kernel);
    }

    /// A Gaussian blur of standard deviation `sigma` px approximated by three box blurs of odd
    /// widths (the widths' variances sum to `σ²` up to the rounding to odd sizes). Cost independent
    /// of `sigma`; for wide, smooth masks.
    pub fn gaussian_blur_fast(&mut self, sigma: f64) {
        for k in box_sizes_for_gaussian(sigma, 3) {
            self.box_blur(k);
        }
    }

    /// Convolve rows then columns with the odd, centred 1-D `kernel`.
    pub fn convolve_separable(&mut self, kernel: &[f32]) {
        if kernel.len() <= 1 {
            return;
        }
        let r = (kernel.len() / 2) as isize;
        separable(self, |line, out| {
            let n = line.len() as isize;
            for (i, o) in out.iter_mut().enumerate() {
                let mut acc = 0.0f32;
                for (j, &w) in kernel.iter().enumerate() {
                    acc += w * line[reflect101(i as isize + j as isize - r, n)];
                }
                *o = acc;
            }
        });
    }

    /// Convolve with a general `k × k` kernel (row-major, `k` odd, centred), reflected borders.
    pub fn convolve2d(&mut self, kernel: &[f32], k: usize) {
        let r = (k / 2) as isize;
        let (w, h) = (self.width as isize, self.height as isize);
        let src = self.data.clone();
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0f32;
                for ky in 0..k as isize {
                    let sy = reflect101(y + ky - r, h);
                    for kx in 0..k as isize {
                        let wgt = kernel[(ky * k as isize + kx) as usize];
                        if wgt != 0.0 {
                            acc += wgt * src[sy * self.width + reflect101(x + kx - r, w)];
                        }
                    }
                }
                self.data[(y * w + x) as usize] = acc;
            }
        }
    }
}

/// A normalised 1-D Gaussian kernel of standard deviation `sigma` px and radius `ceil(3σ)`.
pub fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let r = (3.0 * sigma).ceil() as isize;
    let w: Vec<f64> = (-r..=r).map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let s: f64 = w.iter().sum();
    w.iter().map(|v| (v / s) as f32).collect()
}

/// Odd widths of `n` successive box filters whose combined variance `Σ (w² − 1)/12` is closest to
/// `σ²` (the first `m` of width `wl`, the rest `wl + 2`).
pub fn box_sizes_for_gaussian(sigma: f64, n: usize) -> Vec<usize> {
    let nf = n as f64;
    let ideal = (12.0 * sigma * sigma / nf + 1.0).sqrt();
    let mut wl = ideal.floor() as i64;
    if wl % 2 == 0 {
        wl -= 1;
    }
    let wl = wl.max(1);
    let wu = wl + 2;
    let wlf = wl as f64;
    let m =
        ((12.0 * sigma * sigma - nf * wlf * wlf - 4.0 * nf * wlf - 3.0 * nf) / (-4.0 * wlf - 4.0)).round();
    let m = m.clamp(0.0, nf) as usize;
    (0..n).map(|i| if i < m { wl as usize } else { wu as usize }).collect()
}

/// The standard deviation OpenCV gives a Gaussian kernel of odd size `k` when sigma is 0.
pub fn opencv_sigma_for_kernel(k: usize) -> f64 {
    0.3 * ((k as f64 - 1.0) * 0.5 - 1.0) + 0.8
}

/// Index into a line of `n` samples, reflected at both ends without repeating the edge
/// (`… 2 1 | 0 1 2 … n−1 | n−2 …`).
#[inline]
fn reflect101(i: isize, n: isize) -> usize {
    if n == 1 {
        return 0;
    }
    let period = 2 * (n - 1);
    let mut m = i.rem_euclid(period);
    if m >= n {
        m = period - m;
    }
    m as usize
}

/// Apply a 1-D filter `f(line, out)` along every row, then along every column.
fn separable(c: &mut Canvas, f: impl Fn(&[f32], &mut [f32])) {
    let (w, h) = (c.width, c.height);
    let mut out = vec![0.0f32; w.max(h)];
    for y in 0..h {
        let row = &c.data[y * w..(y + 1) * w];
        f(row, &mut out[..w]);
        c.data[y * w..(y + 1) * w].copy_from_slice(&out[..w]);
    }
    let mut col = vec![0.0f32; h];
    for x in 0..w {
        for (y, v) in col.iter_mut().enumerate() {
            *v = c.data[y * w + x];
        }
        f(&col, &mut out[..h]);
        for (y, &v) in out[..h].iter().enumerate() {
            c.data[y * w + x] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect101_matches_opencv() {
        let got: Vec<usize> = (-3..8).map(|i| reflect101(i, 5)).collect();
        assert_eq!(got, vec![3, 2, 1, 0, 1, 2, 3, 4, 3, 2, 1]);
    }

    #[test]
    fn box_blur_equals_brute_force() {
        let mut c = Canvas::filled(7, 5, 0.0);
        for (i, v) in c.data.iter_mut().enumerate() {
            *v = ((i * 37) % 11) as f32 / 10.0;
        }
        for k in [2usize, 3, 4, 5] {
            let mut got = c.clone();
            got.box_blur(k);
            let before = (k / 2) as isize;
            for y in 0..5isize {
                for x in 0..7isize {
                    let mut s = 0.0;
                    for dy in -before..(k as isize - before) {
                        for dx in -before..(k as isize - before) {
                            s += c.get(reflect101(x + dx, 7), reflect101(y + dy, 5));
                        }
                    }
                    let want = s / (k * k) as f32;
                    assert!((got.get(x as usize, y as usize) - want).abs() < 1e-5, "k={k} ({x},{y})");
                }
            }
        }
    }

    #[test]
    fn gaussian_blur_keeps_constant_and_mean_of_impulse() {
        let mut c = Canvas::filled(9, 9, 0.25);
        c.gaussian_blur(1.3);
        assert!(c.data.iter().all(|v| (v - 0.25).abs() < 1e-6));
        let mut d = Canvas::filled(31, 31, 0.0);
        d.set(15, 15, 1.0);
        d.gaussian_blur(1.0);
        let s: f32 = d.data.iter().sum();
        assert!((s - 1.0).abs() < 1e-5);
        // Second moment along x equals sigma² (the kernel is truncated at 3σ: within 1 %).
        let var: f32 = (0..31)
            .flat_map(|y| (0..31).map(move |x| (x, y)))
            .map(|(x, y)| {
                let dx = x as f32 - 15.0;
                d.get(x, y) * dx * dx
            })
            .sum();
        assert!((var - 1.0).abs() < 0.02, "{var}");
    }

    #[test]
    fn bilinear_interpolates_and_rejects_outside() {
        let mut c = Canvas::filled(3, 2, 0.0);
        c.set(1, 0, 1.0);
        assert_eq!(c.sample_bilinear([0.5, 0.0]), Some(0.5));
        assert_eq!(c.sample_bilinear([1.0, 0.5]), Some(0.5));
        assert_eq!(c.sample_bilinear([2.0, 1.0]), Some(0.0));
        assert_eq!(c.sample_bilinear([2.01, 1.0]), None);
        assert_eq!(c.sample_bilinear([-0.01, 0.0]), None);
    }

    #[test]
    fn box_approximation_has_the_gaussian_variance() {
        for sigma in [2.0f64, 5.5, 12.0] {
            let sizes = box_sizes_for_gaussian(sigma, 3);
            assert!(sizes.iter().all(|k| k % 2 == 1));
            let var: f64 = sizes.iter().map(|&k| ((k * k) as f64 - 1.0) / 12.0).sum();
            assert!((var.sqrt() - sigma).abs() / sigma < 0.1, "sigma {sigma}: {sizes:?}");
            let mut d = Canvas::filled(201, 1, 0.0);
            d.set(100, 0, 1.0);
            d.gaussian_blur_fast(sigma);
            let m2: f32 = (0..201).map(|x| d.get(x, 0) * (x as f32 - 100.0).powi(2)).sum();
            assert!(((m2 as f64).sqrt() - var.sqrt()).abs() < 0.05, "{m2} vs {var}");
        }
    }

    #[test]
    fn opencv_sigma_known_value() {
        assert!((opencv_sigma_for_kernel(21) - 3.5).abs() < 1e-12);
    }
}
