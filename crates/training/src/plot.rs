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
    let mut bytes = Vec::new();
    loss_curve(steps, losses).write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    atomic_file::write_bytes(path, &bytes)
}
