//! Text on raster figures, placed glyph by glyph.
//!
//! plotters 0.3.7 draws `ab_glyph` text with each glyph's ink at the pen position, dropping
//! the glyph's left side bearing, so letter spacing is uneven (`NTSTW` reads `N TSTW`). For
//! the text this crate lays out itself (titles, legends, axis titles, category names) we
//! therefore read the advance widths and side bearings from the bundled font's `hmtx` table
//! and draw each glyph on its own at the right place. SVG text is left to the viewer, as one
//! string. Tick labels (digits, whose bearings are nearly equal) are drawn by plotters.
//! **Choice:** no kerning; the pairs DejaVu kerns (`AV`, `To`) come out a little loose.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontTransform;

use super::font::{font_bytes, FONT_FAMILY};
use super::frame::{OrMsg, TEXT};

/// Horizontal metrics of the bundled font, read from its `hhea`, `hmtx` and `cmap` tables.
struct Metrics {
    data: &'static [u8],
    /// Offset of the `hmtx` table.
    hmtx: usize,
    /// Number of long horizontal metrics (`hhea.numberOfHMetrics`).
    n_long: usize,
    /// Ascender minus descender (font units): `ab_glyph` scales a font so that this is the
    /// requested pixel size.
    height: f64,
    /// Offset of the chosen `cmap` subtable and its format (4 or 12).
    cmap: (usize, u16),
}

fn u16_at(d: &[u8], o: usize) -> Option<u16> {
    Some(u16::from_be_bytes([*d.get(o)?, *d.get(o + 1)?]))
}

fn i16_at(d: &[u8], o: usize) -> Option<i16> {
    u16_at(d, o).map(|v| v as i16)
}

fn u32_at(d: &[u8], o: usize) -> Option<u32> {
    Some(u32::from_be_bytes([
        *d.get(o)?,
        *d.get(o + 1)?,
        *d.get(o + 2)?,
        *d.get(o + 3)?,
    ]))
}

impl Metrics {
    fn parse(data: &'static [u8]) -> Option<Self> {
        let n_tables = usize::from(u16_at(data, 4)?);
        let table = |tag: &[u8; 4]| -> Option<usize> {
            (0..n_tables).find_map(|i| {
                let rec = 12 + 16 * i;
                (data.get(rec..rec + 4)? == tag)
                    .then(|| u32_at(data, rec + 8).map(|o| o as usize))?
            })
        };
        let hhea = table(b"hhea")?;
        let hmtx = table(b"hmtx")?;
        let cmap = table(b"cmap")?;
        let ascender = f64::from(i16_at(data, hhea + 4)?);
        let descender = f64::from(i16_at(data, hhea + 6)?);
        let n_long = usize::from(u16_at(data, hhea + 34)?);
        // Prefer the full-Unicode subtable (3, 10; format 12), then the BMP one (3, 1; format 4).
        let n_sub = usize::from(u16_at(data, cmap + 2)?);
        let mut best: Option<(usize, u16)> = None;
        for i in 0..n_sub {
            let rec = cmap + 4 + 8 * i;
            let (platform, encoding) = (u16_at(data, rec)?, u16_at(data, rec + 2)?);
            let off = cmap + u32_at(data, rec + 4)? as usize;
            let format = u16_at(data, off)?;
            let unicode = matches!((platform, encoding), (3, 1) | (3, 10) | (0, _));
            if unicode && (format == 12 || (format == 4 && best.is_none())) {
                best = Some((off, format));
            }
        }
        (ascender - descender > 0.0 && n_long > 0).then_some(Self {
            data,
            hmtx,
            n_long,
            height: ascender - descender,
            cmap: best?,
        })
    }

    fn glyph(&self, c: char) -> u16 {
        self.lookup(u32::from(c)).unwrap_or(0)
    }

    fn lookup(&self, c: u32) -> Option<u16> {
        let d = self.data;
        let (off, format) = self.cmap;
        if format == 12 {
            let n = u32_at(d, off + 12)? as usize;
            let (mut lo, mut hi) = (0usize, n);
            while lo < hi {
                let mid = (lo + hi) / 2;
                let g = off + 16 + 12 * mid;
                let (start, end) = (u32_at(d, g)?, u32_at(d, g + 4)?);
                if c < start {
                    hi = mid;
                } else if c > end {
                    lo = mid + 1;
                } else {
                    return Some((u32_at(d, g + 8)? + (c - start)) as u16);
                }
            }
            return None;
        }
        let c = u16::try_from(c).ok()?;
        let seg2 = usize::from(u16_at(d, off + 6)?);
        let ends = off + 14;
        let starts = ends + seg2 + 2;
        let deltas = starts + seg2;
        let ranges = deltas + seg2;
        for s in (0..seg2).step_by(2) {
            if u16_at(d, ends + s)? < c {
                continue;
            }
            let start = u16_at(d, starts + s)?;
            if c < start {
                return None;
            }
            let delta = u16_at(d, deltas + s)?;
            let range = usize::from(u16_at(d, ranges + s)?);
            if range == 0 {
                return Some(c.wrapping_add(delta));
            }
            let at = ranges + s + range + 2 * usize::from(c - start);
            let g = u16_at(d, at)?;
            return Some(if g == 0 { 0 } else { g.wrapping_add(delta) });
        }
        None
    }

