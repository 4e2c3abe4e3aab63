//! Figures as files: the drawings of [`uam_plot`] written to `stem.png` and `stem.svg`.
//!
//! `uam-plot` draws a figure into memory; the functions here write its two pictures next
//! to each other, each atomically ([`write_atomic`]), with errors that name the file. The
//! extensions are appended to `stem` (nothing that looks like an extension is replaced),
//! and the directory must exist. Nothing is written for a figure that cannot be drawn.
//!
//! The figure types are `uam-plot`'s, re-exported here and at the crate root.

use std::path::{Path, PathBuf};

pub use uam_plot::{
    decimate_minmax, ensure_font, envelope_panel, palette_color, quantile_sorted, sorted_finite,
    Band, Distribution, EnvelopeGroup, Figure, Format, Panel, PlotError, RGBColor, Rendered,
    Series, Series3, SeriesStyle, FONT_FAMILY, PALETTE,
};

use crate::error::ReportError;
use crate::fsio::write_atomic;

/// `stem` with `suffix` appended (not replacing anything that looks like an extension).
fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// The file of `stem` for one picture: `stem.png` or `stem.svg`.
fn file_of(stem: &Path, format: Format) -> PathBuf {
    with_suffix(stem, &format!(".{}", format.extension()))
}

/// A drawing error of the figure at `stem`, naming the file concerned (the PNG for bad
/// input, which concerns both).
fn report_error(stem: &Path, e: PlotError) -> ReportError {
    match e {
        PlotError::InvalidInput { message } => {
            ReportError::invalid(file_of(stem, Format::Png), message)
        }
        PlotError::Draw { format, message } => ReportError::plot(file_of(stem, format), message),
        PlotError::Font { message } => ReportError::Font { message },
    }
}

/// Writes the two pictures of a drawing to `stem.png` and `stem.svg`, each atomically.
pub fn write_rendered(drawn: &Rendered, stem: &Path) -> Result<(), ReportError> {
    write_atomic(file_of(stem, Format::Png), &drawn.png)?;
    write_atomic(file_of(stem, Format::Svg), drawn.svg.as_bytes())
}

/// Writes a drawing, or turns its error into one that names the file.
fn write_drawing(drawn: Result<Rendered, PlotError>, stem: &Path) -> Result<(), ReportError> {
    write_rendered(&drawn.map_err(|e| report_error(stem, e))?, stem)
}

/// Draws `fig` ([`uam_plot::render`]) into `stem.png` and `stem.svg`. An inconsistent
/// figure ([`Figure::validate`]) is a [`ReportError::InvalidInput`] naming `stem.png`.
pub fn render(fig: &Figure, stem: &Path) -> Result<(), ReportError> {
    write_drawing(uam_plot::render(fig), stem)
}

/// Draws `paths` in one 3-D view ([`uam_plot::render_paths_3d`]) into `stem.png` and
/// `stem.svg`.
pub fn render_paths_3d(title: &str, paths: &[Series3], stem: &Path) -> Result<(), ReportError> {
    write_drawing(uam_plot::render_paths_3d(title, paths), stem)
}

/// Draws histograms and box plots of one metric per group
/// ([`uam_plot::render_histograms`]) into `stem.png` and `stem.svg`.
pub fn render_histograms(
    title: &str,
    value_label: &str,
    groups: &[Distribution],
    stem: &Path,
) -> Result<(), ReportError> {
    write_drawing(
        uam_plot::render_histograms(title, value_label, groups),
        stem,
    )
}

/// Draws the median and 5-95 % band across runs ([`uam_plot::render_envelope`]) into
/// `stem.png` and `stem.svg`.
pub fn render_envelope(
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[EnvelopeGroup],
    stem: &Path,
) -> Result<(), ReportError> {
    write_drawing(
        uam_plot::render_envelope(title, x_label, y_label, groups),
        stem,
    )
}
