//! The training figure: loss against the step, and the held-out validation scores beside it.

use crate::font::{ensure, FAMILY};
use anyhow::{anyhow, Result};
use image::RgbImage;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Width and height of one chart panel, pixels.
pub const PANEL: (u32, u32) = (720, 460);

/// Colours of the validation series, in order (blue, orange, green, red, then again).
pub const SERIES_COLOURS: [RGBColor; 4] =
    [RGBColor(31, 90, 180), RGBColor(230, 120, 20), RGBColor(40, 150, 60), RGBColor(200, 30, 40)];
/// Colour of the per-step loss.
pub const LOSS_COLOUR: RGBColor = RGBColor(170, 190, 230);
/// Colour of the loss's running mean.
pub const MEAN_COLOUR: RGBColor = RGBColor(20, 40, 160);

/// One named series of `(step, value)` points; values that are not finite are skipped.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(u64, f64)>,
}

/// The training figure, `title` on top: on the left the loss at each logged step (light) and its
/// running mean over ±2 % of the steps (dark), log-scaled loss axis; on the right, when any
/// `validation` series has a point, each series against the step on a `[0, 1]` axis, with markers
/// and a legend. Non-positive or non-finite losses are left out; with none left the loss panel is
/// an empty frame saying so. The image is `PANEL` wide per panel, plus a title strip.
pub fn training_curves(
    title: &str,
    steps: &[u64],
    losses: &[f64],
    validation: &[Series],
) -> Result<RgbImage> {
    ensure()?;
    let has_validation = validation.iter().any(|s| s.points.iter().any(|p| p.1.is_finite()));
    let panels = if has_validation { 2 } else { 1 };
    let (w, h) = (PANEL.0 * panels, PANEL.1 + 36);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root.titled(title, (FAMILY, 22)).map_err(plot_err)?;
        let areas = root.split_evenly((1, panels as usize));
        loss_panel(&areas[0], steps, losses)?;
        if has_validation {
            validation_panel(&areas[1], validation)?;
        }
        root.present().map_err(plot_err)?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow!("figure buffer of the wrong size"))
}

pub(crate) fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing a figure: {e:?}")
}

/// Step axis range: the logged steps, widened to at least one step.
fn step_range(steps: impl Iterator<Item = u64> + Clone) -> (f64, f64) {
    let lo = steps.clone().min().unwrap_or(0) as f64;
    let hi = steps.max().unwrap_or(1) as f64;
    (lo, hi.max(lo + 1.0))
}

/// Running mean of `values` over a centred window of ±`half` entries.
pub fn running_mean(values: &[f64], half: usize) -> Vec<f64> {
    let mut prefix = vec![0.0; values.len() + 1];
    for (i, v) in values.iter().enumerate() {
        prefix[i + 1] = prefix[i] + v;
    }
    (0..values.len())
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(half), (i + half + 1).min(values.len()));
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// Tick label: integers without decimals, others with up to three significant decimals.
fn tidy(v: f64) -> String {
    if v == v.round() && v.abs() < 1e9 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn loss_panel(area: &DrawingArea<BitMapBackend, Shift>, steps: &[u64], losses: &[f64]) -> Result<()> {
    let kept: Vec<(u64, f64)> =
        steps.iter().zip(losses).filter(|(_, l)| l.is_finite() && **l > 0.0).map(|(s, l)| (*s, *l)).collect();
    let (x0, x1) = step_range(kept.iter().map(|p| p.0));
    let lo = kept.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let hi = kept.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let (y0, y1) = if kept.is_empty() {
        (0.1, 10.0)
    } else {
        (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0)))
    };
    let caption = if kept.is_empty() { "loss (none logged)" } else { "training loss" };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FAMILY, 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
        .map_err(plot_err)?;
    axes(&mut chart, "loss (log scale)")?;
    if kept.is_empty() {
        return Ok(());
    }
    let xy = |i: usize, v: f64| (kept[i].0 as f64, v);
    chart
        .draw_series(LineSeries::new((0..kept.len()).map(|i| xy(i, kept[i].1)), &LOSS_COLOUR))
        .map_err(plot_err)?
        .label("loss per step")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], LOSS_COLOUR.stroke_width(3)));
    let values: Vec<f64> = kept.iter().map(|p| p.1).collect();
    let mean = running_mean(&values, (kept.len() / 50).max(1));
    chart
        .draw_series(LineSeries::new((0..kept.len()).map(|i| xy(i, mean[i])), MEAN_COLOUR.stroke_width(2)))
        .map_err(plot_err)?
        .label("running mean (±2 % of the steps)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], MEAN_COLOUR.stroke_width(3)));
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// Grid, ticks with tidy values, and the axis names: `step` below, `y_name` on the left.
fn axes<'a, X, Y>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
    y_name: &str,
) -> Result<()>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc("step")
        .y_desc(y_name)
        .x_label_formatter(&|v| tidy(*v))
        .y_label_formatter(&|v| tidy(*v))
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .draw()
        .map_err(plot_err)
}

fn legend<'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FAMILY, 13))
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .draw()
        .map_err(plot_err)
}

fn validation_panel(area: &DrawingArea<BitMapBackend, Shift>, validation: &[Series]) -> Result<()> {
    let (x0, x1) = step_range(validation.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let pad = ((x1 - x0) * 0.03).max(1.0);
    let mut chart = ChartBuilder::on(area)
        .caption("held-out validation", (FAMILY, 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(64)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), 0f64..1f64)
        .map_err(plot_err)?;
    axes(&mut chart, "score (fraction)")?;
    for (k, s) in validation.iter().enumerate() {
        let c = SERIES_COLOURS[k % SERIES_COLOURS.len()];
        let pts: Vec<(f64, f64)> =
            s.points.iter().filter(|p| p.1.is_finite()).map(|p| (p.0 as f64, p.1.clamp(0.0, 1.0))).collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(plot_err)?
            .label(s.name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(plot_err)?;
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_mean_matches_a_direct_sum() {
        let v = [1.0, 2.0, 6.0, 3.0, 8.0];
        let m = running_mean(&v, 1);
        assert_eq!(m, vec![1.5, 3.0, 11.0 / 3.0, 17.0 / 3.0, 5.5]);
    }

    #[test]
    fn tick_labels_are_tidy() {
        assert_eq!(tidy(2000.0), "2000");
        assert_eq!(tidy(0.25), "0.25");
        assert_eq!(tidy(0.1), "0.1");
    }
}
