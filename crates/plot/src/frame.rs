//! Drawing machinery shared by all figure kinds: fonts and colours, rendering one scene to
//! PNG and SVG (in memory), legends, and the frame (title, legend strip, axes) of a 2-D panel.

use image::codecs::png::PngEncoder;
use image::{ColorType, ImageEncoder};
use plotters::backend::RGBPixel;
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axis::{nice_ticks, TickAxis, TickFormat, Ticks};
use super::font::{ensure_font, FONT_FAMILY};
use super::text::{draw_text, text_width};
use super::{palette_color, Rendered, SeriesStyle};
use crate::error::{Format, PlotError};

/// Font sizes (px).
pub(crate) const FIG_TITLE_PX: u32 = 21;
pub(crate) const PANEL_TITLE_PX: u32 = 17;
pub(crate) const DESC_PX: u32 = 15;
pub(crate) const TICK_PX: u32 = 14;
pub(crate) const LEGEND_PX: u32 = 14;
/// Height of one row of a legend (px).
const LEGEND_ROW: u32 = 20;
/// Padding around a panel's content (px).
pub(crate) const PAD: u32 = 8;
/// Space to the right of a plot, so that the last x tick label is not clipped (px).
const RIGHT_MARGIN: u32 = 22;
/// Height of an x label area (px): tick marks, tick labels and the axis title.
const X_LABEL_AREA: u32 = TICK_PX + 12 + DESC_PX + 12;

pub(crate) const TEXT: RGBColor = RGBColor(30, 30, 30);
pub(crate) const AXIS: RGBColor = RGBColor(90, 90, 90);
pub(crate) const GRID_MAJOR: RGBColor = RGBColor(221, 221, 221);
pub(crate) const GRID_MINOR: RGBColor = RGBColor(241, 241, 241);
/// Opacity of bands, boxes and histogram bars.
pub(crate) const BAND_ALPHA: f64 = 0.22;

/// The text style of the bundled font at `size` px.
pub(crate) fn text_style(size: u32) -> TextStyle<'static> {
    (FONT_FAMILY, size).into_font().color(&TEXT)
}

/// The stroke of a line of this style.
pub(crate) fn line_style(style: SeriesStyle) -> ShapeStyle {
    ShapeStyle {
        color: palette_color(style.color).to_rgba(),
        filled: false,
        stroke_width: style.width.max(1),
    }
}

/// Height taken by a figure title (px); zero for none.
pub(crate) fn title_height(title: &str) -> u32 {
    if title.is_empty() {
        0
    } else {
        FIG_TITLE_PX + PAD + 10
    }
}

/// Turns any displayable error into a message.
pub(crate) trait OrMsg<T> {
    fn msg(self) -> Result<T, String>;
}

impl<T, E: std::fmt::Display> OrMsg<T> for Result<T, E> {
    fn msg(self) -> Result<T, String> {
        self.map_err(|e| e.to_string())
    }
}

/// Something that can be drawn on any plotters backend.
pub(crate) trait Scene: Sync {
    /// Size of the picture (px).
    fn size(&self) -> (u32, u32);
    /// Draws the whole picture on `root` (already filled white); `raster` says whether the
    /// backend is a bitmap (see [`super::stroke`]).
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        raster: bool,
    ) -> Result<(), String>;
}

/// Draws `scene` into a PNG and an SVG, the two at once on two threads.
pub(crate) fn render_scene<S: Scene>(scene: &S) -> Result<Rendered, PlotError> {
    ensure_font()?;
    let size = scene.size();
    std::thread::scope(|s| {
        let svg_job = s.spawn(|| draw_svg(scene, size));
        let png = draw_png(scene, size);
        let svg = svg_job.join().unwrap_or_else(|_| {
            Err(PlotError::draw(
                Format::Svg,
                "the SVG drawing thread panicked",
            ))
        });
        Ok(Rendered {
            png: png?,
            svg: svg?,
            size,
        })
    })
}

fn draw_svg<S: Scene>(scene: &S, size: (u32, u32)) -> Result<String, PlotError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE)
            .msg()
            .and_then(|_| scene.draw(&root, false))
            .and_then(|_| root.present().msg())
            .map_err(|m| PlotError::draw(Format::Svg, m))?;
    }
    Ok(buf)
}

