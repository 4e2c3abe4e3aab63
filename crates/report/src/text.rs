//! Text for a terminal: lines wrapped to [`WIDTH`] columns.

/// The width of what the commands print (columns).
pub const WIDTH: usize = 100;

/// `text` with every line longer than `width` columns (characters) broken at spaces, the
/// continuation lines starting with `indent`; a word longer than a line stays whole. Line
/// breaks of `text` are kept, and a final newline.
pub fn wrap(text: &str, width: usize, indent: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    for (i, line) in text.split('\n').enumerate() {
        if i > 0 {
            out.push('\n');
        }
        wrap_line(line, width, indent, &mut out);
    }
    out
}

/// One line of [`wrap`], appended to `out`.
fn wrap_line(line: &str, width: usize, indent: &str, out: &mut String) {
    if line.chars().count() <= width {
        out.push_str(line);
        return;
    }
    // The line's own leading spaces stay on its first part.
    let lead = line.len() - line.trim_start_matches(' ').len();
    out.push_str(&line[..lead]);
    let mut used = lead;
    let mut first = true;
    for word in line[lead..].split(' ') {
        let n = word.chars().count();
        if !first && used + 1 + n > width {
            out.push('\n');
            out.push_str(indent);
            used = indent.chars().count();
        } else if !first {
            out.push(' ');
            used += 1;
        }
        out.push_str(word);
        used += n;
        first = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_lines_break_at_spaces_within_the_width() {
        let line = format!("  {}", "word ".repeat(40).trim_end());
        let w = wrap(&format!("short\n{line}\n"), 30, "    ");
        let lines: Vec<&str> = w.split('\n').collect();
        assert_eq!(lines[0], "short");
        assert!(lines[1].starts_with("  word"));
        assert!(lines[2..lines.len() - 1]
            .iter()
            .all(|l| l.starts_with("    word")));
        assert!(lines.iter().all(|l| l.chars().count() <= 30), "{w}");
        assert_eq!(lines.last(), Some(&""), "the final newline is kept");
        // Nothing but the breaks changes: the words, in order.
        let words: Vec<&str> = w.split_whitespace().collect();
        assert_eq!(words.len(), 41);
        // A word longer than the width stays whole, on a line of its own.
        let long = "x".repeat(40);
        assert_eq!(
            wrap(&format!("a {long} b"), 30, ""),
            format!("a\n{long}\nb")
        );
    }
}
