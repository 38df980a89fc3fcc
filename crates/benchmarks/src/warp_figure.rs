//! The paper's Figure 3 for one warp, drawn: `warp_lut::figure`'s panels (original, warped,
//! unwarped back, |difference| inside the round-trip mask) composed by `figures::warp_figure`
//! with their titles and colour bar. `eval-robotcar` puts it in its report; `warp-figure` writes it.

use anyhow::Result;
use image::{GrayImage, RgbImage};
use warp_lut::figure::figure_panels;
use warp_lut::FisheyeWarp;

/// Figure 3 of `grey` under `warp`, drawn, and the mean |original − unwarped| inside the mask.
pub fn figure3(grey: &GrayImage, warp: &FisheyeWarp) -> Result<(RgbImage, f64)> {
    let p = figure_panels(grey, warp);
    let view = figures::WarpPanels {
        original: &p.original,
        warped: &p.warped,
        unwarped: &p.unwarped,
        difference: &p.difference,
        mask: &p.mask,
        mean: p.mean,
    };
    Ok((figures::warp_figure(&view)?, p.mean))
}