/// Draws `scene` on an RGB buffer and encodes it as PNG (the encoder and settings plotters
/// uses when it writes a PNG file itself).
fn draw_png<S: Scene>(scene: &S, (w, h): (u32, u32)) -> Result<Vec<u8>, PlotError> {
    let err = |m: String| PlotError::draw(Format::Png, m);
    let mut rgb = vec![0u8; 3 * w as usize * h as usize];
    {
        let backend = BitMapBackend::<RGBPixel>::with_buffer_and_format(&mut rgb, (w, h))
            .map_err(|e| err(e.to_string()))?;
        let root = backend.into_drawing_area();
        root.fill(&WHITE)
            .msg()
            .and_then(|_| scene.draw(&root, true))
            .and_then(|_| root.present().msg())
            .map_err(err)?;
    }
    let mut png = Vec::new();
    PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, ColorType::Rgb8)
        .map_err(|e| err(e.to_string()))?;
    Ok(png)
}

/// Draws a centred title at the top of `area`; returns the height it takes (0 for none).
pub(crate) fn draw_title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    size: u32,
    raster: bool,
) -> Result<u32, String> {
    if title.is_empty() {
        return Ok(0);
    }
    let (w, _) = area.dim_in_pixel();
    let at = (w as i32 / 2, PAD as i32 + 2);
    draw_text(
        area,
        title,
        at,
        size,
        (HPos::Center, VPos::Top),
        false,
        raster,
    )?;
    Ok(size + PAD + 10)
}

// ---------------------------------------------------------------------------------------
// Legends
// ---------------------------------------------------------------------------------------

/// What a legend entry shows before its label.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    /// A short line.
    Line(SeriesStyle),
    /// A filled rectangle with an outline (bands, boxes, bars) in a palette colour.
    Fill(usize),
    /// A small filled circle.
    Dot(RGBColor),
    /// A small hollow square.
    Square(RGBColor),
}

/// One entry of a legend.
#[derive(Debug, Clone)]
pub(crate) struct LegendEntry {
    pub label: String,
    pub swatch: Swatch,
}

impl LegendEntry {
    pub(crate) fn new(label: impl Into<String>, swatch: Swatch) -> Self {
        Self {
            label: label.into(),
            swatch,
        }
    }
}

const SWATCH_W: u32 = 28;
const SWATCH_GAP: u32 = 6;
const ENTRY_GAP: u32 = 20;

/// A legend broken into rows no wider than the space given.
pub(crate) struct LegendLayout {
    entries: Vec<LegendEntry>,
    /// Entry indices, label widths and total pixel width of each row.
    rows: Vec<(Vec<(usize, u32)>, u32)>,
}

impl LegendLayout {
    /// Lays out `entries` in rows of at most `max_width` px (an entry wider than that gets a
    /// row of its own).
    pub(crate) fn new(entries: Vec<LegendEntry>, max_width: u32) -> Self {
        let mut rows: Vec<(Vec<(usize, u32)>, u32)> = Vec::new();
        for (i, e) in entries.iter().enumerate() {
            let tw = text_width(&e.label, LEGEND_PX);
            let w = SWATCH_W + SWATCH_GAP + tw;
            match rows.last_mut() {
                Some((idx, rw)) if *rw + ENTRY_GAP + w <= max_width => {
                    idx.push((i, tw));
                    *rw += ENTRY_GAP + w;
                }
                _ => rows.push((vec![(i, tw)], w)),
            }
        }
        Self { entries, rows }
    }

    /// Height of the legend strip (px), zero for an empty legend.
    pub(crate) fn height(&self) -> u32 {
        if self.rows.is_empty() {
            0
        } else {
            self.rows.len() as u32 * LEGEND_ROW + 6
        }
    }

    /// Draws the rows from `top`, each centred on `center` but kept within `[left, right]`.
    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        top: i32,
        center: i32,
        (left, right): (i32, i32),
        raster: bool,
    ) -> Result<(), String> {
        for (r, (idx, row_w)) in self.rows.iter().enumerate() {
            let row_w = *row_w as i32;
            let mut x = (center - row_w / 2).min(right - row_w).max(left);
            let yc = top + r as i32 * LEGEND_ROW as i32 + LEGEND_ROW as i32 / 2;
            for &(i, tw) in idx {
                let e = &self.entries[i];
                draw_swatch(area, e.swatch, x, yc)?;
                let tx = x + (SWATCH_W + SWATCH_GAP) as i32;
                let anchor = (HPos::Left, VPos::Center);
                draw_text(area, &e.label, (tx, yc), LEGEND_PX, anchor, false, raster)?;
                x = tx + tw as i32 + ENTRY_GAP as i32;
            }
        }
        Ok(())
    }
}

fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    swatch: Swatch,
    x: i32,
    yc: i32,
) -> Result<(), String> {
    let w = SWATCH_W as i32;
    match swatch {
        Swatch::Line(style) => {
            let shape = line_style(style);
            if style.dashed {
                for k in 0..3 {
                    let x0 = x + k * 11;
                    area.draw(&PathElement::new(vec![(x0, yc), (x0 + 6, yc)], shape))
                        .msg()?;
                }
            } else {
                area.draw(&PathElement::new(vec![(x, yc), (x + w, yc)], shape))
                    .msg()?;
            }
        }
        Swatch::Fill(c) => {
            let color = palette_color(c);
            let corners = [(x, yc - 6), (x + w, yc + 6)];
            area.draw(&Rectangle::new(corners, color.mix(BAND_ALPHA).filled()))
                .msg()?;
            area.draw(&Rectangle::new(corners, color.stroke_width(1)))
                .msg()?;
        }
        Swatch::Dot(color) => {
            area.draw(&Circle::new((x + w / 2, yc), 5, color.filled()))
                .msg()?;
        }
        Swatch::Square(color) => {
            let c = (x + w / 2, yc);
            area.draw(&Rectangle::new(
                [(c.0 - 5, c.1 - 5), (c.0 + 5, c.1 + 5)],
                color.stroke_width(2),
            ))
            .msg()?;
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// The frame of a 2-D panel
// ---------------------------------------------------------------------------------------

/// Coordinates of a 2-D panel: f64 axes with explicit tick positions.
pub(crate) type Coord2 = Cartesian2d<TickAxis, TickAxis>;

/// Width (px) of the widest of `labels` in the tick font.
fn max_label_width(labels: impl IntoIterator<Item = String>) -> u32 {
    labels
        .into_iter()
        .map(|l| text_width(&l, TICK_PX))
        .max()
        .unwrap_or(0)
}

/// Ticks for an x axis `plot_w` pixels wide whose labels do not run into each other.
fn x_ticks(range: (f64, f64), plot_w: u32) -> (Ticks, TickFormat) {
    let mut target = (plot_w / 95).clamp(2, 10) as usize;
    loop {
        let t = nice_ticks(range.0, range.1, target);
        let f = TickFormat::for_ticks(&t);
        let widest = max_label_width(t.major.iter().map(|&v| f.format(v)));
        let needed = (widest + 16) * t.major.len() as u32;
        if needed <= plot_w || target <= 2 {
            return (t, f);
        }
        target -= 1;
    }
}

/// How the y axis is labelled.
pub(crate) enum YAxis {
    /// Numbers, with ticks chosen automatically.
    Numeric,
    /// Category names at y = 0, 1, 2, ... (no minor grid).
    Categories(Vec<String>),
}

/// The layout of a 2-D panel, computed before drawing: title, legend strip, tick positions
/// and label widths.
pub(crate) struct Frame {
    x_range: (f64, f64),
    y_range: (f64, f64),
    x_label: String,
    y_label: String,
    x_ticks: Ticks,
    x_format: TickFormat,
    y_ticks: Ticks,
    y_format: TickFormat,
    /// Category names of a categorical y axis (drawn by us, not by plotters).
    categories: Option<Vec<String>>,
    legend: LegendLayout,
    legend_top: u32,
    chart_top: u32,
    y_area: u32,
    width: u32,
    raster: bool,
}

impl Frame {
    /// Draws the panel title on `area` and lays out the rest.
    pub(crate) fn new<DB: DrawingBackend>(
        area: &DrawingArea<DB, Shift>,
        title: &str,
        x_label: &str,
        y_label: &str,
        legend: Vec<LegendEntry>,
        x_range: (f64, f64),
        y_range: (f64, f64),
        y_axis: YAxis,
        raster: bool,
    ) -> Result<Self, String> {
        let (w, h) = area.dim_in_pixel();
        let legend_top = PAD + draw_title(area, title, PANEL_TITLE_PX, raster)?.max(PAD);
        let legend = LegendLayout::new(legend, w.saturating_sub(2 * PAD));
        let chart_top = legend_top + legend.height();

        // y ticks first: the width of their labels sets the left margin, hence the plot width.
        let plot_h = h.saturating_sub(chart_top + PAD + X_LABEL_AREA + 6).max(20);
        let (y_ticks, y_format, categories, tick_w) = match y_axis {
            YAxis::Numeric => {
                let t = nice_ticks(y_range.0, y_range.1, (plot_h / 42).clamp(2, 8) as usize);
                let f = TickFormat::for_ticks(&t);
                let tick_w = max_label_width(t.major.iter().map(|&v| f.format(v)));
                (t, f, None, tick_w)
            }
            YAxis::Categories(names) => {
                let t = Ticks {
                    major: (0..names.len()).map(|i| i as f64).collect(),
                    minor: Vec::new(),
                    step: 1.0,
                };
                let f = TickFormat::for_ticks(&t);
                let tick_w = names
                    .iter()
                    .map(|n| text_width(n, LEGEND_PX))
                    .max()
                    .unwrap_or(0);
                (t, f, Some(names), tick_w)
            }
        };
        let y_area = tick_w + 14 + if y_label.is_empty() { 0 } else { DESC_PX + 12 };
        let plot_w = w.saturating_sub(PAD + y_area + RIGHT_MARGIN).max(20);
        let (x_ticks, x_format) = x_ticks(x_range, plot_w);
        Ok(Self {
            x_range,
            y_range,
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            x_ticks,
            x_format,
            y_ticks,
            y_format,
            categories,
            legend,
            legend_top,
            chart_top,
            y_area,
            width: w,
            raster,
        })
    }

    /// The part of `area` below the legend, for [`Frame::chart`].
    pub(crate) fn chart_area<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> DrawingArea<DB, Shift> {
        area.margin(self.chart_top, PAD, PAD, 0)
    }

    /// Builds the chart on `chart_area` (from [`Frame::chart_area`]) and draws its axes,
    /// grid and labels.
    pub(crate) fn chart<'a, DB: DrawingBackend>(
        &self,
        chart_area: &'a DrawingArea<DB, Shift>,
    ) -> Result<ChartContext<'a, DB, Coord2>, String> {
        let (xr, yr) = (self.x_range, self.y_range);
        let mut chart = ChartBuilder::on(chart_area)
            .margin_top(6)
            .margin_right(RIGHT_MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(self.y_area)
            .build_cartesian_2d(
                TickAxis::new(xr, &self.x_ticks),
                TickAxis::new(yr, &self.y_ticks),
            )
            .msg()?;
        let fx = |v: &f64| self.x_format.format(*v);
        let fy = |v: &f64| {
            if self.categories.is_some() {
                String::new()
            } else {
                self.y_format.format(*v)
            }
        };
        chart
            .configure_mesh()
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(text_style(TICK_PX))
            .bold_line_style(GRID_MAJOR)
            .light_line_style(GRID_MINOR)
            .axis_style(AXIS)
            .draw()
            .msg()?;

        // Axis titles and category names, placed glyph by glyph (see `text`).
        let (base_x, base_y) = chart_area.get_base_pixel();
        let (_, ch) = chart_area.dim_in_pixel();
        let (px, py) = chart.plotting_area().get_pixel_range();
        let cx = (px.start + px.end) / 2 - base_x;
        let cy = (py.start + py.end) / 2 - base_y;
        let raster = self.raster;
        let below = (HPos::Center, VPos::Bottom);
        draw_text(
            chart_area,
            &self.x_label,
            (cx, ch as i32 - 2),
            DESC_PX,
            below,
            false,
            raster,
        )?;
        let beside = (HPos::Center, VPos::Top);
        draw_text(
            chart_area,
            &self.y_label,
            (2, cy),
            DESC_PX,
            beside,
            true,
            raster,
        )?;
        if let Some(names) = &self.categories {
            let coord = chart.as_coord_spec();
            for (i, name) in names.iter().enumerate() {
                let (_, y) = coord.translate(&(xr.0, i as f64));
                let at = (px.start - base_x - 10, y - base_y);
                let anchor = (HPos::Right, VPos::Center);
                draw_text(chart_area, name, at, LEGEND_PX, anchor, false, raster)?;
            }
        }
        Ok(chart)
    }

    /// Draws the legend strip on `area`, centred over the plot of `chart`.
    pub(crate) fn draw_legend<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        chart: &ChartContext<'_, DB, Coord2>,
    ) -> Result<(), String> {
        let x_pixels = chart.plotting_area().get_x_axis_pixel_range();
        let (area_x0, _) = area.get_base_pixel();
        let center = (x_pixels.start + x_pixels.end) / 2 - area_x0;
        let w = self.width as i32;
        self.legend.draw(
            area,
            self.legend_top as i32,
            center,
            (PAD as i32, w - PAD as i32),
            self.raster,
        )
    }
}
