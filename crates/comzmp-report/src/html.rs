//! A self-contained HTML report: inline SVG figures, tables and text, no scripts, no external
//! resources (it opens offline, from a file).

use std::fmt::Write as _;

/// One table: a caption, a header row and rows of cells (plain text; escaped here).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Caption above the table.
    pub caption: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<String>>,
}

/// One section of the report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    /// Heading.
    pub title: String,
    /// Paragraphs of plain text.
    pub paragraphs: Vec<String>,
    /// Tables.
    pub tables: Vec<Table>,
    /// Figures: (caption, SVG document), inlined.
    pub figures: Vec<(String, String)>,
    /// Warnings, listed in a box.
    pub warnings: Vec<String>,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Title.
    pub title: String,
    /// The exact command, version and settings that produced it.
    pub provenance: Vec<String>,
    /// Sections in order.
    pub sections: Vec<Section>,
}

/// Escape text for HTML.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// Strip an XML declaration so that an SVG document can be inlined in HTML.
fn inline_svg(svg: &str) -> &str {
    let s = svg.trim_start();
    if s.starts_with("<?xml") {
        s.find("?>").map_or(s, |k| s[k + 2..].trim_start())
    } else {
        s
    }
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Arial,sans-serif;margin:2em auto;max-width:1100px;color:#222;line-height:1.4}\
h1{font-size:1.6em}h2{font-size:1.3em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
table{border-collapse:collapse;margin:1em 0}caption{text-align:left;font-weight:bold;padding:.3em 0}\
th,td{border:1px solid #bbb;padding:.25em .6em;text-align:right}th{background:#f0f3f8}\
td:first-child,th:first-child{text-align:left}\
figure{margin:1em 0}figure svg{max-width:100%;height:auto}figcaption{font-size:.9em;color:#555}\
.warn{background:#fff6e0;border:1px solid #e8c36a;padding:.5em 1em}.prov{font-family:monospace;font-size:.85em;color:#444}";

/// Render the report.
pub fn render(r: &Report) -> String {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(&r.title),
        escape(&r.title)
    );
    for s in &r.sections {
        let _ = writeln!(o, "<section>\n<h2>{}</h2>", escape(&s.title));
        for p in &s.paragraphs {
            let _ = writeln!(o, "<p>{}</p>", escape(p));
        }
        for t in &s.tables {
            let _ = writeln!(o, "<table>\n<caption>{}</caption>", escape(&t.caption));
            o.push_str("<tr>");
            for h in &t.header {
                let _ = write!(o, "<th>{}</th>", escape(h));
            }
            o.push_str("</tr>\n");
            for row in &t.rows {
                o.push_str("<tr>");
                for c in row {
                    let _ = write!(o, "<td>{}</td>", escape(c));
                }
                o.push_str("</tr>\n");
            }
            o.push_str("</table>\n");
        }
        for (caption, svg) in &s.figures {
            let _ = writeln!(
                o,
                "<figure>\n{}\n<figcaption>{}</figcaption>\n</figure>",
                inline_svg(svg),
                escape(caption)
            );
        }
        if !s.warnings.is_empty() {
            o.push_str("<div class=\"warn\"><strong>Warnings</strong><ul>\n");
            for w in &s.warnings {
                let _ = writeln!(o, "<li>{}</li>", escape(w));
            }
            o.push_str("</ul></div>\n");
        }
        o.push_str("</section>\n");
    }
    o.push_str("<section>\n<h2>Provenance</h2>\n");
    for p in &r.provenance {
        let _ = writeln!(o, "<p class=\"prov\">{}</p>", escape(p));
    }
    o.push_str("</section>\n</body>\n</html>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_nothing_external_is_referenced() {
        let r = Report {
            title: "a < b & c".into(),
            provenance: vec!["comzmp demo --out \"x\"".into()],
            sections: vec![Section {
                title: "S".into(),
                paragraphs: vec!["<script>alert(1)</script>".into()],
                tables: vec![Table {
                    caption: "T".into(),
                    header: vec!["p".into(), "v".into()],
                    rows: vec![vec!["k1".into(), "2.03".into()]],
                }],
                figures: vec![(
                    "fig".into(),
                    "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"></svg>"
                        .into(),
                )],
                warnings: vec!["w".into()],
            }],
        };
        let h = render(&r);
        assert!(h.contains("a &lt; b &amp; c"));
        assert!(!h.contains("<script>"));
        assert!(h.contains("<svg xmlns") && !h.contains("<?xml"));
        assert!(!h.contains("src=") && !h.contains("href="));
        assert!(h.contains("<td>k1</td><td>2.03</td>"));
    }
}
