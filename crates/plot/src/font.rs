//! The bundled font, registered once with plotters' `ab_glyph` text renderer.
//!
//! No system font is looked up: DejaVu Sans (its licence is in `assets/fonts/`) is compiled
//! into the crate and registered under the family name `sans-serif`, which is the only
//! family the figures use. Bold and italic requests fall back to the same face. SVG files
//! name the family `sans-serif` and are laid out with this font's metrics.

use std::sync::OnceLock;

use plotters::style::{register_font, FontStyle};

use crate::error::ReportError;

/// The family name under which the bundled font is registered and by which figures ask for it.
pub const FONT_FAMILY: &str = "sans-serif";

/// DejaVu Sans Book (see `assets/fonts/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");

/// The bytes of the bundled font.
pub(crate) fn font_bytes() -> &'static [u8] {
    DEJAVU_SANS
}

static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();

/// Registers the bundled font with plotters, once per process; later calls only return the
/// outcome of the first. Every rendering function calls this itself.
pub fn ensure_font() -> Result<(), ReportError> {
    REGISTERED
        .get_or_init(|| {
            register_font(FONT_FAMILY, FontStyle::Normal, DEJAVU_SANS)
                .map_err(|_| "the bundled DejaVuSans.ttf could not be parsed".to_string())
        })
        .clone()
        .map_err(|message| ReportError::Font { message })
}
