//! One self-contained HTML page per result folder, and Markdown tables for `summary.md`.
//!
//! The page needs nothing but a browser: the style sheet is inline and figures are embedded as
//! base64 PNG data URIs, so it opens offline, from a mail attachment or an archive. Every
//! piece of text given to the builder is escaped; there is no way to inject raw HTML.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::ReportError;
use crate::fsio::write_atomic;

/// Standard base64 (RFC 4648 section 4, with `=` padding) of `bytes`.
pub fn base64_encode(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        let sextet = |i: u32| char::from(ALPHABET[((n >> (18 - 6 * i)) & 0x3f) as usize]);
        out.push(sextet(0));
        out.push(sextet(1));
        out.push(if chunk.len() > 1 { sextet(2) } else { '=' });
        out.push(if chunk.len() > 2 { sextet(3) } else { '=' });
    }
    out
}

/// Escapes text for use in HTML element content and in quoted attribute values.
pub fn escape_html(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Whether a table cell holds a number (so that it is right-aligned): an optional sign, a
/// decimal or exponent number, `NaN`/`inf`, optionally followed by `%`. Units belong in
/// the column header, so `"0.3 m"` is text.
pub fn is_numeric(cell: &str) -> bool {
    let s = cell.trim();
    let s = s.strip_suffix('%').unwrap_or(s).trim_end();
    let s = s
        .strip_prefix('+')
        .or_else(|| s.strip_prefix('-'))
        .or_else(|| s.strip_prefix('\u{2212}'))
        .unwrap_or(s);
    if s.is_empty()
        || !s.starts_with(|c: char| c.is_ascii_digit() || c == '.' || c == 'i' || c == 'N')
    {
        return false;
    }
    s.parse::<f64>().is_ok()
}

/// One block of page content.
#[derive(Debug, Clone)]
enum Block {
    Heading {
        level: u8,
        text: String,
    },
    Paragraph(String),
    Preformatted(String),
    List(Vec<String>),
    Table {
        caption: Option<String>,
        headers: Vec<String>,
        rows: Vec<Vec<String>>,
    },
    Figure {
        png_base64: String,
        caption: String,
    },
    /// Markup made by this crate (the 3-D view), written as it is.
    Trusted(String),
}

/// Builder of a self-contained HTML page.
///
/// ```
/// use uam_report::HtmlPage;
/// let mut page = HtmlPage::new("paper-free: results");
/// page.paragraph("NTSTW and ANTSTW <side by side>.")
///     .table(&["controller", "RMSE (m)"], &[vec!["NTSTW".into(), "0.012".into()]]);
/// let html = page.to_html();
/// assert!(html.contains("&lt;side by side&gt;"));
/// ```
#[derive(Debug, Clone)]
pub struct HtmlPage {
    title: String,
    blocks: Vec<Block>,
}

const CSS: &str = "\
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif;\
max-width:1200px;margin:2em auto;padding:0 1.5em;color:#1b1b1b;line-height:1.5;}\
h1{font-size:1.7em;border-bottom:2px solid #0072B2;padding-bottom:.2em;}\
h2{font-size:1.35em;margin-top:1.8em;border-bottom:1px solid #ddd;}\
h3{font-size:1.1em;margin-top:1.4em;}\
table{border-collapse:collapse;margin:1em 0;font-size:.92em;}\
caption{caption-side:top;text-align:left;font-weight:600;padding-bottom:.3em;}\
th,td{border:1px solid #d0d0d0;padding:.3em .7em;}\
th{background:#f0f4f8;text-align:left;}\
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap;}\
tr:nth-child(even) td{background:#fafafa;}\
figure{margin:1.5em 0;}\
figure img{max-width:100%;height:auto;border:1px solid #e4e4e4;}\
figcaption{font-size:.92em;color:#444;margin-top:.3em;}\
pre{background:#f6f8fa;padding:.8em;overflow-x:auto;font-size:.88em;}\
";

impl HtmlPage {
    /// A page with this title (shown as the `<title>` and as the top heading).
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            blocks: Vec::new(),
        }
    }

    /// A section heading (`<h2>`).
    pub fn heading(&mut self, text: impl Into<String>) -> &mut Self {
        self.heading_level(2, text)
    }

    /// A heading of the given level, clamped to 2..=4 (level 1 is the page title).
    pub fn heading_level(&mut self, level: u8, text: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Heading {
            level: level.clamp(2, 4),
            text: text.into(),
        });
        self
    }

    /// A paragraph of plain text (escaped).
    pub fn paragraph(&mut self, text: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Paragraph(text.into()));
        self
    }

    /// Preformatted text in a monospace block (for configurations, command lines, logs).
    pub fn preformatted(&mut self, text: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Preformatted(text.into()));
        self
    }

    /// A bulleted list.
    pub fn list<S: AsRef<str>>(&mut self, items: &[S]) -> &mut Self {
        self.blocks.push(Block::List(
            items.iter().map(|s| s.as_ref().to_owned()).collect(),
        ));
        self
    }

    /// A table; cells that hold numbers ([`is_numeric`]) are right-aligned.
    pub fn table<H: AsRef<str>>(&mut self, headers: &[H], rows: &[Vec<String>]) -> &mut Self {
        self.push_table(None, headers, rows)
    }

    /// A table with a caption above it.
    pub fn table_with_caption<H: AsRef<str>>(
        &mut self,
        caption: impl Into<String>,
        headers: &[H],
        rows: &[Vec<String>],
    ) -> &mut Self {
        self.push_table(Some(caption.into()), headers, rows)
    }

    fn push_table<H: AsRef<str>>(
        &mut self,
        caption: Option<String>,
        headers: &[H],
        rows: &[Vec<String>],
    ) -> &mut Self {
        self.blocks.push(Block::Table {
            caption,
            headers: headers.iter().map(|h| h.as_ref().to_owned()).collect(),
            rows: rows.to_vec(),
        });
        self
    }

    /// A figure from PNG bytes, embedded as a data URI, with a caption.
    pub fn figure_png(&mut self, png: &[u8], caption: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Figure {
            png_base64: base64_encode(png),
            caption: caption.into(),
        });
        self
    }

    /// Markup made by this crate itself (such as the 3-D view of [`crate::viewer`]), written
    /// as it is; not public, so that no caller can inject raw HTML.
    pub(crate) fn trusted_html(&mut self, html: String) -> &mut Self {
        self.blocks.push(Block::Trusted(html));
        self
    }

    /// A figure read from a PNG file (such as one written by [`crate::render`]).
    pub fn figure_png_file(
        &mut self,
        path: impl AsRef<Path>,
        caption: impl Into<String>,
    ) -> Result<&mut Self, ReportError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| ReportError::io(path, e))?;
        Ok(self.figure_png(&bytes, caption))
    }

    /// The complete page.
    pub fn to_html(&self) -> String {
        let mut h = String::with_capacity(4096);
        let title = escape_html(&self.title);
        h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
        let _ = writeln!(h, "<title>{title}</title>");
        let _ = writeln!(h, "<style>{CSS}</style>\n</head>\n<body>\n<h1>{title}</h1>");
        for block in &self.blocks {
            match block {
                Block::Heading { level, text } => {
                    let _ = writeln!(h, "<h{level}>{}</h{level}>", escape_html(text));
                }
                Block::Paragraph(text) => {
                    let _ = writeln!(h, "<p>{}</p>", escape_html(text));
                }
                Block::Preformatted(text) => {
                    let _ = writeln!(h, "<pre>{}</pre>", escape_html(text));
                }
                Block::List(items) => {
                    h.push_str("<ul>\n");
                    for item in items {
                        let _ = writeln!(h, "<li>{}</li>", escape_html(item));
                    }
                    h.push_str("</ul>\n");
                }
                Block::Table {
                    caption,
                    headers,
                    rows,
                } => {
                    h.push_str("<table>\n");
                    if let Some(c) = caption {
                        let _ = writeln!(h, "<caption>{}</caption>", escape_html(c));
                    }
                    h.push_str("<thead><tr>");
                    for head in headers {
                        let _ = write!(h, "<th scope=\"col\">{}</th>", escape_html(head));
                    }
                    h.push_str("</tr></thead>\n<tbody>\n");
                    for row in rows {
                        h.push_str("<tr>");
                        for cell in row {
                            if is_numeric(cell) {
                                let _ = write!(h, "<td class=\"num\">{}</td>", escape_html(cell));
                            } else {
                                let _ = write!(h, "<td>{}</td>", escape_html(cell));
                            }
                        }
                        h.push_str("</tr>\n");
                    }
                    h.push_str("</tbody>\n</table>\n");
                }
                Block::Figure {
                    png_base64,
                    caption,
                } => {
                    let cap = escape_html(caption);
                    let _ = writeln!(
                        h,
                        "<figure>\n<img src=\"data:image/png;base64,{png_base64}\" alt=\"{cap}\">\n\
                         <figcaption>{cap}</figcaption>\n</figure>"
                    );
                }
                Block::Trusted(html) => h.push_str(html),
            }
        }
        h.push_str("</body>\n</html>\n");
        h
    }

    /// Writes the page to `path` atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), ReportError> {
        write_atomic(path, self.to_html().as_bytes())
    }
}

