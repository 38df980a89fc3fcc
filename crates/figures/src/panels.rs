//! Titled rows of image panels, a colour map for non-negative values with its colour bar, and
//! caption strips under a figure.

use crate::chart::plot_err;
use crate::font::{ensure, FAMILY};
use anyhow::Result;
use image::{Rgb, RgbImage};
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

/// Colour of pixels a colour map leaves out (outside a mask): mid grey, not on the Viridis map.
pub const MASKED_OUT: Rgb<u8> = Rgb([128, 128, 128]);
/// White space between panels, pixels.
pub const GAP: u32 = 8;
/// Height of a panel's title strip, pixels.
pub const PANEL_TITLE: u32 = 22;
/// Height of a figure's title strip, pixels.
pub const FIGURE_TITLE: u32 = 28;
/// Font size of caption lines, pixels.
const CAPTION_FONT: u32 = 13;

/// Height in pixels of one caption line of [`with_caption`].
pub fn caption_line_height() -> u32 {
    CAPTION_FONT + 4
}

/// Draw `text` on `img` with its top-left corner at `(x, y)`, `size` px high, in `colour`; anything
/// outside the image is clipped.
pub fn draw_text(img: &mut RgbImage, x: i32, y: i32, text: &str, size: u32, colour: Rgb<u8>) -> Result<()> {
    ensure()?;
    let (w, h) = img.dimensions();
    let root = BitMapBackend::with_buffer(img.as_mut(), (w, h)).into_drawing_area();
    let style = (FAMILY, size).into_font().color(&RGBColor(colour[0], colour[1], colour[2]));
    root.draw(&Text::new(text.to_string(), (x, y), style)).map_err(plot_err)?;
    root.present().map_err(plot_err)?;
    Ok(())
}

/// The panels side by side with [`GAP`] px of white between them, each under its title, all under
/// `title` when given; panels of different heights are top-aligned.
pub fn titled_row(title: Option<&str>, panels: &[(&str, &RgbImage)]) -> Result<RgbImage> {
    let top = if title.is_some() { FIGURE_TITLE } else { 0 };
    let h = top + PANEL_TITLE + panels.iter().map(|p| p.1.height()).max().unwrap_or(0);
    let w = panels.iter().map(|p| p.1.width()).sum::<u32>() + GAP * panels.len().saturating_sub(1) as u32;
    let mut out = RgbImage::from_pixel(w.max(1), h, Rgb([255, 255, 255]));
    if let Some(t) = title {
        draw_text(&mut out, 4, 5, t, 17, Rgb([0, 0, 0]))?;
    }
    let mut x0 = 0;
    for (name, img) in panels {
        draw_text(&mut out, x0 as i32 + 2, top as i32 + 4, name, 14, Rgb([0, 0, 0]))?;
        image::imageops::replace(&mut out, *img, x0 as i64, (top + PANEL_TITLE) as i64);
        x0 += img.width() + GAP;
    }
    Ok(out)
}

/// Viridis colour of `v / max` (clamped to `[0, 1]`); `max` ≤ 0 maps everything to the low end.
pub fn viridis(v: f64, max: f64) -> Rgb<u8> {
    let t = if max > 0.0 { (v / max).clamp(0.0, 1.0) } else { 0.0 };
    let c = ViridisRGB::get_color(t as f32);
    Rgb([c.0, c.1, c.2])
}

/// `width × height` values (row-major, `None` outside a mask) in Viridis colours scaled to
/// `[0, max]`, [`MASKED_OUT`] where `None`.
pub fn heat_map(values: &[Option<f64>], width: u32, height: u32, max: f64) -> RgbImage {
    assert_eq!(values.len(), (width * height) as usize, "one value per pixel");
    RgbImage::from_fn(width, height, |x, y| match values[(y * width + x) as usize] {
        Some(v) => viridis(v, max),
        None => MASKED_OUT,
    })
}

/// A vertical colour bar for [`heat_map`]'s `[0, max]`, `height` px high: the colours from `max`
/// (top) to 0 (bottom) in an 18-px strip, tick values on its right, `unit` above it.
pub fn colour_bar(height: u32, max: f64, unit: &str) -> Result<RgbImage> {
    ensure()?;
    let (w, strip) = (78u32, 18u32);
    let mut out = RgbImage::from_pixel(w, height.max(32), Rgb([255, 255, 255]));
    let (top, bottom) = (18u32, out.height() - 8);
    let span = (bottom - top).max(1) as f64;
    for y in top..=bottom {
        let c = viridis((bottom - y) as f64 / span * max, max);
        for x in 2..2 + strip {
            out.put_pixel(x, y, c);
        }
    }
    draw_text(&mut out, 2, 2, unit, 12, Rgb([0, 0, 0]))?;
    for i in 0..=4 {
        let v = max * i as f64 / 4.0;
        let y = bottom as f64 - i as f64 / 4.0 * span;
        for x in 2 + strip..2 + strip + 5 {
            out.put_pixel(x, y as u32, Rgb([0, 0, 0]));
        }
        let label = if max >= 10.0 { format!("{v:.0}") } else { format!("{v:.1}") };
        draw_text(&mut out, (strip + 9) as i32, y as i32 - 6, &label, 12, Rgb([0, 0, 0]))?;
    }
    Ok(out)
}

