//! The paper's Figure 3 for one warp, titled, with the |difference| in colour and its colour bar.

use crate::panels::{colour_bar, heat_map, titled_row};
use anyhow::{ensure, Result};
use image::{DynamicImage, GrayImage, RgbImage};

/// What Figure 3 shows, all of one size: the original image `I`, the warped `I′`, `I′` unwarped back
/// onto `I`'s grid, `|I − unwarped|` in grey levels, and the mask of pixels that survive the round
/// trip (non-zero inside); `mean` is the mean |difference| inside the mask, grey levels.
pub struct WarpPanels<'a> {
    pub original: &'a GrayImage,
    pub warped: &'a GrayImage,
    pub unwarped: &'a GrayImage,
    pub difference: &'a GrayImage,
    pub mask: &'a GrayImage,
    pub mean: f64,
}

/// Figure 3: the four panels under their titles, the |difference| in Viridis colours scaled to its
/// largest value inside the mask (at least 1 grey level; mid grey outside the mask) with its colour
/// bar, and the mean |difference| in the figure's title.
pub fn warp_figure(p: &WarpPanels) -> Result<RgbImage> {
    let (w, h) = p.original.dimensions();
    for (name, img) in
        [("warped", p.warped), ("unwarped", p.unwarped), ("difference", p.difference), ("mask", p.mask)]
    {
        ensure!(img.dimensions() == (w, h), "Figure 3: the {name} panel is not {w}×{h}");
    }
    let values: Vec<Option<f64>> =
        p.difference.pixels().zip(p.mask.pixels()).map(|(d, m)| (m[0] != 0).then_some(d[0] as f64)).collect();
    let max = values.iter().flatten().fold(1.0f64, |a, &b| a.max(b));
    let heat = heat_map(&values, w, h, max);
    let rgb = |g: &GrayImage| DynamicImage::ImageLuma8(g.clone()).to_rgb8();
    let (o, wa, u) = (rgb(p.original), rgb(p.warped), rgb(p.unwarped));
    let bar = colour_bar(h, max, "grey lv")?;
    let title = format!(
        "Figure 3: mean |original − unwarped| inside the mask {:.2} grey levels (grey: outside the mask)",
        p.mean
    );
    titled_row(
        Some(&title),
        &[
            ("original", &o),
            ("warped", &wa),
            ("unwarped back", &u),
            ("|original − unwarped|", &heat),
            ("", &bar),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::panels::{viridis, FIGURE_TITLE, GAP, MASKED_OUT, PANEL_TITLE};
    use image::Luma;

    #[test]
    fn figure3_places_every_panel_and_scales_the_difference_to_its_maximum() {
        let (w, h) = (64, 48);
        let grey = GrayImage::from_fn(w, h, |x, y| Luma([(x * 3 + y) as u8]));
        let diff = GrayImage::from_fn(w, h, |x, _| Luma([if x < 32 { 0 } else { 20 }]));
        let mask = GrayImage::from_fn(w, h, |_, y| Luma([if y < 40 { 255 } else { 0 }]));
        let p = WarpPanels {
            original: &grey,
            warped: &grey,
            unwarped: &grey,
            difference: &diff,
            mask: &mask,
            mean: 10.0,
        };
        let fig = warp_figure(&p).unwrap();
        let y0 = FIGURE_TITLE + PANEL_TITLE;
        assert_eq!(fig.height(), y0 + h);
        assert!(fig.width() > 4 * w + 3 * GAP, "a colour bar follows the panels");
        let g = grey.get_pixel(10, 5)[0];
        assert_eq!(*fig.get_pixel(10, y0 + 5), image::Rgb([g, g, g]), "original in grey");
        let x3 = 3 * (w + GAP);
        assert_eq!(*fig.get_pixel(x3 + 5, y0 + 5), viridis(0.0, 20.0), "0 at the bottom of the map");
        assert_eq!(*fig.get_pixel(x3 + 40, y0 + 5), viridis(20.0, 20.0), "the maximum at the top");
        assert_eq!(*fig.get_pixel(x3 + 40, y0 + 45), MASKED_OUT, "outside the mask");
        let wrong = GrayImage::new(w, h + 1);
        let bad = WarpPanels { mask: &wrong, ..p };
        assert!(warp_figure(&bad).unwrap_err().to_string().contains("mask"));
    }
}
