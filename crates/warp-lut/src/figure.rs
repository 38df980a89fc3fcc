//! The paper's Figure 3 for one warp: the original image, the warped one, the warped one unwarped
//! back, and their |difference| inside the mask of pixels that survive the round trip.

use crate::{remap_u8, FisheyeWarp, Mask, PixelMapBuf};
use image::{GrayImage, Luma};

/// The four panels (original, warped, unwarped, |original − unwarped| inside the mask, 0 outside)
/// and the mean |difference| inside the mask, grey levels.
pub fn figure_panels(grey: &GrayImage, warp: &FisheyeWarp) -> ([GrayImage; 4], f64) {
    let warped = remap_u8(grey, PixelMapBuf::warp_map(warp).view());
    let unwarped = remap_u8(&warped, PixelMapBuf::unwarp_map(warp).view());
    let mask = Mask::unwarped(warp);
    let (mut sum, mut n) = (0u64, 0u64);
    let diff = GrayImage::from_fn(grey.width(), grey.height(), |x, y| {
        if !mask.get(x, y) {
            return Luma([0]);
        }
        let d = grey.get_pixel(x, y)[0].abs_diff(unwarped.get_pixel(x, y)[0]);
        sum += d as u64;
        n += 1;
        Luma([d])
    });
    let mean = if n == 0 { f64::NAN } else { sum as f64 / n as f64 };
    ([grey.clone(), warped, unwarped, diff], mean)
}

/// Panels side by side with `gap` white columns between them.
pub fn concat_horizontal(panels: &[GrayImage], gap: u32) -> GrayImage {
    let h = panels.iter().map(|p| p.height()).max().unwrap_or(0);
    let w = panels.iter().map(|p| p.width()).sum::<u32>() + gap * panels.len().saturating_sub(1) as u32;
    let mut out = GrayImage::from_pixel(w, h, Luma([255]));
    let mut x0 = 0;
    for p in panels {
        image::imageops::replace(&mut out, p, x0 as i64, 0);
        x0 += p.width() + gap;
    }
    out
}

/// Figure 3 as one image (the four panels with 4-px white gaps) and the mean |original − unwarped|
/// inside the mask, grey levels.
pub fn figure3(grey: &GrayImage, warp: &FisheyeWarp) -> (GrayImage, f64) {
    let (panels, mean) = figure_panels(grey, warp);
    (concat_horizontal(&panels, 4), mean)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fisheye_camera::FisheyeCamera;

    #[test]
    fn figure_of_identity_warp_has_zero_difference() {
        let cam = FisheyeCamera::new(&[20.0], [15.5, 15.5], 1.0, [32, 32]).unwrap();
        let warp = FisheyeWarp::new(cam, crate::WarpParams::IDENTITY).unwrap();
        let grey = GrayImage::from_fn(32, 32, |x, y| Luma([(x * 5 + y * 3) as u8]));
        let (panels, mean) = figure_panels(&grey, &warp);
        assert_eq!(panels[1], grey);
        assert_eq!(panels[2], grey);
        assert_eq!(mean, 0.0);
        let fig = concat_horizontal(&panels, 4);
        assert_eq!(fig.get_pixel(33, 0)[0], 255, "gap is white");
        assert_eq!(*fig.get_pixel(36 + 3, 2), *grey.get_pixel(3, 2));
    }
}
