//! Paths in space: the vehicle's and the end effector's trajectories in one 3-D view.

use plotters::coord::cartesian::Cartesian3d;
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axis::{axis_range, finite_bounds, nice_ticks, TickAxis, TickFormat};
use super::frame::{
    draw_title, render_scene, title_height, LegendEntry, LegendLayout, OrMsg, Scene, Swatch,
    DESC_PX, FIG_TITLE_PX, GRID_MAJOR, GRID_MINOR, PAD, TEXT, TICK_PX,
};
use super::stroke::draw_stroke;
use super::text::draw_text;
use super::{palette_color, Rendered, SeriesStyle};
use crate::error::PlotError;

/// A path in space (world frame, z up), such as `p_WB` of the vehicle over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Series3 {
    /// Name in the legend (empty: not in the legend).
    pub label: String,
    /// x coordinates (m).
    pub x: Vec<f64>,
    /// y coordinates (m), same length as `x`.
    pub y: Vec<f64>,
    /// z coordinates (m, up), same length as `x`.
    pub z: Vec<f64>,
    /// Colour, dash and width.
    pub style: SeriesStyle,
}

impl Series3 {
    /// A path from its parts.
    pub fn new(
        label: impl Into<String>,
        x: Vec<f64>,
        y: Vec<f64>,
        z: Vec<f64>,
        style: SeriesStyle,
    ) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            z,
            style,
        }
    }
}

/// Size of the 3-D picture (px).
const SIZE: (u32, u32) = (900, 780);

/// Draws `paths` in one 3-D view (PNG and SVG). Paths whose `x`, `y` and `z` differ in
/// length are a [`PlotError::InvalidInput`].
///
/// **Choice:** a fixed oblique projection (yaw 0.6 rad, pitch 0.45 rad), so that figures of
/// different runs compare at a glance; x and y share one scale (a circle looks round), z has
/// its own. Each path is drawn with a faint shadow on the floor of the box, a dot where it
/// starts and a square where it ends. Non-finite points are skipped (they break the path).
pub fn render_paths_3d(title: &str, paths: &[Series3]) -> Result<Rendered, PlotError> {
    for p in paths {
        if p.x.len() != p.y.len() || p.x.len() != p.z.len() {
            return Err(PlotError::invalid(format!(
                "path {:?} has {} x, {} y and {} z values",
                p.label,
                p.x.len(),
                p.y.len(),
                p.z.len()
            )));
        }
    }
    render_scene(&PathsScene { title, paths })
}

struct PathsScene<'a> {
    title: &'a str,
    paths: &'a [Series3],
}