    /// Advance width and left side bearing of glyph `g` (font units).
    fn h_metrics(&self, g: u16) -> (f64, f64) {
        let d = self.data;
        let g = usize::from(g);
        let long = g.min(self.n_long - 1);
        let adv = u16_at(d, self.hmtx + 4 * long).unwrap_or(0);
        let lsb = if g < self.n_long {
            i16_at(d, self.hmtx + 4 * g + 2)
        } else {
            i16_at(d, self.hmtx + 4 * self.n_long + 2 * (g - self.n_long))
        }
        .unwrap_or(0);
        (f64::from(adv), f64::from(lsb))
    }
}

fn metrics() -> Option<&'static Metrics> {
    static M: OnceLock<Option<Metrics>> = OnceLock::new();
    M.get_or_init(|| Metrics::parse(font_bytes())).as_ref()
}

/// Glyph positions of `text` at `size` px: per character, the pen position and the left
/// side bearing (px), and the total advance.
fn layout(m: &Metrics, text: &str, size: u32) -> (Vec<(char, f64, f64)>, f64) {
    let scale = f64::from(size) / m.height;
    let mut pen = 0.0;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let (adv, lsb) = m.h_metrics(m.glyph(c));
        glyphs.push((c, pen, lsb * scale));
        pen += adv * scale;
    }
    (glyphs, pen)
}

/// Width of `text` at `size` px (px, rounded up).
pub(crate) fn text_width(text: &str, size: u32) -> u32 {
    match metrics() {
        Some(m) => layout(m, text, size).1.ceil() as u32,
        // Rough fallback: DejaVu Sans averages about 0.55 em per character.
        None => (text.chars().count() as f64 * 0.55 * f64::from(size)).ceil() as u32,
    }
}

/// Draws `text` at `pos` (pixels of `area`) in the bundled font at `size` px, anchored as
/// given, optionally rotated to read upwards; glyph by glyph on raster backends.
pub(crate) fn draw_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    pos: (i32, i32),
    size: u32,
    (h, v): (HPos, VPos),
    upwards: bool,
    raster: bool,
) -> Result<(), String> {
    if text.is_empty() {
        return Ok(());
    }
    let transform = if upwards {
        FontTransform::Rotate270
    } else {
        FontTransform::None
    };
    let style = (FONT_FAMILY, size)
        .into_font()
        .transform(transform.clone())
        .color(&TEXT);
    let m = match metrics() {
        Some(m) if raster => m,
        _ => {
            let style = style.pos(Pos::new(h, v));
            return area.draw(&Text::new(text.to_string(), pos, style)).msg();
        }
    };
    let (glyphs, width) = layout(m, text, size);
    let start = match h {
        HPos::Left => 0.0,
        HPos::Center => -width / 2.0,
        HPos::Right => -width,
    };
    let style = style.pos(Pos::new(HPos::Left, v));
    let mut buf = [0u8; 4];
    for (c, pen, lsb) in glyphs {
        if c.is_whitespace() {
            continue;
        }
        // plotters puts the glyph's ink box (which starts at floor(lsb)) at the pen position.
        let along = (start + pen).round() as i32 + lsb.floor() as i32;
        let (dx, dy) = transform.transform(along, 0);
        let at = (pos.0 + dx, pos.1 + dy);
        area.draw(&Text::new(
            c.encode_utf8(&mut buf).to_string(),
            at,
            style.clone(),
        ))
        .msg()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_bundled_font() {
        let m = metrics().expect("the bundled font parses");
        assert_ne!(m.glyph('A'), 0);
        assert_ne!(m.glyph('\u{2081}'), 0, "subscript one");
        assert_ne!(m.glyph('\u{03b7}'), 0, "eta");
        assert_eq!(m.glyph('\u{10ffff}'), 0);
        // DejaVu Sans: digits share one advance; 'i' is narrower than 'W'.
        let w = |s: &str| text_width(s, 100);
        assert_eq!(w("0"), w("8"));
        assert!(w("i") < w("W"));
        assert!(w("NTSTW") > 4 * w("i"));
    }

    #[test]
    fn widths_match_plotters_layout() {
        // plotters sums the same advances (plus kerning) through ab_glyph: for text without
        // kerned pairs the two widths agree, which checks our reading of the scale.
        crate::plot::ensure_font().unwrap();
        let mut buf = vec![0u8; 3 * 16 * 16];
        let area = BitMapBackend::with_buffer(&mut buf, (16, 16)).into_drawing_area();
        for s in ["0123456789", "minimum", "e_x (m)"] {
            let style = (FONT_FAMILY, 100).into_font().color(&TEXT);
            let (theirs, _) = area.estimate_text_size(s, &style).unwrap();
            let ours = text_width(s, 100);
            assert!(
                ours.abs_diff(theirs) <= 2,
                "{s:?}: ours {ours}, plotters {theirs}"
            );
        }
    }
}