/// `img` with a dark strip below it holding one caption line per entry, each in its colour (the
/// legends and titles of match and detection figures).
pub fn with_caption(img: &RgbImage, lines: &[(String, Rgb<u8>)]) -> Result<RgbImage> {
    let line = caption_line_height();
    let h = img.height() + line * lines.len() as u32 + 6;
    let mut out = RgbImage::from_pixel(img.width(), h, Rgb([24, 24, 24]));
    image::imageops::replace(&mut out, img, 0, 0);
    for (i, (text, colour)) in lines.iter().enumerate() {
        draw_text(&mut out, 4, (img.height() + 4 + i as u32 * line) as i32, text, CAPTION_FONT, *colour)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GREEN: Rgb<u8> = Rgb([0, 220, 0]);
    const RED: Rgb<u8> = Rgb([230, 0, 0]);

    /// Pixels of `img` in rows `y0..y1` whose colour is close to `c` (antialiased text blends).
    fn near(img: &RgbImage, y0: u32, y1: u32, c: Rgb<u8>) -> usize {
        (y0..y1)
            .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let p = img.get_pixel(x, y);
                (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() < 40)
            })
            .count()
    }

    #[test]
    fn captions_add_a_strip_of_text_in_each_colour() {
        let img = RgbImage::from_pixel(240, 50, Rgb([200, 200, 200]));
        let out = with_caption(&img, &[("inliers 12".into(), GREEN), ("outliers 3".into(), RED)]).unwrap();
        let line = caption_line_height();
        assert_eq!(out.dimensions(), (240, 50 + 2 * line + 6));
        assert_eq!(out.get_pixel(10, 10), &Rgb([200, 200, 200]), "the figure itself is untouched");
        let (green, red) = (near(&out, 54, 54 + line, GREEN), near(&out, 54, 54 + line, RED));
        assert!(
            green > 20 && red * 10 < green,
            "the first line is drawn in green ({green} green, {red} red)"
        );
        assert!(near(&out, 54 + line, 54 + 2 * line, RED) > 20, "the second in red");
    }

    #[test]
    fn heat_map_spans_viridis_and_greys_the_masked_out() {
        let values = [Some(0.0), Some(5.0), Some(10.0), None];
        let img = heat_map(&values, 2, 2, 10.0);
        assert_eq!(*img.get_pixel(0, 0), viridis(0.0, 1.0));
        assert_eq!(*img.get_pixel(0, 1), viridis(1.0, 1.0));
        assert_ne!(img.get_pixel(0, 0), img.get_pixel(0, 1), "the two ends differ");
        assert_eq!(*img.get_pixel(1, 1), MASKED_OUT);
        // Viridis runs dark purple → yellow: the top end is the brighter
        let lum = |p: &Rgb<u8>| p[0] as u32 + p[1] as u32 + p[2] as u32;
        assert!(lum(img.get_pixel(0, 1)) > lum(img.get_pixel(0, 0)) + 200);
    }

    #[test]
    fn colour_bar_runs_from_max_at_the_top_to_zero_at_the_bottom() {
        let bar = colour_bar(200, 40.0, "grey lv").unwrap();
        assert_eq!(bar.height(), 200);
        assert_eq!(*bar.get_pixel(5, 18), viridis(40.0, 40.0));
        assert_eq!(*bar.get_pixel(5, 192), viridis(0.0, 40.0));
        let dark = (20..bar.width()).flat_map(|x| (0..200).map(move |y| (x, y)));
        let ink = dark.filter(|&(x, y)| bar.get_pixel(x, y)[0] < 100).count();
        assert!(ink > 60, "tick values are written beside the strip ({ink} dark pixels)");
    }

    #[test]
    fn titled_rows_keep_each_panel_and_write_titles_above() {
        let a = RgbImage::from_pixel(30, 20, Rgb([10, 200, 10]));
        let b = RgbImage::from_pixel(40, 10, Rgb([200, 10, 10]));
        let out = titled_row(Some("Figure"), &[("panel a", &a), ("b", &b)]).unwrap();
        assert_eq!(out.dimensions(), (30 + GAP + 40, FIGURE_TITLE + PANEL_TITLE + 20));
        let y0 = FIGURE_TITLE + PANEL_TITLE;
        assert_eq!(*out.get_pixel(5, y0 + 5), Rgb([10, 200, 10]));
        assert_eq!(*out.get_pixel(30 + GAP + 5, y0 + 5), Rgb([200, 10, 10]));
        assert_eq!(*out.get_pixel(31, y0 + 5), Rgb([255, 255, 255]), "the gap is white");
        let ink = |y0: u32, y1: u32| near(&out, y0, y1, Rgb([0, 0, 0]));
        assert!(ink(0, FIGURE_TITLE) > 10, "the figure title is written");
        assert!(ink(FIGURE_TITLE, y0) > 10, "the panel titles are written");
    }
}