/// The finite points of a path, in world coordinates, split at non-finite points.
fn finite_runs(p: &Series3) -> Vec<Vec<(f64, f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for ((&x, &y), &z) in p.x.iter().zip(&p.y).zip(&p.z) {
        if x.is_finite() && y.is_finite() && z.is_finite() {
            cur.push((x, y, z));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// The finite runs of one path (see [`finite_runs`]).
type Runs = Vec<Vec<(f64, f64, f64)>>;

/// The 3-D coordinates of the chart: plotters (x, y, z) = world (x, z, -y).
type Coord3 = Cartesian3d<TickAxis, TickAxis, TickAxis>;

/// The ranges of the view (m): x and y on one scale, centred on the paths; z on its own;
/// `nyr` the range of `-y` (plotters' third axis).
struct ViewRanges {
    xr: (f64, f64),
    yr: (f64, f64),
    zr: (f64, f64),
    nyr: (f64, f64),
}

/// The view ranges of `runs` (all paths): each axis padded by 5 %, x and y widened to the
/// larger of the two spans.
fn view_ranges(runs: &[Runs]) -> ViewRanges {
    let all = || runs.iter().flatten().flatten();
    let bx = finite_bounds(all().map(|p| p.0));
    let by = finite_bounds(all().map(|p| p.1));
    let bz = finite_bounds(all().map(|p| p.2));
    let (x0, x1) = axis_range(bx, 0.05);
    let (y0, y1) = axis_range(by, 0.05);
    let half = 0.5 * (x1 - x0).max(y1 - y0);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let xr = (cx - half, cx + half);
    let yr = (cy - half, cy + half);
    let zr = axis_range(bz, 0.05);
    // plotters' 3-D frame has y up; plotters (x, y, z) = world (x, z, -y) keeps the picture
    // right-handed (a counter-clockwise circle seen from above stays counter-clockwise).
    let nyr = (-yr.1, -yr.0);
    ViewRanges { xr, yr, zr, nyr }
}

/// The 3-D chart on `area` over the view `v`: the fixed oblique projection, the box with
/// its grid and tick labels drawn.
fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    v: &ViewRanges,
) -> Result<ChartContext<'a, DB, Coord3>, String> {
    let tx = nice_ticks(v.xr.0, v.xr.1, 5);
    let ty = nice_ticks(v.nyr.0, v.nyr.1, 5);
    let tz = nice_ticks(v.zr.0, v.zr.1, 5);
    let (fx, fy, fz) = (
        TickFormat::for_ticks(&tx),
        TickFormat::for_ticks(&ty),
        TickFormat::for_ticks(&tz),
    );
    let mut chart = ChartBuilder::on(area)
        .margin(40)
        .build_cartesian_3d(
            TickAxis::new(v.xr, &tx),
            TickAxis::new(v.zr, &tz),
            TickAxis::new(v.nyr, &ty),
        )
        .msg()?;
    chart.with_projection(|mut pb| {
        pb.yaw = 0.6;
        pb.pitch = 0.45;
        pb.scale = 0.88;
        pb.into_matrix()
    });
    let lx = |v: &f64| fx.format(*v);
    let ly = |v: &f64| fy.format(-*v);
    let lz = |v: &f64| fz.format(*v);
    chart
        .configure_axes()
        .label_style(super::frame::text_style(TICK_PX - 1))
        .bold_grid_style(GRID_MAJOR)
        .light_grid_style(GRID_MINOR)
        .axis_panel_style(RGBColor(248, 248, 250))
        .tick_size(6)
        .x_formatter(&lx)
        .y_formatter(&lz)
        .z_formatter(&ly)
        .draw()
        .msg()?;
    Ok(chart)
}

/// The points of `run` worth drawing, in plotters coordinates (on the floor at height
/// `floor` (m) when given): each at least one pixel from the last kept, and the last point.
fn thin(coord: &Coord3, run: &[(f64, f64, f64)], floor: Option<f64>) -> Vec<(f64, f64, f64)> {
    let mut out: Vec<(f64, f64, f64)> = Vec::with_capacity(run.len().min(4096));
    let mut last: Option<(i32, i32)> = None;
    for (k, &(x, y, z)) in run.iter().enumerate() {
        let p = (x, floor.unwrap_or(z), -y);
        let s = coord.translate(&p);
        let far = last.is_none_or(|l| (s.0 - l.0).abs() + (s.1 - l.1).abs() >= 1);
        if far || k + 1 == run.len() {
            out.push(p);
            last = Some(s);
        }
    }
    out
}

/// The axis titles on `area`, placed beyond the tick labels of the edges plotters labels
/// for this projection: away from the centre of the box of the view `v`, on screen.
fn draw_axis_titles<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, Coord3>,
    area: &DrawingArea<DB, Shift>,
    v: &ViewRanges,
    raster: bool,
) -> Result<(), String> {
    let (xr, yr, zr, nyr) = (v.xr, v.yr, v.zr, v.nyr);
    let coord = chart.as_coord_spec();
    let center = coord.translate(&(
        0.5 * (xr.0 + xr.1),
        0.5 * (zr.0 + zr.1),
        0.0 - 0.5 * (yr.0 + yr.1),
    ));
    let (bx0, by0) = area.get_base_pixel();
    let put = |text: &str, at: (f64, f64, f64), push: f64| -> Result<(), String> {
        let s = coord.translate(&at);
        let (dx, dy) = ((s.0 - center.0) as f64, (s.1 - center.1) as f64);
        let n = (dx * dx + dy * dy).sqrt().max(1.0);
        let pos = (
            s.0 + (dx / n * push) as i32 - bx0,
            s.1 + (dy / n * push) as i32 - by0,
        );
        let anchor = (HPos::Center, VPos::Center);
        draw_text(area, text, pos, DESC_PX, anchor, false, raster)
    };
    let xm = 0.5 * (xr.0 + xr.1);
    let ym = 0.5 * (yr.0 + yr.1);
    let zm = 0.5 * (zr.0 + zr.1);
    put("x (m)", (xm, zr.0, nyr.1), 48.0)?;
    put("y (m)", (xr.1, zr.0, -ym), 48.0)?;
    put("z (m)", (xr.0, zm, nyr.1), 56.0)?;
    Ok(())
}

