//! What the paper's Figure 3 shows for one warp: the original image, the warped one, the warped one
//! unwarped back, and their |difference| inside the mask of pixels that survive the round trip.
//! Only the panels' images are computed here; the figure with its titles and colour bar is drawn
//! by `benchmarks::figure3` (through the `figures` crate).

use crate::{remap_u8, FisheyeWarp, Mask, PixelMapBuf};
use image::{GrayImage, Luma};

/// The panels of Figure 3, all of the original's size.
pub struct Figure3Panels {
    pub original: GrayImage,
    /// `I′(x) = I(F(x))` on the warped grid.
    pub warped: GrayImage,
    /// `I′` sampled back onto the original grid.
    pub unwarped: GrayImage,
    /// `|I − unwarped|` inside the mask, 0 outside, grey levels.
    pub difference: GrayImage,
    /// 255 where the pixel survives the round trip ([`Mask::unwarped`]), 0 elsewhere.
    pub mask: GrayImage,
    /// Mean `|I − unwarped|` inside the mask, grey levels (NaN for an empty mask).
    pub mean: f64,
}

/// Figure 3's panels of `grey` under `warp`.
pub fn figure_panels(grey: &GrayImage, warp: &FisheyeWarp) -> Figure3Panels {
    let warped = remap_u8(grey, PixelMapBuf::warp_map(warp).view());
    let unwarped = remap_u8(&warped, PixelMapBuf::unwarp_map(warp).view());
    let inside = Mask::unwarped(warp);
    let (mut sum, mut n) = (0u64, 0u64);
    let difference = GrayImage::from_fn(grey.width(), grey.height(), |x, y| {
        if !inside.get(x, y) {
            return Luma([0]);
        }
        let d = grey.get_pixel(x, y)[0].abs_diff(unwarped.get_pixel(x, y)[0]);
        sum += d as u64;
        n += 1;
        Luma([d])
    });
    let mask = GrayImage::from_fn(grey.width(), grey.height(), |x, y| {
        Luma([if inside.get(x, y) { 255 } else { 0 }])
    });
    let mean = if n == 0 { f64::NAN } else { sum as f64 / n as f64 };
    Figure3Panels { original: grey.clone(), warped, unwarped, difference, mask, mean }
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
        let p = figure_panels(&grey, &warp);
        assert_eq!(p.warped, grey);
        assert_eq!(p.unwarped, grey);
        assert_eq!(p.mean, 0.0);
        assert!(p.difference.pixels().all(|d| d[0] == 0));
        assert_eq!(p.mask.get_pixel(16, 16)[0], 255, "the centre survives the round trip");
    }
}
