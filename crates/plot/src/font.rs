//! The bundled font, registered once with plotters' `ab_glyph` text renderer.
//!
//! No system font is looked up: DejaVu Sans (its licence is in `assets/fonts/` at the root
//! of the workspace) is compiled into the crate and registered under the family name
//! `sans-serif`, which is the only family the figures use. Bold and italic requests fall
//! back to the same face. SVG files name the family `sans-serif` and are laid out with this
//! font's metrics.

use std::sync::OnceLock;

use ab_glyph::FontRef;
use plotters::style::{register_font, FontStyle};

use crate::error::PlotError;

/// The family name under which the bundled font is registered and by which figures ask for it.
pub const FONT_FAMILY: &str = "sans-serif";

/// DejaVu Sans Book (see `assets/fonts/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The bundled font as `ab_glyph` reads it (for the text this crate lays out itself);
/// `None` if it cannot be parsed, which [`ensure_font`] reports.
pub(crate) fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(DEJAVU_SANS).ok())
        .as_ref()
}

static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();

/// Registers the bundled font with plotters, once per process; later calls only return the
/// outcome of the first. Every rendering function calls this itself.
pub fn ensure_font() -> Result<(), PlotError> {
    REGISTERED
        .get_or_init(|| {
            register_font(FONT_FAMILY, FontStyle::Normal, DEJAVU_SANS)
                .map_err(|_| "the bundled DejaVuSans.ttf could not be parsed".to_string())
        })
        .clone()
        .map_err(|message| PlotError::Font { message })
}