impl PathsScene<'_> {
    /// The legend, `w` px wide: each labelled path, then the start and end markers.
    fn legend(&self, w: u32) -> LegendLayout {
        let mut entries: Vec<LegendEntry> = self
            .paths
            .iter()
            .filter(|p| !p.label.is_empty())
            .map(|p| LegendEntry::new(p.label.clone(), Swatch::Line(p.style)))
            .collect();
        if !self.paths.is_empty() {
            entries.push(LegendEntry::new("start", Swatch::Dot(TEXT)));
            entries.push(LegendEntry::new("end", Swatch::Square(TEXT)));
        }
        LegendLayout::new(entries, w - 2 * PAD)
    }

    /// The paths' `runs` in `chart`: floor shadows (at height `floor` (m)) first, then the
    /// paths, then a dot at each start and a square at each end.
    fn draw_paths<DB: DrawingBackend>(
        &self,
        chart: &mut ChartContext<'_, DB, Coord3>,
        runs: &[Runs],
        floor: f64,
        raster: bool,
    ) -> Result<(), String> {
        let plot_area = chart.plotting_area().strip_coord_spec();
        let coord = chart.as_coord_spec();
        for (p, prs) in self.paths.iter().zip(runs) {
            let shadow = palette_color(p.style.color).mix(0.3);
            for run in prs {
                let pts = thin(coord, run, Some(floor));
                draw_stroke(&plot_area, coord, pts, shadow, (1, false), raster)?;
            }
        }
        for (p, prs) in self.paths.iter().zip(runs) {
            let color = palette_color(p.style.color).to_rgba();
            for run in prs {
                let pts = thin(coord, run, None);
                let shape = (p.style.width, p.style.dashed);
                draw_stroke(&plot_area, coord, pts, color, shape, raster)?;
            }
        }
        for (p, prs) in self.paths.iter().zip(runs) {
            let color = palette_color(p.style.color);
            if let Some(&(x, y, z)) = prs.first().and_then(|r| r.first()) {
                chart
                    .draw_series(std::iter::once(Circle::new((x, z, -y), 5, color.filled())))
                    .msg()?;
            }
            if let Some(&(x, y, z)) = prs.last().and_then(|r| r.last()) {
                let marker = EmptyElement::at((x, z, -y))
                    + Rectangle::new([(-5, -5), (5, 5)], color.stroke_width(2));
                chart.draw_series(std::iter::once(marker)).msg()?;
            }
        }
        Ok(())
    }
}

impl Scene for PathsScene<'_> {
    fn size(&self) -> (u32, u32) {
        (SIZE.0, SIZE.1 + title_height(self.title))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        raster: bool,
    ) -> Result<(), String> {
        let (w, _) = root.dim_in_pixel();
        let top = draw_title(root, self.title, FIG_TITLE_PX, raster)?.max(PAD);
        let legend = self.legend(w);
        let bounds = (PAD as i32, (w - PAD) as i32);
        legend.draw(root, top as i32, w as i32 / 2, bounds, raster)?;
        let runs: Vec<Runs> = self.paths.iter().map(finite_runs).collect();
        let view = view_ranges(&runs);
        let area = root.margin(top + legend.height(), PAD, PAD, PAD);
        let mut chart = build_chart(&area, &view)?;
        self.draw_paths(&mut chart, &runs, view.zr.0, raster)?;
        draw_axis_titles(&chart, &area, &view, raster)
    }
}
