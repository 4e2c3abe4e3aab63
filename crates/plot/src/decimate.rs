//! Thinning long series for drawing without losing what the eye should see, and clipping
//! what is drawn to the plotting rectangle.

/// Thins `(x, y)` for a plot `columns` pixels wide showing `x_range`, keeping for every run
/// of consecutive points that fall into one pixel column its first, lowest, highest and last
/// point (in their original order; the "M4" scheme). The drawn polyline covers the same
/// pixels as the full one, so spikes and chattering stay visible, while a series is reduced
/// to at most about four points per pixel column.
///
/// Non-finite points (NaN or infinite in either coordinate) are skipped and break the line:
/// the result is a list of polylines. Points outside `x_range` are kept (each run of them
/// is thinned like a column); clip afterwards. Only the first `min(x.len(), y.len())` points
/// are used.
pub fn decimate_minmax(
    x: &[f64],
    y: &[f64],
    x_range: (f64, f64),
    columns: usize,
) -> Vec<Vec<(f64, f64)>> {
    let n = x.len().min(y.len());
    let span = x_range.1 - x_range.0;
    let scale = if span > 0.0 && span.is_finite() {
        columns.max(1) as f64 / span
    } else {
        0.0
    };
    let mut lines: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut line: Vec<(f64, f64)> = Vec::new();
    // The current bucket: pixel column and indices of its first, min, max and last points.
    let mut bucket: Option<(i64, [usize; 4])> = None;

    let flush = |bucket: &mut Option<(i64, [usize; 4])>, line: &mut Vec<(f64, f64)>| {
        if let Some((_, idx)) = bucket.take() {
            let mut idx = idx;
            idx.sort_unstable();
            let mut prev = usize::MAX;
            for i in idx {
                if i != prev {
                    line.push((x[i], y[i]));
                    prev = i;
                }
            }
        }
    };

    for i in 0..n {
        let (xi, yi) = (x[i], y[i]);
        if !(xi.is_finite() && yi.is_finite()) {
            flush(&mut bucket, &mut line);
            if !line.is_empty() {
                lines.push(std::mem::take(&mut line));
            }
            continue;
        }
        // `as` saturates, so points far outside the range land in the extreme columns.
        let col = ((xi - x_range.0) * scale).floor() as i64;
        match &mut bucket {
            Some((c, idx)) if *c == col => {
                if yi < y[idx[1]] {
                    idx[1] = i;
                }
                if yi > y[idx[2]] {
                    idx[2] = i;
                }
                idx[3] = i;
            }
            _ => {
                flush(&mut bucket, &mut line);
                bucket = Some((col, [i; 4]));
            }
        }
    }
    flush(&mut bucket, &mut line);
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// Thins a band `lo <= y <= hi` over `x` for a plot `columns` pixels wide: per run of points
/// in one pixel column, the lowest `lo` and highest `hi`, at the run's first and last `x`.
/// The thinned band covers the full one. Non-finite points break the band into pieces;
/// each piece is returned as `(x, lo, hi)` triples.
pub(crate) fn decimate_band(
    x: &[f64],
    lo: &[f64],
    hi: &[f64],
    x_range: (f64, f64),
    columns: usize,
) -> Vec<Vec<(f64, f64, f64)>> {
    let n = x.len().min(lo.len()).min(hi.len());
    let span = x_range.1 - x_range.0;
    let scale = if span > 0.0 && span.is_finite() {
        columns.max(1) as f64 / span
    } else {
        0.0
    };
    let mut pieces = Vec::new();
    let mut piece: Vec<(f64, f64, f64)> = Vec::new();
    // column, first x, last x, min lo, max hi
    let mut bucket: Option<(i64, f64, f64, f64, f64)> = None;
    let flush = |b: &mut Option<(i64, f64, f64, f64, f64)>, piece: &mut Vec<(f64, f64, f64)>| {
        if let Some((_, x0, x1, l, h)) = b.take() {
            piece.push((x0, l, h));
            if x1 != x0 {
                piece.push((x1, l, h));
            }
        }
    };
    for i in 0..n {
        let (xi, li, hi_) = (x[i], lo[i].min(hi[i]), lo[i].max(hi[i]));
        if !(xi.is_finite() && li.is_finite() && hi_.is_finite()) {
            flush(&mut bucket, &mut piece);
            if !piece.is_empty() {
                pieces.push(std::mem::take(&mut piece));
            }
            continue;
        }
        let col = ((xi - x_range.0) * scale).floor() as i64;
        match &mut bucket {
            Some((c, _, x1, l, h)) if *c == col => {
                *x1 = xi;
                *l = l.min(li);
                *h = h.max(hi_);
            }
            _ => {
                flush(&mut bucket, &mut piece);
                bucket = Some((col, xi, xi, li, hi_));
            }
        }
    }
    flush(&mut bucket, &mut piece);
    if !piece.is_empty() {
        pieces.push(piece);
    }
    pieces
}

/// An axis-aligned rectangle `[x0, x1] x [y0, y1]` in data coordinates.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rect {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl Rect {
    /// The rectangle grown by a tiny fraction of its size, so that points on the border are
    /// kept despite rounding.
    pub(crate) fn inflated(self) -> Self {
        let dx = (self.x1 - self.x0) * 1e-9;
        let dy = (self.y1 - self.y0) * 1e-9;
        Self {
            x0: self.x0 - dx,
            x1: self.x1 + dx,
            y0: self.y0 - dy,
            y1: self.y1 + dy,
        }
    }
}

