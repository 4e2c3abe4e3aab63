//! The HTML page and Markdown tables.

use uam_report::{base64_encode, markdown_table, HtmlPage};

#[test]
fn base64_known_vectors() {
    // RFC 4648, section 10.
    for (input, expected) in [
        ("", ""),
        ("f", "Zg=="),
        ("fo", "Zm8="),
        ("foo", "Zm9v"),
        ("foob", "Zm9vYg=="),
        ("fooba", "Zm9vYmE="),
        ("foobar", "Zm9vYmFy"),
    ] {
        assert_eq!(base64_encode(input.as_bytes()), expected);
    }
    let all: Vec<u8> = (0..=255).collect();
    let enc = base64_encode(&all);
    assert_eq!(enc.len(), 344);
    assert!(enc.starts_with("AAECAwQFBgcICQoLDA0ODxAREhMUFRYXGBkaGxwdHh8g"));
    assert!(enc.ends_with("+/w=="));
}

#[test]
fn page_embeds_figures_and_escapes_text() {
    let png = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a, 1, 2, 3];
    let mut page = HtmlPage::new("Results <paper-free> & more");
    page.paragraph("Gains: k1 < k2 & \"quoted\" 'single' <script>alert(1)</script>")
        .heading("Metrics")
        .table(
            &["controller", "RMSE (m)", "gain"],
            &[
                vec!["NTSTW".into(), "0.0213".into(), "-1.5e-3".into()],
                vec!["<b>ANTSTW</b>".into(), "12.5 %".into(), "n/a".into()],
            ],
        )
        .figure_png(&png, "Tracking of x & y")
        .list(&["one < two"])
        .preformatted("a\n<b>");
    let html = page.to_html();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains(&format!(
        "src=\"data:image/png;base64,{}\"",
        base64_encode(&png)
    )));
    assert!(html.contains("<title>Results &lt;paper-free&gt; &amp; more</title>"));
    assert!(html.contains("k1 &lt; k2 &amp; &quot;quoted&quot; &#39;single&#39; &lt;script&gt;"));
    assert!(!html.contains("<script>"));
    assert!(!html.contains("<b>"));
    assert!(html.contains("<td>&lt;b&gt;ANTSTW&lt;/b&gt;</td>"));
    assert!(html.contains("<td class=\"num\">0.0213</td>"));
    assert!(html.contains("<td class=\"num\">-1.5e-3</td>"));
    assert!(html.contains("<td class=\"num\">12.5 %</td>"));
    assert!(html.contains("<td>n/a</td>"));
    assert!(html.contains("<figcaption>Tracking of x &amp; y</figcaption>"));
    assert!(html.contains("alt=\"Tracking of x &amp; y\""));
    // Self-contained: no external resources.
    assert!(!html.contains("http://") && !html.contains("https://"));
    assert!(!html.contains("<link") && !html.contains("src=\"http"));

    let dir = tempfile::tempdir().unwrap();
    let fig = dir.path().join("f.png");
    std::fs::write(&fig, png).unwrap();
    let mut page = HtmlPage::new("t");
    page.figure_png_file(&fig, "from a file").unwrap();
    assert!(page
        .figure_png_file(dir.path().join("missing.png"), "x")
        .is_err());
    let out = dir.path().join("index.html");
    page.write(&out).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains(&base64_encode(&png)));
}

#[test]
fn markdown_tables_align_and_escape() {
    let md = markdown_table(
        &["law", "RMSE (m)", "note"],
        &[
            vec!["NTSTW".into(), "0.012".into(), "a|b".into()],
            vec!["ANTSTW".into(), "-0.5".into(), "line\nbreak".into()],
            vec!["short row".into()],
        ],
    );
    let lines: Vec<&str> = md.lines().collect();
    assert_eq!(lines.len(), 5);
    assert_eq!(lines[0], "| law       | RMSE (m) | note       |");
    assert_eq!(lines[1], "| --------- | -------: | ---------- |");
    assert_eq!(lines[2], "| NTSTW     |    0.012 | a\\|b       |");
    assert_eq!(lines[3], "| ANTSTW    |     -0.5 | line break |");
    assert_eq!(lines[4], "| short row |          |            |");
    assert_eq!(markdown_table::<&str>(&[], &[]), "");
}
