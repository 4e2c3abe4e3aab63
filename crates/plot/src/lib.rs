//! Declarative figures drawn to PNG and SVG with a bundled font.
//!
//! This crate knows nothing of simulations: it draws what it is given. A [`Figure`] is a
//! grid of [`Panel`]s; a panel holds line [`Series`] (and shaded [`Band`]s) with axis labels
//! that carry their units. [`render`] draws a figure twice, as a PNG and as an SVG, and
//! returns both in memory ([`Rendered`]); writing them to files (atomically, next to the
//! data they show) is the caller's business. The renderer
//! - picks ranges itself (a 5 % margin on y, tight on x) unless the panel fixes them, and
//!   ignores non-finite points (they break the line), empty and constant series;
//! - thins long series to at most about four points per pixel column, keeping each column's
//!   extremes ([`decimate_minmax`]), so spikes and chattering stay visible and a figure of
//!   tens of thousands of points per series draws in milliseconds;
//! - clips lines to the plotting rectangle, so a fixed range never draws over the axes;
//! - puts each panel's legend in a strip above its plot, so it never hides data.
//!
//! Besides the grid of line plots: [`render_paths_3d`] (paths in space),
//! [`render_histograms`] (histograms and box plots of a metric per group) and
//! [`render_envelope`] (median and 5-95 % band over time across many runs, built from
//! [`quantile_sorted`], the workspace's one quantile).
//!
//! # Colours and text
//! Colours come from a fixed colour-blind-safe palette ([`PALETTE`], Okabe and Ito). Text
//! is drawn with DejaVu Sans, compiled into the crate from the workspace's `assets/fonts/`
//! and registered with plotters' `ab_glyph` renderer on first use ([`ensure_font`]); no
//! system font is looked up, so figures look the same on every machine. On the PNG, the
//! titles, legends and axis titles are laid out with the font's advances and kerning and
//! drawn glyph by glyph (plotters alone would drop each glyph's side bearing).
//!
//! # Example
//! ```
//! use uam_plot::{render, Figure, Panel, Series, SeriesStyle};
//!
//! let t: Vec<f64> = (0..600).map(|k| k as f64 * 0.1).collect();
//! let z: Vec<f64> = t.iter().map(|t| 4.0 * (1.0 - (-0.5 * t).exp())).collect();
//! let panel = Panel::new("Altitude", "t (s)", "z (m)")
//!     .with_series(Series::new("z", t, z, SeriesStyle::solid(0)));
//! let fig = Figure::new("Demo", vec![panel], 1);
//! let drawn = render(&fig)?;
//! assert_eq!(drawn.size, fig.pixel_size());
//! assert!(drawn.png.starts_with(b"\x89PNG\r\n\x1a\n"));
//! assert!(drawn.svg.contains("Altitude") && drawn.svg.contains("z (m)"));
//! # Ok::<(), uam_plot::PlotError>(())
//! ```

mod axis;
mod decimate;
mod distributions;
mod error;
mod font;
mod frame;
mod stats;
mod stroke;
mod text;
mod three_d;

use plotters::coord::Shift;
use plotters::prelude::*;

pub use decimate::decimate_minmax;
pub use distributions::{
    envelope_panel, render_envelope, render_histograms, Distribution, EnvelopeGroup,
};
pub use error::{Format, PlotError};
pub use font::{ensure_font, FONT_FAMILY};
/// The colour type of [`PALETTE`] (plotters' own).
pub use plotters::style::RGBColor;
pub use stats::{quantile_sorted, sorted_finite};
pub use three_d::{render_paths_3d, Series3};

use axis::{axis_range, finite_bounds, snap_to_ticks, union};
use decimate::{clip_polygon, clip_polyline, decimate_band, Rect};
use frame::{
    draw_title, line_style, render_scene, title_height, Frame, LegendEntry, OrMsg, Scene, Swatch,
    YAxis, BAND_ALPHA, FIG_TITLE_PX,
};
use stroke::draw_stroke;

/// The colour-blind-safe palette of Okabe and Ito (2008), in the order used for colour
/// indices 0, 1, 2, ...: blue, vermillion, bluish green, orange, reddish purple, sky blue,
/// black, yellow. Indices wrap around.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(230, 159, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// The palette colour of index `i` (wrapping around).
pub fn palette_color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeriesStyle {
    /// Index into [`PALETTE`] (wraps around).
    pub color: usize,
    /// Dashed instead of solid (for references, bounds and limits).
    pub dashed: bool,
    /// Line width (px).
    pub width: u32,
}

impl SeriesStyle {
    /// A solid line of width 2 in palette colour `color`.
    pub fn solid(color: usize) -> Self {
        Self {
            color,
            dashed: false,
            width: 2,
        }
    }

    /// A dashed line of width 2 in palette colour `color`.
    pub fn dashed(color: usize) -> Self {
        Self {
            color,
            dashed: true,
            width: 2,
        }
    }

    /// The same style with another width (px).
    pub fn with_width(self, width: u32) -> Self {
        Self { width, ..self }
    }
}