/// Liang-Barsky: the part of segment `p`-`q` inside `r`, if any.
fn clip_segment(p: (f64, f64), q: (f64, f64), r: &Rect) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (den, num) in [
        (-dx, p.0 - r.x0),
        (dx, r.x1 - p.0),
        (-dy, p.1 - r.y0),
        (dy, r.y1 - p.1),
    ] {
        if den == 0.0 {
            if num < 0.0 {
                return None;
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    let at = |t: f64| {
        if t == 0.0 {
            p
        } else if t == 1.0 {
            q
        } else {
            // On the rectangle's edge in exact arithmetic: clamp away the rounding (which
            // differs with and without fused multiply-add).
            (
                (p.0 + t * dx).clamp(r.x0, r.x1),
                (p.1 + t * dy).clamp(r.y0, r.y1),
            )
        }
    };
    Some((at(t0), at(t1)))
}

fn inside(p: (f64, f64), r: &Rect) -> bool {
    p.0 >= r.x0 && p.0 <= r.x1 && p.1 >= r.y0 && p.1 <= r.y1
}

/// The parts of a polyline inside `r`, each a polyline of its own. A polyline of one point
/// is kept (as a one-point polyline) if the point is inside.
pub(crate) fn clip_polyline(points: &[(f64, f64)], r: &Rect) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    if points.len() == 1 {
        if inside(points[0], r) {
            out.push(points.to_vec());
        }
        return out;
    }
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in points.windows(2) {
        match clip_segment(w[0], w[1], r) {
            Some((a, b)) => {
                if cur.last() != Some(&a) {
                    if !cur.is_empty() {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.push(a);
                }
                cur.push(b);
                if b != w[1] {
                    out.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Sutherland-Hodgman: polygon `poly` clipped to `r` (may be empty).
pub(crate) fn clip_polygon(poly: &[(f64, f64)], r: &Rect) -> Vec<(f64, f64)> {
    type Edge = (
        fn((f64, f64), &Rect) -> bool,
        fn((f64, f64), (f64, f64), &Rect) -> (f64, f64),
    );
    fn lerp_x(p: (f64, f64), q: (f64, f64), x: f64) -> (f64, f64) {
        let t = (x - p.0) / (q.0 - p.0);
        (x, p.1 + t * (q.1 - p.1))
    }
    fn lerp_y(p: (f64, f64), q: (f64, f64), y: f64) -> (f64, f64) {
        let t = (y - p.1) / (q.1 - p.1);
        (p.0 + t * (q.0 - p.0), y)
    }
    let edges: [Edge; 4] = [
        (|p, r| p.0 >= r.x0, |p, q, r| lerp_x(p, q, r.x0)),
        (|p, r| p.0 <= r.x1, |p, q, r| lerp_x(p, q, r.x1)),
        (|p, r| p.1 >= r.y0, |p, q, r| lerp_y(p, q, r.y0)),
        (|p, r| p.1 <= r.y1, |p, q, r| lerp_y(p, q, r.y1)),
    ];
    let mut cur = poly.to_vec();
    for (is_in, cut) in edges {
        if cur.is_empty() {
            break;
        }
        let input = std::mem::take(&mut cur);
        let mut prev = *input.last().expect("non-empty");
        for &p in &input {
            match (is_in(p, r), is_in(prev, r)) {
                (true, true) => cur.push(p),
                (true, false) => {
                    cur.push(cut(prev, p, r));
                    cur.push(p);
                }
                (false, true) => cur.push(cut(prev, p, r)),
                (false, false) => {}
            }
            prev = p;
        }
    }
    cur
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping() {
        let r = Rect {
            x0: 0.0,
            x1: 1.0,
            y0: 0.0,
            y1: 1.0,
        };
        let parts = clip_polyline(&[(-1.0, 0.5), (0.5, 0.5), (2.0, 0.5)], &r);
        assert_eq!(parts, vec![vec![(0.0, 0.5), (0.5, 0.5), (1.0, 0.5)]]);
        let parts = clip_polyline(&[(0.5, 0.5), (0.5, 2.0), (0.6, 0.5)], &r);
        assert_eq!(parts.len(), 2);
        assert!(clip_polyline(&[(2.0, 2.0), (3.0, 3.0)], &r).is_empty());
        let sq = clip_polygon(&[(-1.0, -1.0), (2.0, -1.0), (2.0, 2.0), (-1.0, 2.0)], &r);
        assert_eq!(sq.len(), 4);
        for p in sq {
            assert!(inside(p, &r.inflated()));
        }
    }

    #[test]
    fn band_covers_the_full_band() {
        let x: Vec<f64> = (0..1000).map(|i| i as f64).collect();
        let lo: Vec<f64> = x.iter().map(|v| -(v * 0.1).sin().abs()).collect();
        let hi: Vec<f64> = x.iter().map(|v| (v * 0.37).cos().abs()).collect();
        let pieces = decimate_band(&x, &lo, &hi, (0.0, 999.0), 50);
        assert_eq!(pieces.len(), 1);
        assert!(pieces[0].len() <= 2 * 51);
        let min_lo = pieces[0].iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let max_hi = pieces[0]
            .iter()
            .map(|p| p.2)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(min_lo, lo.iter().copied().fold(f64::INFINITY, f64::min));
        assert_eq!(max_hi, hi.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    }
}
