//! Lines that stay clean when they double back on themselves.
//!
//! plotters' bitmap backend draws a line wider than 1 px as one polygon around the whole
//! path with mitred joins; where a chattering signal reverses within a pixel column the mitre
//! shoots far out of the plot, and the self-overlapping polygon can leave holes.
//! [`draw_stroke`] avoids both: on a raster backend it draws the path with a square brush of
//! `width` x `width` anti-aliased 1-px lines, which has no joins at all; on a vector backend
//! (SVG) it emits an ordinary path, whose joins the viewer bounds by its mitre limit. Dashes
//! are cut in pixel space, so that their length does not depend on the data's scale.

use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;

use super::frame::OrMsg;

type Px = (i32, i32);

/// Cuts a pixel polyline into dashes of `on` px separated by gaps of `off` px.
fn dashes(points: &[Px], on: f64, off: f64) -> Vec<Vec<Px>> {
    let mut out = Vec::new();
    let mut cur: Vec<Px> = Vec::new();
    let mut drawing = true;
    let mut left = on; // length left in the current dash or gap
    let round = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    for w in points.windows(2) {
        let (p, q) = (
            (w[0].0 as f64, w[0].1 as f64),
            (w[1].0 as f64, w[1].1 as f64),
        );
        let len = ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt();
        let mut done = 0.0;
        while len - done > left {
            done += left;
            let t = done / len;
            let at = round(p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1));
            if drawing {
                if cur.is_empty() {
                    cur.push(w[0]);
                }
                cur.push(at);
                out.push(std::mem::take(&mut cur));
                left = off;
            } else {
                cur.push(at);
                left = on;
            }
            drawing = !drawing;
        }
        left -= len - done;
        if drawing {
            if cur.is_empty() {
                cur.push(w[0]);
            }
            cur.push(w[1]);
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

/// Splits a pixel polyline so that no horizontal segment runs leftwards and no vertical
/// one upwards: plotters' bitmap backend draws such 1-px segments as empty rectangles,
/// leaving gaps. Those segments become two-point runs of their own, drawn the other way.
fn forward_runs(piece: &[Px]) -> Vec<Vec<Px>> {
    let mut out = Vec::new();
    let Some(&first) = piece.first() else {
        return out;
    };
    let mut cur = vec![first];
    for w in piece.windows(2) {
        let (p, q) = (w[0], w[1]);
        let backwards = (p.1 == q.1 && q.0 < p.0) || (p.0 == q.0 && q.1 < p.1);
        if backwards {
            if cur.len() >= 2 {
                out.push(std::mem::take(&mut cur));
            }
            out.push(vec![q, p]);
            cur = vec![q];
        } else {
            cur.push(q);
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

/// Draws the polyline `points` (guest coordinates of `coord`) on `area`, in pixels relative
/// to `area`; `raster` says whether the backend is a bitmap (use the brush).
pub(crate) fn draw_stroke<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, Shift>,
    coord: &CT,
    points: impl IntoIterator<Item = CT::From>,
    color: RGBAColor,
    (width, dashed): (u32, bool),
    raster: bool,
) -> Result<(), String> {
    let (bx, by) = area.get_base_pixel();
    let mut pts: Vec<Px> = Vec::new();
    for p in points {
        let (x, y) = coord.translate(&p);
        let q = (x - bx, y - by);
        if pts.last() != Some(&q) {
            pts.push(q);
        }
    }
    if pts.len() < 2 {
        return Ok(());
    }
    let pieces = if dashed {
        dashes(&pts, 9.0, 6.0)
    } else {
        vec![pts]
    };
    let width = width.max(1);
    let brush = raster && width > 1 && width <= 6;
    let w = width as i32;
    let offsets: Vec<Px> = if brush {
        let r = -(w - 1) / 2..=w / 2;
        r.clone()
            .flat_map(|dx| r.clone().map(move |dy| (dx, dy)))
            .collect()
    } else {
        vec![(0, 0)]
    };
    let shape = ShapeStyle {
        color,
        filled: false,
        stroke_width: if brush { 1 } else { width },
    };
    let pieces = if raster && shape.stroke_width == 1 {
        pieces.iter().flat_map(|p| forward_runs(p)).collect()
    } else {
        pieces
    };
    for piece in pieces {
        if offsets.len() == 1 {
            area.draw(&PathElement::new(piece, shape)).msg()?;
        } else {
            for &(dx, dy) in &offsets {
                let shifted: Vec<Px> = piece.iter().map(|&(x, y)| (x + dx, y + dy)).collect();
                area.draw(&PathElement::new(shifted, shape)).msg()?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dashes_alternate() {
        let d = dashes(&[(0, 0), (100, 0)], 9.0, 6.0);
        assert_eq!(d.len(), 7);
        assert_eq!(d[0], vec![(0, 0), (9, 0)]);
        assert_eq!(d[1], vec![(15, 0), (24, 0)]);
        // A dash that turns a corner keeps the corner.
        let d = dashes(&[(0, 0), (5, 0), (5, 10)], 9.0, 6.0);
        assert_eq!(d[0], vec![(0, 0), (5, 0), (5, 4)]);
    }

    #[test]
    fn backwards_segments_are_turned_round() {
        let runs = forward_runs(&[(5, 0), (4, 0), (3, 1), (3, 0), (4, 1)]);
        assert_eq!(
            runs,
            vec![
                vec![(4, 0), (5, 0)],
                vec![(4, 0), (3, 1)],
                vec![(3, 0), (3, 1)],
                vec![(3, 0), (4, 1)]
            ]
        );
    }
}