impl Default for SeriesStyle {
    fn default() -> Self {
        Self::solid(0)
    }
}

/// One line of a panel: `y` against `x`, named in the legend by `label` (an empty label
/// keeps the series out of the legend).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Name in the legend.
    pub label: String,
    /// Abscissae (same length as `y`).
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Colour, dash and width.
    pub style: SeriesStyle,
}

impl Series {
    /// A series from its parts.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, style: SeriesStyle) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            style,
        }
    }
}

/// A shaded region `lo <= y <= hi` over `x` (such as a 5-95 % band), drawn beneath the lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Name in the legend (empty: not in the legend).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Lower edge (same length as `x`).
    pub lo: Vec<f64>,
    /// Upper edge (same length as `x`).
    pub hi: Vec<f64>,
    /// Index into [`PALETTE`]; the band is drawn in this colour, mostly transparent.
    pub color: usize,
}

/// One plot of a figure.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Title above the plot (may be empty).
    pub title: String,
    /// Label of the x axis, with its unit, e.g. `"t (s)"`.
    pub x_label: String,
    /// Label of the y axis, with its unit, e.g. `"e_x (m)"`.
    pub y_label: String,
    /// The lines, drawn in this order (later ones on top).
    pub series: Vec<Series>,
    /// Shaded bands, drawn beneath all lines.
    pub bands: Vec<Band>,
    /// Fixed x range; `None` for the range of the data (tight, but widened to a round
    /// value within 2 % of the span).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` for the range of the data within the x range, plus 5 %.
    pub y_range: Option<(f64, f64)>,
}

impl Panel {
    /// An empty panel with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }

    /// The panel with one more series.
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// The panel with one more band.
    pub fn with_band(mut self, band: Band) -> Self {
        self.bands.push(band);
        self
    }
}

/// A grid of panels filled row by row, `columns` wide, each panel `panel_size` pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title above the grid (may be empty).
    pub title: String,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row (at least 1).
    pub columns: usize,
    /// Width and height of each panel (px), at least 200 x 150.
    pub panel_size: (u32, u32),
}

impl Figure {
    /// Default size of one panel (px).
    pub const DEFAULT_PANEL_SIZE: (u32, u32) = (600, 380);

    /// A figure with the given panels, `columns` wide, with panels of the default size.
    pub fn new(title: impl Into<String>, panels: Vec<Panel>, columns: usize) -> Self {
        Self {
            title: title.into(),
            panels,
            columns,
            panel_size: Self::DEFAULT_PANEL_SIZE,
        }
    }

    /// Size of the whole picture (px).
    pub fn pixel_size(&self) -> (u32, u32) {
        let cols = self.columns.clamp(1, self.panels.len().max(1));
        let rows = self.panels.len().div_ceil(cols).max(1);
        (
            self.panel_size.0 * cols as u32,
            self.panel_size.1 * rows as u32 + title_height(&self.title),
        )
    }

    /// Checks that the figure can be drawn: at least one panel and one column, a sensible
    /// panel size, `x` and `y` of equal length in every series, finite increasing ranges.
    pub fn validate(&self) -> Result<(), String> {
        if self.panels.is_empty() {
            return Err("the figure has no panels".into());
        }
        if self.columns == 0 {
            return Err("columns must be at least 1".into());
        }
        let (w, h) = self.panel_size;
        if w < 200 || h < 150 || w > 8000 || h > 8000 {
            return Err(format!(
                "panel_size {w} x {h} px is outside 200 x 150 ..= 8000 x 8000"
            ));
        }
        for (i, p) in self.panels.iter().enumerate() {
            validate_panel(p).map_err(|m| format!("panel {} ({:?}): {m}", i + 1, p.title))?;
        }
        Ok(())
    }
}

fn validate_range(name: &str, r: Option<(f64, f64)>) -> Result<(), String> {
    match r {
        Some((a, b)) if !(a.is_finite() && b.is_finite() && a < b) => {
            Err(format!("{name} ({a}, {b}) must be finite and increasing"))
        }
        _ => Ok(()),
    }
}

fn validate_panel(p: &Panel) -> Result<(), String> {
    validate_range("x_range", p.x_range)?;
    validate_range("y_range", p.y_range)?;
    for s in &p.series {
        if s.x.len() != s.y.len() {
            return Err(format!(
                "series {:?} has {} x values and {} y values",
                s.label,
                s.x.len(),
                s.y.len()
            ));
        }
    }
    for b in &p.bands {
        if b.x.len() != b.lo.len() || b.x.len() != b.hi.len() {
            return Err(format!(
                "band {:?} has {} x, {} lo and {} hi values",
                b.label,
                b.x.len(),
                b.lo.len(),
                b.hi.len()
            ));
        }
    }
    Ok(())
}

/// One figure drawn twice: a PNG (the bytes of the file) and an SVG (its text).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rendered {
    /// The PNG file (8-bit RGB).
    pub png: Vec<u8>,
    /// The SVG document.
    pub svg: String,
    /// Width and height of both pictures (px).
    pub size: (u32, u32),
}

