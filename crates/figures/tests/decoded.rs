//! The figures as a reader gets them: encoded to PNG, decoded, and checked for their size, a title,
//! and panels that are not blank. Set `FIGURES_OUT` to a folder to keep the PNGs for a look.

use figures::{training_curves, warp_figure, Series, WarpPanels};
use image::{GrayImage, Luma, RgbImage};

fn decode(img: &RgbImage, name: &str) -> RgbImage {
    let bytes = atomic_file::png_bytes(img).unwrap();
    if let Some(dir) = std::env::var_os("FIGURES_OUT") {
        std::fs::write(std::path::Path::new(&dir).join(name), &bytes).unwrap();
    }
    image::load_from_memory(&bytes).unwrap().to_rgb8()
}

/// Pixels in the box `[x0, x1) × [y0, y1)` that are not white.
fn ink(img: &RgbImage, x0: u32, x1: u32, y0: u32, y1: u32) -> usize {
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0 != [255; 3])
        .count()
}

/// Pixels in the box whose colour is within 30 of `c` in every channel.
fn coloured(img: &RgbImage, x0: u32, x1: u32, y0: u32, y1: u32, c: [u8; 3]) -> usize {
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .filter(|&(x, y)| (0..3).all(|i| (img.get_pixel(x, y)[i] as i32 - c[i] as i32).abs() <= 30))
        .count()
}

#[test]
fn training_figure_has_a_loss_panel_and_a_validation_panel_with_their_curves() {
    let steps: Vec<u64> = (0..2000).collect();
    let losses: Vec<f64> =
        steps.iter().map(|&s| 4.0 / (1.0 + s as f64 / 200.0) * (1.0 + 0.3 * (s as f64).sin())).collect();
    let at = |f: fn(f64) -> f64| (1..=4).map(|i| (i * 500, f(i as f64))).collect::<Vec<_>>();
    let validation = vec![
        Series { name: "repeatability, illumination".into(), points: at(|i| 0.8 + 0.02 * i) },
        Series { name: "repeatability, viewpoint".into(), points: at(|i| 0.6 + 0.03 * i) },
        Series { name: "M_c, illumination".into(), points: at(|i| 0.5 + 0.05 * i) },
        Series { name: "M_c, viewpoint".into(), points: at(|i| 0.2 + 0.05 * i) },
    ];
    let fig = decode(
        &training_curves("SuperPoint, fisheye pairs", &steps, &losses, &validation).unwrap(),
        "training.png",
    );
    let (w, h) = fig.dimensions();
    assert_eq!((w, h), (2 * figures::chart::PANEL.0, figures::chart::PANEL.1 + 36));
    assert!(ink(&fig, 0, w, 0, 34) > 200, "the title is written");
    let half = w / 2;
    // each panel's plot area holds its curves: the loss's running mean, every validation colour
    let mean = figures::chart::MEAN_COLOUR;
    assert!(
        coloured(&fig, 0, half, 40, h - 40, [mean.0, mean.1, mean.2]) > 300,
        "the loss's running mean is drawn"
    );
    for c in figures::chart::SERIES_COLOURS {
        assert!(
            coloured(&fig, half, w, 40, h - 40, [c.0, c.1, c.2]) > 100,
            "validation series {c:?} is drawn"
        );
        assert!(
            coloured(&fig, 0, half, 40, h - 40, [c.0, c.1, c.2]) < 20,
            "and only in the validation panel"
        );
    }
    // tick labels and axis names sit left of and below each plot area
    assert!(ink(&fig, 0, 70, 60, h - 60) > 300, "loss ticks and axis name");
    assert!(ink(&fig, half, half + 70, 60, h - 60) > 300, "score ticks and axis name");
    assert!(ink(&fig, 80, half - 20, h - 40, h) > 300, "step ticks and axis name");

    // no validation: one panel; no loss: an empty frame, not an error
    let one = decode(&training_curves("MagicPoint", &steps, &losses, &[]).unwrap(), "magicpoint.png");
    assert_eq!(one.width(), figures::chart::PANEL.0);
    let empty = training_curves("nothing yet", &[], &[], &[]).unwrap();
    assert_eq!(empty.width(), figures::chart::PANEL.0);
}

#[test]
fn figure3_decodes_with_four_titled_panels_and_a_colour_bar() {
    let (w, h) = (96, 80);
    let grey = GrayImage::from_fn(w, h, |x, y| Luma([((x * 7) ^ (y * 5)) as u8]));
    let diff = GrayImage::from_fn(w, h, |x, y| Luma([((x + y) % 30) as u8]));
    let mask = GrayImage::from_fn(w, h, |x, y| {
        Luma([if (x as i32 - 48).pow(2) + (y as i32 - 40).pow(2) < 1600 { 255 } else { 0 }])
    });
    let p = WarpPanels {
        original: &grey,
        warped: &grey,
        unwarped: &grey,
        difference: &diff,
        mask: &mask,
        mean: 7.25,
    };
    let fig = decode(&warp_figure(&p).unwrap(), "figure3.png");
    let top = figures::panels::FIGURE_TITLE + figures::panels::PANEL_TITLE;
    assert_eq!(fig.height(), top + h);
    let gap = figures::panels::GAP;
    assert!(ink(&fig, 0, fig.width(), 0, figures::panels::FIGURE_TITLE) > 200, "the figure title is written");
    for k in 0..4 {
        let x0 = k * (w + gap);
        assert!(ink(&fig, x0, x0 + w, figures::panels::FIGURE_TITLE, top) > 30, "panel {k} has a title");
        assert!(ink(&fig, x0, x0 + w, top, top + h) > (w * h / 2) as usize, "panel {k} is not blank");
    }
    let bar_x = 4 * (w + gap);
    assert!(fig.width() >= bar_x + 40, "a colour bar follows");
    assert!(ink(&fig, bar_x, fig.width(), top, top + h) > 500, "the colour bar is drawn");
}