/// Escapes a Markdown table cell: pipes and backslashes are escaped, line breaks become spaces.
fn escape_markdown_cell(cell: &str) -> String {
    let mut out = String::with_capacity(cell.len());
    for c in cell.chars() {
        match c {
            '|' => out.push_str("\\|"),
            '\\' => out.push_str("\\\\"),
            '\r' => {}
            '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A GitHub-flavoured Markdown table, its columns padded to equal width so that it also
/// reads well as plain text. A column whose non-empty cells are all numbers is right-aligned.
/// Rows shorter than the header are padded with empty cells; extra cells are kept.
///
/// ```
/// let md = uam_report::markdown_table(&["law", "RMSE (m)"], &[vec!["NTSTW".into(), "0.012".into()]]);
/// assert_eq!(md, "| law   | RMSE (m) |\n| ----- | -------: |\n| NTSTW |    0.012 |\n");
/// ```
pub fn markdown_table<H: AsRef<str>>(headers: &[H], rows: &[Vec<String>]) -> String {
    let ncols = rows
        .iter()
        .map(Vec::len)
        .chain(std::iter::once(headers.len()))
        .max()
        .unwrap_or(0);
    if ncols == 0 {
        return String::new();
    }
    let cell = |r: &[String], j: usize| {
        r.get(j)
            .map(|s| escape_markdown_cell(s))
            .unwrap_or_default()
    };
    let head: Vec<String> = (0..ncols)
        .map(|j| {
            headers
                .get(j)
                .map(|h| escape_markdown_cell(h.as_ref()))
                .unwrap_or_default()
        })
        .collect();
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| (0..ncols).map(|j| cell(r, j)).collect())
        .collect();
    let width = |s: &str| s.chars().count();
    let mut widths: Vec<usize> = head.iter().map(|h| width(h).max(3)).collect();
    let mut numeric = vec![true; ncols];
    let mut any = vec![false; ncols];
    for r in &body {
        for (j, c) in r.iter().enumerate() {
            widths[j] = widths[j].max(width(c));
            if !c.trim().is_empty() {
                any[j] = true;
                numeric[j] &= is_numeric(c);
            }
        }
    }
    let right: Vec<bool> = (0..ncols).map(|j| numeric[j] && any[j]).collect();
    let mut out = String::new();
    let line = |out: &mut String, cells: &[String]| {
        out.push('|');
        for (j, c) in cells.iter().enumerate() {
            let pad = widths[j] - width(c);
            if right[j] {
                let _ = write!(out, " {}{} |", " ".repeat(pad), c);
            } else {
                let _ = write!(out, " {}{} |", c, " ".repeat(pad));
            }
        }
        out.push('\n');
    };
    line(&mut out, &head);
    out.push('|');
    for j in 0..ncols {
        if right[j] {
            let _ = write!(out, " {}: |", "-".repeat(widths[j] - 1));
        } else {
            let _ = write!(out, " {} |", "-".repeat(widths[j]));
        }
    }
    out.push('\n');
    for r in &body {
        line(&mut out, r);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_rfc4648_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (input, expected) in cases {
            assert_eq!(base64_encode(input.as_bytes()), expected, "input {input:?}");
        }
        assert_eq!(base64_encode(&[0xff, 0xfe, 0xfd, 0x00]), "//79AA==");
    }

    #[test]
    fn numeric_cells() {
        for s in [
            "1",
            "-0.5",
            "+3e-4",
            "12.5 %",
            "NaN",
            "inf",
            "-inf",
            ".5",
            "\u{2212}2",
        ] {
            assert!(is_numeric(s), "{s}");
        }
        for s in [
            "",
            "abc",
            "0.3 m",
            "1,2",
            "e5",
            "-",
            "infinity and beyond",
            "Inf!",
        ] {
            assert!(!is_numeric(s), "{s}");
        }
    }
}
