//! Text on raster figures, placed glyph by glyph.
//!
//! plotters 0.3.7 draws `ab_glyph` text with each glyph's ink at the pen position, dropping
//! the glyph's left side bearing, so letter spacing is uneven (`NTSTW` reads `N TSTW`). For
//! the text this crate lays out itself (titles, legends, axis titles, category names) we
//! therefore lay the string out with `ab_glyph` (advances and kerning of the bundled font)
//! and draw each glyph on its own, shifted so that its ink lands where the outline puts it.
//! SVG text is left to the viewer, as one string. Tick labels (digits, whose bearings are
//! nearly equal) are drawn by plotters.

use ab_glyph::{Font, FontRef, ScaleFont};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontTransform;

use super::font::{font, FONT_FAMILY};
use super::frame::{OrMsg, TEXT};

/// One glyph of a laid-out string.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Placed {
    c: char,
    /// Pen position (px from the start of the string), kerning included.
    pen: f32,
    /// Left edge of the glyph's ink (px from its pen position, rounded down as the
    /// rasterizer does); `None` for a glyph without an outline (a space).
    ink_left: Option<f32>,
}

/// `text` laid out at `size` px as `ab_glyph` (and plotters, which uses it) scales the font:
/// `size` is the height from descender to ascender. Returns the glyphs and the total advance
/// (px): the sum of the advances and of the kerning between neighbours.
fn layout(font: &FontRef<'static>, text: &str, size: u32) -> (Vec<Placed>, f32) {
    let f = font.as_scaled(size as f32);
    let mut pen = 0.0f32;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            pen += f.kern(p, id);
        }
        // The glyph at the origin, as plotters rasterizes a one-character string.
        let ink_left = f
            .outline_glyph(id.with_scale(f.scale()))
            .map(|o| o.px_bounds().min.x);
        glyphs.push(Placed { c, pen, ink_left });
        pen += f.h_advance(id);
        prev = Some(id);
    }
    (glyphs, pen)
}