/// Draws `fig` as a PNG and an SVG (the two at once, on two threads). An inconsistent
/// figure ([`Figure::validate`]) is a [`PlotError::InvalidInput`].
pub fn render(fig: &Figure) -> Result<Rendered, PlotError> {
    fig.validate().map_err(PlotError::invalid)?;
    render_scene(&FigureScene(fig))
}

struct FigureScene<'a>(&'a Figure);

impl Scene for FigureScene<'_> {
    fn size(&self) -> (u32, u32) {
        self.0.pixel_size()
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        raster: bool,
    ) -> Result<(), String> {
        let fig = self.0;
        draw_title(root, &fig.title, FIG_TITLE_PX, raster)?;
        let (_, grid) = root.split_vertically(title_height(&fig.title));
        let cols = fig.columns.clamp(1, fig.panels.len().max(1));
        let rows = fig.panels.len().div_ceil(cols).max(1);
        let cells = grid.split_evenly((rows, cols));
        for (panel, cell) in fig.panels.iter().zip(cells.iter()) {
            draw_panel(cell, panel, raster)?;
        }
        Ok(())
    }
}

/// The x and y ranges a panel is drawn with.
fn panel_ranges(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let xr = p.x_range.unwrap_or_else(|| {
        let b = p
            .series
            .iter()
            .map(|s| finite_bounds(s.x.iter().copied()))
            .chain(p.bands.iter().map(|b| finite_bounds(b.x.iter().copied())))
            .fold(None, union);
        snap_to_ticks(axis_range(b, 0.0))
    });
    let yr = p.y_range.unwrap_or_else(|| {
        let in_x = |x: f64| x >= xr.0 && x <= xr.1;
        let mut b = None;
        for s in &p.series {
            let ys = s.x.iter().zip(&s.y).filter(|(x, _)| in_x(**x));
            b = union(b, finite_bounds(ys.map(|(_, y)| *y)));
        }
        for band in &p.bands {
            let pts = band.x.iter().zip(band.lo.iter().zip(&band.hi));
            let edges = pts
                .filter(|(x, (l, h))| in_x(**x) && l.is_finite() && h.is_finite())
                .flat_map(|(_, (l, h))| [*l, *h]);
            b = union(b, finite_bounds(edges));
        }
        axis_range(b, 0.05)
    });
    (xr, yr)
}

fn panel_legend(p: &Panel) -> Vec<LegendEntry> {
    let lines = p
        .series
        .iter()
        .filter(|s| !s.label.is_empty())
        .map(|s| LegendEntry::new(s.label.clone(), Swatch::Line(s.style)));
    let bands = p
        .bands
        .iter()
        .filter(|b| !b.label.is_empty())
        .map(|b| LegendEntry::new(b.label.clone(), Swatch::Fill(b.color)));
    lines.chain(bands).collect()
}

/// Draws one panel filling `area`.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    raster: bool,
) -> Result<(), String> {
    let (xr, yr) = panel_ranges(p);
    let frame = Frame::new(
        area,
        &p.title,
        &p.x_label,
        &p.y_label,
        panel_legend(p),
        xr,
        yr,
        YAxis::Numeric,
        raster,
    )?;
    let chart_area = frame.chart_area(area);
    let mut chart = frame.chart(&chart_area)?;

    let (px_range, _) = chart.plotting_area().get_pixel_range();
    let columns = (px_range.end - px_range.start).max(1) as usize;
    let rect = Rect {
        x0: xr.0,
        x1: xr.1,
        y0: yr.0,
        y1: yr.1,
    }
    .inflated();

    for b in &p.bands {
        let color = palette_color(b.color).mix(BAND_ALPHA);
        for piece in decimate_band(&b.x, &b.lo, &b.hi, xr, columns) {
            let upper = piece.iter().map(|&(x, _, hi)| (x, hi));
            let lower = piece.iter().rev().map(|&(x, lo, _)| (x, lo));
            let clipped = clip_polygon(&upper.chain(lower).collect::<Vec<_>>(), &rect);
            if clipped.len() >= 3 {
                chart
                    .draw_series(std::iter::once(Polygon::new(clipped, color.filled())))
                    .msg()?;
            }
        }
    }

    let plot_area = chart.plotting_area().strip_coord_spec();
    for s in &p.series {
        for line in decimate_minmax(&s.x, &s.y, xr, columns) {
            for piece in clip_polyline(&line, &rect) {
                if piece.len() == 1 {
                    // An isolated point (its neighbours are non-finite): a dot.
                    let r = s.style.width.max(1) + 1;
                    let dot = Circle::new(piece[0], r, line_style(s.style).filled());
                    chart.draw_series(std::iter::once(dot)).msg()?;
                } else {
                    let color = palette_color(s.style.color).to_rgba();
                    let shape = (s.style.width, s.style.dashed);
                    draw_stroke(
                        &plot_area,
                        chart.as_coord_spec(),
                        piece,
                        color,
                        shape,
                        raster,
                    )?;
                }
            }
        }
    }

    frame.draw_legend(area, &chart)
}
