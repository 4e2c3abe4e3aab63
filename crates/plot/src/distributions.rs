//! Distributions over many runs (Monte Carlo campaigns): histograms and box plots of a metric
//! per group, and envelopes (median and 5-95 % band) of a quantity over time.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::frame::{
    draw_title, render_scene, title_height, Frame, LegendEntry, LegendLayout, OrMsg, Scene, Swatch,
    YAxis, BAND_ALPHA, FIG_TITLE_PX, PAD, TEXT,
};
use super::stats::{bin_edges, box_summary, histogram, quantile_sorted, sorted_finite};
use super::stroke::draw_stroke;
use super::{palette_color, render, Band, Figure, Panel, Rendered, Series, SeriesStyle};
use crate::error::PlotError;

/// The values of one metric over the runs of one group (for example the position RMSE of
/// every run with one controller).
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    /// Name of the group (legend and box-plot axis).
    pub label: String,
    /// One value per run; non-finite values are left out and counted in the legend.
    pub values: Vec<f64>,
    /// Index into [`super::PALETTE`].
    pub color: usize,
}

/// Size of one of the two panels of [`render_histograms`] (px).
const HIST_PANEL: (u32, u32) = (620, 420);

/// Draws the distribution of one metric per group (PNG and SVG): on the
/// left, overlaid histograms on shared bins (Freedman-Diaconis width, 5 to 40 bins); on the
/// right, one box plot per group (quartiles, median, whiskers at the most extreme values
/// within 1.5 IQR) over the individual runs (a deterministic jitter spreads them
/// vertically). `value_label` names the metric with its unit, e.g. `"position RMSE (m)"`.
/// Both panels share the value axis. No groups at all is a [`PlotError::InvalidInput`].
pub fn render_histograms(
    title: &str,
    value_label: &str,
    groups: &[Distribution],
) -> Result<Rendered, PlotError> {
    if groups.is_empty() {
        return Err(PlotError::invalid("no groups to draw"));
    }
    render_scene(&HistogramScene {
        title,
        value_label,
        groups,
    })
}

struct HistogramScene<'a> {
    title: &'a str,
    value_label: &'a str,
    groups: &'a [Distribution],
}