/// Width of `text` at `size` px (px, rounded up).
pub(crate) fn text_width(text: &str, size: u32) -> u32 {
    match font() {
        Some(f) => layout(f, text, size).1.ceil() as u32,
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
    let font = match font() {
        Some(f) if raster => f,
        _ => {
            let style = style.pos(Pos::new(h, v));
            return area.draw(&Text::new(text.to_string(), pos, style)).msg();
        }
    };
    let (glyphs, width) = layout(font, text, size);
    let start = match h {
        HPos::Left => 0.0,
        HPos::Center => -width / 2.0,
        HPos::Right => -width,
    };
    let style = style.pos(Pos::new(HPos::Left, v));
    let mut buf = [0u8; 4];
    for g in glyphs {
        let Some(ink_left) = g.ink_left.filter(|_| !g.c.is_whitespace()) else {
            continue;
        };
        // plotters puts the glyph's ink box at the pen position: shift it by the ink's left
        // edge, so that the ink lands where the outline puts it.
        let along = (start + g.pen).round() as i32 + ink_left as i32;
        let (dx, dy) = transform.transform(along, 0);
        let at = (pos.0 + dx, pos.1 + dy);
        area.draw(&Text::new(
            g.c.encode_utf8(&mut buf).to_string(),
            at,
            style.clone(),
        ))
        .msg()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use ab_glyph::{point, GlyphId};

    use super::*;

    fn bundled() -> &'static FontRef<'static> {
        font().expect("the bundled font parses")
    }

    #[test]
    fn reads_the_bundled_font() {
        let f = bundled();
        assert_ne!(f.glyph_id('A'), GlyphId(0));
        assert_ne!(f.glyph_id('\u{2081}'), GlyphId(0), "subscript one");
        assert_ne!(f.glyph_id('\u{03b7}'), GlyphId(0), "eta");
        assert_eq!(f.glyph_id('\u{10ffff}'), GlyphId(0));
        // DejaVu Sans: digits share one advance; 'i' is narrower than 'W'.
        let w = |s: &str| text_width(s, 100);
        assert_eq!(w("0"), w("8"));
        assert!(w("i") < w("W"));
        assert!(w("NTSTW") > 4 * w("i"));
        assert_eq!(w(""), 0);
    }

    #[test]
    fn advance_is_the_sum_of_advances_and_kerning() {
        // Computed again in font units, then scaled: the scale is the one ab_glyph defines
        // (the pixel size spans the descender to the ascender).
        let f = bundled();
        let kerned = ["AV", "To", "Ty", "LT"]
            .iter()
            .filter(|s| {
                let mut c = s.chars();
                let (a, b) = (c.next().unwrap(), c.next().unwrap());
                f.kern_unscaled(f.glyph_id(a), f.glyph_id(b)) != 0.0
            })
            .count();
        for s in [
            "0123456789",
            "minimum",
            "e_x (m)",
            "AVATAR To Type",
            "\u{03b7}\u{2081}",
        ] {
            for size in [14, 17, 100] {
                let scale = size as f32 / f.height_unscaled();
                let ids: Vec<GlyphId> = s.chars().map(|c| f.glyph_id(c)).collect();
                let units: f32 = ids.iter().map(|&id| f.h_advance_unscaled(id)).sum::<f32>()
                    + ids
                        .windows(2)
                        .map(|w| f.kern_unscaled(w[0], w[1]))
                        .sum::<f32>();
                let (glyphs, advance) = layout(f, s, size);
                assert!(
                    (advance - units * scale).abs() < 1e-3,
                    "{s:?} at {size} px: {advance} vs {}",
                    units * scale
                );
                assert_eq!(text_width(s, size), advance.ceil() as u32);
                // Every pen position is the advance of the text before it.
                for (k, g) in glyphs.iter().enumerate() {
                    let before: String = s.chars().take(k).collect();
                    let (_, adv) = layout(f, &before, size);
                    let kern = if k > 0 {
                        f.as_scaled(size as f32).kern(ids[k - 1], ids[k])
                    } else {
                        0.0
                    };
                    assert!((g.pen - (adv + kern)).abs() < 1e-3, "{s:?}[{k}]");
                }
            }
        }
        eprintln!("{kerned} of the probed pairs are kerned by the font's kern table");
    }

    #[test]
    fn widths_match_plotters_layout() {
        // plotters sums the same advances and kerning through ab_glyph and truncates; we
        // round up.
        crate::ensure_font().unwrap();
        let mut buf = vec![0u8; 3 * 16 * 16];
        let area = BitMapBackend::with_buffer(&mut buf, (16, 16)).into_drawing_area();
        for s in [
            "0123456789",
            "minimum",
            "e_x (m)",
            "AVATAR To Type",
            "NTSTW",
        ] {
            let style = (FONT_FAMILY, 100).into_font().color(&TEXT);
            let (theirs, _) = area.estimate_text_size(s, &style).unwrap();
            let ours = text_width(s, 100);
            assert!(
                ours == theirs || ours == theirs + 1,
                "{s:?}: ours {ours}, plotters {theirs}"
            );
        }
    }

    /// The pixel columns with ink when `text` is drawn at 80 px with its left end at x = 20.
    fn ink_columns(text: &str) -> Vec<bool> {
        crate::ensure_font().unwrap();
        let (w, h) = (900u32, 140u32);
        let mut buf = vec![255u8; 3 * (w * h) as usize];
        {
            let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let anchor = (HPos::Left, VPos::Center);
            draw_text(&area, text, (20, 70), 80, anchor, false, true).unwrap();
            area.present().unwrap();
        }
        (0..w as usize)
            .map(|x| (0..h as usize).any(|y| buf[3 * (y * w as usize + x)] < 128))
            .collect()
    }

    #[test]
    fn glyphs_land_where_the_outlines_put_them() {
        // Reference: ab_glyph's own layout of the whole string (fractional pen positions,
        // kerning), glyph ink from the positioned outlines. Each glyph's drawn ink must lie
        // within its outline's pixel box, give or take the one pixel of rounding the pen
        // position to whole pixels costs.
        let f = bundled();
        let size = 80;
        let sf = f.as_scaled(size as f32);
        for text in ["NTSTW", "ANTSTW", "e_x (m)", "AVATAR"] {
            let (glyphs, _) = layout(f, text, size);
            let ink = ink_columns(text);
            let mut expected = vec![false; ink.len()];
            for g in &glyphs {
                let id = sf.glyph_id(g.c);
                let glyph = id.with_scale_and_position(sf.scale(), point(20.0 + g.pen, 0.0));
                let Some(o) = sf.outline_glyph(glyph) else {
                    continue;
                };
                let b = o.px_bounds();
                let (x0, x1) = (b.min.x as i64, b.max.x as i64);
                // The glyph's ink must reach both ends of its box (within a pixel) ...
                let lit = |x: i64| ink.get(x as usize).copied().unwrap_or(false);
                assert!(
                    (x0 - 1..=x0 + 1).any(lit) && (x1 - 2..=x1).any(lit),
                    "{text:?}: {:?} not drawn at {x0}..{x1}",
                    g.c
                );
                for x in (x0 - 1).max(0)..=(x1 + 1).min(ink.len() as i64 - 1) {
                    expected[x as usize] = true;
                }
            }
            // ... and no ink may fall outside the glyphs' boxes.
            for (x, (&i, &e)) in ink.iter().zip(&expected).enumerate() {
                assert!(!i || e, "{text:?}: stray ink at column {x}");
            }
        }
    }

    #[test]
    fn glyph_by_glyph_fixes_what_plotters_does_to_bearings() {
        // Drawn by plotters as one string, the ink of "NT" starts at the pen position (the
        // bearing of N dropped); drawn by us, it starts one bearing later.
        crate::ensure_font().unwrap();
        let f = bundled();
        let sf = f.as_scaled(80.0);
        let n_left = sf
            .outline_glyph(sf.glyph_id('N').with_scale(sf.scale()))
            .unwrap()
            .px_bounds()
            .min
            .x;
        assert!(
            n_left >= 4.0,
            "DejaVu's N has a bearing of about 6.7 px at 80 px"
        );
        let ours = ink_columns("N").iter().position(|&i| i).unwrap() as f32;
        assert!((ours - (20.0 + n_left)).abs() <= 1.0, "ours at {ours}");
        let (w, h) = (200u32, 140u32);
        let mut buf = vec![255u8; 3 * (w * h) as usize];
        {
            let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let style = (FONT_FAMILY, 80).into_font().color(&TEXT);
            area.draw(&Text::new("N", (20, 70), style)).unwrap();
            area.present().unwrap();
        }
        let theirs = (0..w as usize)
            .position(|x| (0..h as usize).any(|y| buf[3 * (y * w as usize + x)] < 128))
            .unwrap();
        assert!(theirs.abs_diff(20) <= 1, "plotters' ink at {theirs}");
    }
}
