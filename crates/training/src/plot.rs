//! The loss-curve figure, drawn directly on pixels: per-step loss (light) and its moving average
//! (dark) against the step, log-scaled loss axis, with tick marks at every power of ten.

use anyhow::Result;
use image::{Rgb, RgbImage};
use std::path::Path;

const W: u32 = 900;
const H: u32 = 450;
const M: u32 = 40;

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, c);
        }
    }
}

/// A `900 × 450` RGB figure of `losses[i]` at step `steps[i]` (non-positive losses are skipped).
pub fn loss_curve(steps: &[u64], losses: &[f64]) -> RgbImage {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let pts: Vec<(f64, f64)> = steps
        .iter()
        .zip(losses)
        .filter(|(_, &l)| l > 0.0 && l.is_finite())
        .map(|(&s, &l)| (s as f64, l.log10()))
        .collect();
    let black = Rgb([0, 0, 0]);
    let (x0, y0, x1, y1) = (M as f64, (H - M) as f64, (W - M / 2) as f64, (M / 2) as f64);
    line(&mut img, (x0, y0), (x1, y0), black);
    line(&mut img, (x0, y0), (x0, y1), black);
    if pts.is_empty() {
        return img;
    }
    let smax = pts.iter().map(|p| p.0).fold(1.0f64, f64::max);
    let smin = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min).min(smax - 1.0);
    let lmin = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min).floor();
    let lmax = pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max).ceil().max(lmin + 1.0);
    let px = |p: (f64, f64)| {
        (x0 + (p.0 - smin) / (smax - smin) * (x1 - x0), y0 - (p.1 - lmin) / (lmax - lmin) * (y0 - y1))
    };
    let mut e = lmin;
    while e <= lmax + 1e-9 {
        let y = px((smin, e)).1;
        line(&mut img, (x0 - 6.0, y), (x0, y), black);
        line(&mut img, (x0 + 1.0, y), (x1, y), Rgb([230, 230, 230]));
        e += 1.0;
    }
    for w in pts.windows(2) {
        line(&mut img, px(w[0]), px(w[1]), Rgb([170, 190, 230]));
    }
    let k = (pts.len() / 50).max(1);
    let avg: Vec<(f64, f64)> = (0..pts.len())
        .map(|i| {
            let lo = i.saturating_sub(k);
            let hi = (i + k + 1).min(pts.len());
            let m = pts[lo..hi].iter().map(|p| 10f64.powf(p.1)).sum::<f64>() / (hi - lo) as f64;
            (pts[i].0, m.log10())
        })
        .collect();
    for w in avg.windows(2) {
        line(&mut img, px(w[0]), px(w[1]), Rgb([20, 40, 160]));
    }
    img
}

/// Draw [`loss_curve`] and write it as PNG to `path`, atomically.
pub fn save_loss_curve(path: &Path, steps: &[u64], losses: &[f64]) -> Result<()> {
    save_png(path, &loss_curve(steps, losses))
}

fn save_png(path: &Path, img: &RgbImage) -> Result<()> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    atomic_file::write_bytes(path, &bytes)
}

/// Colours of [`score_curves`]' series, in order: blue, orange, green, red.
pub const SERIES_COLOURS: [Rgb<u8>; 4] =
    [Rgb([31, 90, 180]), Rgb([230, 120, 20]), Rgb([40, 150, 60]), Rgb([200, 30, 40])];

/// A `900 × 450` RGB figure of scores in `[0, 1]` against the step: one polyline per series (colour
/// `SERIES_COLOURS[i]`, points where a value is missing skipped), grid lines every 0.1.
pub fn score_curves(steps: &[u64], series: &[Vec<Option<f64>>]) -> RgbImage {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let black = Rgb([0, 0, 0]);
    let (x0, y0, x1, y1) = (M as f64, (H - M) as f64, (W - M / 2) as f64, (M / 2) as f64);
    for i in 0..=10 {
        let y = y0 - i as f64 / 10.0 * (y0 - y1);
        line(&mut img, (x0 - if i % 5 == 0 { 6.0 } else { 3.0 }, y), (x0, y), black);
        line(&mut img, (x0 + 1.0, y), (x1, y), Rgb([230, 230, 230]));
    }
    line(&mut img, (x0, y0), (x1, y0), black);
    line(&mut img, (x0, y0), (x0, y1), black);
    let (smin, smax) = match (steps.iter().min(), steps.iter().max()) {
        (Some(&a), Some(&b)) => (a as f64, (b as f64).max(a as f64 + 1.0)),
        _ => return img,
    };
    let px = |s: u64, v: f64| {
        let v = v.clamp(0.0, 1.0);
        (x0 + (s as f64 - smin) / (smax - smin) * (x1 - x0), y0 - v * (y0 - y1))
    };
    for (k, values) in series.iter().enumerate() {
        let c = SERIES_COLOURS[k % SERIES_COLOURS.len()];
        let pts: Vec<(f64, f64)> = steps
            .iter()
            .zip(values)
            .filter_map(|(&s, v)| v.filter(|v| v.is_finite()).map(|v| px(s, v)))
            .collect();
        for w in pts.windows(2) {
            line(&mut img, w[0], w[1], c);
        }
        for p in &pts {
            for d in [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0), (0.0, 0.0)] {
                line(&mut img, (p.0 + d.0, p.1 + d.1), (p.0 + d.0, p.1 + d.1), c);
            }
        }
    }
    img
}

/// Draw [`score_curves`] and write it as PNG to `path`, atomically.
pub fn save_score_curves(path: &Path, steps: &[u64], series: &[Vec<Option<f64>>]) -> Result<()> {
    save_png(path, &score_curves(steps, series))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn score_curves_put_each_value_at_its_height() {
        // series 0 constant 0.5, series 1 rising 0 → 1 with a gap in the middle (0.5 there too, but
        // drawn along the line only: its joint is at the ends)
        let steps = [100, 200, 300];
        let series = vec![vec![Some(0.5); 3], vec![Some(0.0), None, Some(1.0)]];
        let img = score_curves(&steps, &series);
        let (y0, y1) = ((H - M) as f64, (M / 2) as f64);
        let mid_y = (y0 - 0.5 * (y0 - y1)) as u32;
        let mid_x = (M as f64 + 0.5 * ((W - M / 2) as f64 - M as f64)) as u32;
        // series 1 crosses the middle after series 0 is drawn: series 0's point shows beside it
        assert_eq!(*img.get_pixel(mid_x, mid_y - 1), SERIES_COLOURS[0], "0.5 at the middle step");
        let right_top = img.get_pixel(W - M / 2, y1 as u32);
        assert_eq!(*right_top, SERIES_COLOURS[1], "1.0 at the last step");
        let away = (y0 - 0.85 * (y0 - y1)) as u32;
        assert_eq!(*img.get_pixel(mid_x, away), Rgb([255, 255, 255]), "blank away from the curves");
        // no steps: axes only
        let empty = score_curves(&[], &[]);
        assert_eq!(empty.dimensions(), (W, H));
    }
}