impl HistogramScene<'_> {
    /// The legend: each group with its number of finite values (and of the others, if any).
    fn legend(&self) -> LegendLayout {
        let entries = self
            .groups
            .iter()
            .map(|g| {
                let n = g.values.iter().filter(|v| v.is_finite()).count();
                let dropped = g.values.len() - n;
                let label = if dropped > 0 {
                    format!("{} (n = {n}; {dropped} non-finite)", g.label)
                } else {
                    format!("{} (n = {n})", g.label)
                };
                LegendEntry::new(label, Swatch::Fill(g.color))
            })
            .collect();
        LegendLayout::new(entries, 2 * HIST_PANEL.0 - 2 * PAD)
    }

    /// The left panel: the histogram of each group's `sorted` finite values on the shared
    /// bin `edges`, filled bars with a step-line outline, over the value range `xr`.
    fn draw_histograms<DB: DrawingBackend>(
        &self,
        left: &DrawingArea<DB, Shift>,
        sorted: &[Vec<f64>],
        edges: &[f64],
        xr: (f64, f64),
        raster: bool,
    ) -> Result<(), String> {
        let counts: Vec<Vec<usize>> = sorted.iter().map(|s| histogram(s, edges)).collect();
        let max_count = counts.iter().flatten().copied().max().unwrap_or(0).max(1);
        let frame = Frame::new(
            left,
            "Histogram",
            self.value_label,
            "runs",
            Vec::new(),
            xr,
            (0.0, max_count as f64 * 1.08),
            YAxis::Numeric,
            raster,
        )?;
        let ca = frame.chart_area(left);
        let mut chart = frame.chart(&ca)?;
        for (g, c) in self.groups.iter().zip(&counts) {
            let color = palette_color(g.color);
            let bars = c.iter().enumerate().filter(|(_, &n)| n > 0).map(|(k, &n)| {
                Rectangle::new(
                    [(edges[k], 0.0), (edges[k + 1], n as f64)],
                    color.mix(BAND_ALPHA).filled(),
                )
            });
            chart.draw_series(bars).msg()?;
            // The outline as a step line, so that overlapping histograms stay legible.
            let mut step = vec![(edges[0], 0.0)];
            for (k, &n) in c.iter().enumerate() {
                step.push((edges[k], n as f64));
                step.push((edges[k + 1], n as f64));
            }
            step.push((edges[c.len()], 0.0));
            let plot_area = chart.plotting_area().strip_coord_spec();
            let coord = chart.as_coord_spec();
            draw_stroke(&plot_area, coord, step, color.to_rgba(), (2, false), raster)?;
        }
        Ok(())
    }

    /// The right panel: one box plot per group over its `sorted` finite values, the
    /// individual runs as jittered dots, first group on top, over the value range `xr`.
    fn draw_box_plots<DB: DrawingBackend>(
        &self,
        right: &DrawingArea<DB, Shift>,
        sorted: &[Vec<f64>],
        xr: (f64, f64),
        raster: bool,
    ) -> Result<(), String> {
        let n = self.groups.len();
        let names: Vec<String> = (0..n)
            .map(|i| self.groups[n - 1 - i].label.clone())
            .collect();
        let frame = Frame::new(
            right,
            "Box plot over runs",
            self.value_label,
            "",
            Vec::new(),
            xr,
            (-0.6, n as f64 - 0.4),
            YAxis::Categories(names),
            raster,
        )?;
        let ca = frame.chart_area(right);
        let mut chart = frame.chart(&ca)?;
        for (i, (g, s)) in self.groups.iter().zip(sorted).enumerate() {
            let y = (n - 1 - i) as f64;
            let color = palette_color(g.color);
            let dots = s.iter().enumerate().map(|(k, &v)| {
                // Golden-ratio sequence: an even, deterministic spread in [-0.3, 0.3].
                let jitter = ((k as f64 * 0.618_033_988_749_895).fract() - 0.5) * 0.6;
                Circle::new((v, y + jitter), 2, color.mix(0.45).filled())
            });
            chart.draw_series(dots).msg()?;
            let Some(b) = box_summary(s) else { continue };
            let h = 0.22;
            chart
                .draw_series([
                    Rectangle::new(
                        [(b.q1, y - h), (b.q3, y + h)],
                        color.mix(BAND_ALPHA).filled(),
                    ),
                    Rectangle::new([(b.q1, y - h), (b.q3, y + h)], color.stroke_width(2)),
                ])
                .msg()?;
            let whisker = color.stroke_width(2);
            let median = TEXT.stroke_width(3);
            chart
                .draw_series([
                    PathElement::new(vec![(b.whisker_lo, y), (b.q1, y)], whisker),
                    PathElement::new(vec![(b.q3, y), (b.whisker_hi, y)], whisker),
                    PathElement::new(
                        vec![(b.whisker_lo, y - h / 2.0), (b.whisker_lo, y + h / 2.0)],
                        whisker,
                    ),
                    PathElement::new(
                        vec![(b.whisker_hi, y - h / 2.0), (b.whisker_hi, y + h / 2.0)],
                        whisker,
                    ),
                    PathElement::new(vec![(b.median, y - h), (b.median, y + h)], median),
                ])
                .msg()?;
        }
        Ok(())
    }
}

