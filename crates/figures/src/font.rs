//! The one embedded font, registered with plotters once per process.

use plotters::style::FontStyle;
use std::sync::OnceLock;

/// The family name every figure asks plotters for.
pub(crate) const FAMILY: &str = "sans-serif";

/// Register the embedded font (first call) and report whether it could be read.
pub(crate) fn ensure() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FAMILY, FontStyle::Normal, epaint_default_fonts::HACK_REGULAR)
                .map_err(|_| "the embedded figure font could not be read".to_string())
        })
        .clone()
        .map_err(anyhow::Error::msg)
}
