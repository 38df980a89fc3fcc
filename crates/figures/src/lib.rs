//! Figures a person can read. Every figure of the project that carries text is drawn here, with
//! [plotters] on RGB bitmaps and one embedded font (Hack, from `epaint_default_fonts`; MIT and
//! Bitstream Vera licences), so no system font or font library is needed.
//!
//! - [`chart::training_curves`]: the loss per step with its running mean (log axis) and, beside it,
//!   the held-out validation scores against the step, with axes, tick values and legends;
//! - [`panels`]: titled rows of image panels, a colour map for non-negative values with its colour
//!   bar, caption strips under a figure (legends of match and detection figures);
//! - [`warp_figure`]: the paper's Figure 3 (original, warped, unwarped, scaled |difference|).
//!
//! Coordinates are pixels of the output image, origin top-left.

pub mod chart;
mod font;
pub mod panels;
mod warp;

pub use chart::{training_curves, Series};
pub use panels::{caption_line_height, colour_bar, heat_map, titled_row, with_caption, MASKED_OUT};
pub use warp::{warp_figure, WarpPanels};