impl Scene for HistogramScene<'_> {
    fn size(&self) -> (u32, u32) {
        let top = title_height(self.title).max(PAD);
        (
            2 * HIST_PANEL.0,
            HIST_PANEL.1 + top + self.legend().height(),
        )
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        raster: bool,
    ) -> Result<(), String> {
        draw_title(root, self.title, FIG_TITLE_PX, raster)?;
        // One legend for both panels, under the title, so that the two plots line up.
        let (w, _) = root.dim_in_pixel();
        let legend = self.legend();
        let top = title_height(self.title).max(PAD);
        legend.draw(
            root,
            top as i32,
            w as i32 / 2,
            (PAD as i32, (w - PAD) as i32),
            raster,
        )?;
        let (_, body) = root.split_vertically(top + legend.height());
        let (left, right) = body.split_horizontally(HIST_PANEL.0);

        let sorted: Vec<Vec<f64>> = self
            .groups
            .iter()
            .map(|g| sorted_finite(&g.values))
            .collect();
        let mut all: Vec<f64> = sorted.iter().flatten().copied().collect();
        all.sort_unstable_by(|a, b| a.total_cmp(b));
        let edges = bin_edges(&all);
        let (e0, e1) = (edges[0], edges[edges.len() - 1]);
        let xr = (e0 - 0.02 * (e1 - e0), e1 + 0.02 * (e1 - e0));
        self.draw_histograms(&left, &sorted, &edges, xr, raster)?;
        self.draw_box_plots(&right, &sorted, xr, raster)
    }
}

/// One quantity over time in many runs of one group, sampled on a common grid `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeGroup {
    /// Name of the group.
    pub label: String,
    /// The common abscissae (e.g. time, s).
    pub x: Vec<f64>,
    /// One vector per run, sampled at `x`. A run shorter than `x` (one that stopped early)
    /// simply contributes nothing after its end; non-finite values are ignored.
    pub runs: Vec<Vec<f64>>,
    /// Index into [`super::PALETTE`].
    pub color: usize,
}

/// The median and the 5 % and 95 % quantiles (type 7) across runs at each `x`, `NaN` where no
/// run has a finite value.
fn envelope_stats(g: &EnvelopeGroup) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = g.x.len();
    let (mut med, mut lo, mut hi) = (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]);
    let mut buf = Vec::with_capacity(g.runs.len());
    for k in 0..n {
        buf.clear();
        buf.extend(
            g.runs
                .iter()
                .filter_map(|r| r.get(k).copied())
                .filter(|v| v.is_finite()),
        );
        if buf.is_empty() {
            continue;
        }
        buf.sort_unstable_by(|a, b| a.total_cmp(b));
        lo[k] = quantile_sorted(&buf, 0.05).unwrap_or(f64::NAN);
        med[k] = quantile_sorted(&buf, 0.5).unwrap_or(f64::NAN);
        hi[k] = quantile_sorted(&buf, 0.95).unwrap_or(f64::NAN);
    }
    (med, lo, hi)
}

/// A panel with, for each group, the median across runs (a line) and the 5-95 % band
/// (shaded), to be placed in a [`Figure`] of its own or beside others.
pub fn envelope_panel(
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[EnvelopeGroup],
) -> Panel {
    let mut panel = Panel::new(title, x_label, y_label);
    for g in groups {
        let (med, lo, hi) = envelope_stats(g);
        panel.bands.push(Band {
            label: format!("{}: 5\u{2013}95 %", g.label),
            x: g.x.clone(),
            lo,
            hi,
            color: g.color,
        });
        panel.series.push(Series::new(
            format!("{}: median ({} runs)", g.label, g.runs.len()),
            g.x.clone(),
            med,
            SeriesStyle::solid(g.color),
        ));
    }
    panel
}

/// Draws the envelopes of `groups` ([`envelope_panel`]) in one panel (PNG and SVG).
pub fn render_envelope(
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[EnvelopeGroup],
) -> Result<Rendered, PlotError> {
    let panel = envelope_panel("", x_label, y_label, groups);
    let mut fig = Figure::new(title, vec![panel], 1);
    fig.panel_size = (900, 480);
    render(&fig)
}
