//! Output of results: CSV, JSON, figures (PNG and SVG) and self-contained HTML pages.
//!
//! Two layers. The generic output layer knows nothing of simulations:
//!
//! | module | what it writes |
//! |---|---|
//! | [`fsio`] | any file atomically ([`write_atomic`]), JSON ([`write_json_atomic`]), CSV ([`CsvFile`], [`write_csv_atomic`]) |
//! | [`plot`] | figures drawn by [`uam_plot`] written as PNG + SVG files: grids of line plots ([`render`] a [`Figure`]), 3-D paths ([`render_paths_3d`]), distributions over runs ([`render_histograms`], [`render_envelope`]) |
//! | [`html`] | one self-contained page ([`HtmlPage`]) and Markdown tables ([`markdown_table`]) |
//! | [`viewer`] | the animated 3-D view of a flight: in a page ([`viewer::ViewData::html_block`]) and as a GIF ([`viewer::gif::render_gif`]) |
//!
//! On top of it, [`scenario`], [`robot_scenario`] (any robot's) and [`campaign`] map simulation traces and metrics onto these
//! building blocks and write the result folders; [`journal`] keeps a campaign's finished
//! runs while it runs, and [`resume`] runs a campaign on it, so that an interrupted
//! campaign continues where it stopped; [`tune`] writes a tuning's folder.
//!
//! # Files are never half-written
//! Every file goes to a hidden temporary file in the same directory, is synced, then renamed
//! into place: an interrupted run never leaves a truncated file that looks whole.
//!
//! # Figures
//! The figure model and its renderer (bundled DejaVu font, colour-blind-safe palette,
//! decimation of long series) are the crate `uam-plot`, which draws into memory; its types
//! are re-exported here.
//!
//! # Example
//! ```
//! use uam_report::{render, Figure, Panel, Series, SeriesStyle};
//! # fn main() -> Result<(), uam_report::ReportError> {
//! # let dir = tempfile::tempdir().unwrap();
//! let t: Vec<f64> = (0..600).map(|k| k as f64 * 0.1).collect();
//! let z: Vec<f64> = t.iter().map(|t| 4.0 * (1.0 - (-0.5 * t).exp())).collect();
//! let panel = Panel::new("Altitude", "t (s)", "z (m)")
//!     .with_series(Series::new("z", t, z, SeriesStyle::solid(0)));
//! render(&Figure::new("Demo", vec![panel], 1), &dir.path().join("altitude"))?;
//! assert!(dir.path().join("altitude.png").exists() && dir.path().join("altitude.svg").exists());
//! # Ok(()) }
//! ```

pub mod campaign;
pub mod convergence;
pub mod error;
pub mod fsio;
pub mod html;
pub mod journal;
pub mod plot;
pub mod resume;
pub mod robot_scenario;
pub mod scenario;
pub mod text;
pub mod tune;
pub mod viewer;

pub use error::ReportError;
pub use fsio::{
    ensure_dir, format_f64, write_atomic, write_atomic_with, write_csv_atomic, write_json_atomic,
    CsvFile,
};
pub use html::{base64_encode, escape_html, markdown_table, HtmlPage};
pub use plot::{
    decimate_minmax, ensure_font, envelope_panel, palette_color, quantile_sorted, render,
    render_envelope, render_histograms, render_paths_3d, sorted_finite, write_rendered, Band,
    Distribution, EnvelopeGroup, Figure, Panel, PlotError, Rendered, Series, Series3, SeriesStyle,
    PALETTE,
};
