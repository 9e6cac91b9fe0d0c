//! HTML building blocks: escaping (every text from a file goes through [`escape`]), number
//! formatting, tables and the page with its inline style sheet (no script, no font, nothing
//! fetched).

use std::fmt::Write as _;

/// Text for HTML element content and quoted attribute values: `& < > " '` escaped.
pub fn escape(text: &str) -> String {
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

/// What the report shows for a value the calibration file does not hold.
pub const NOT_RECORDED: &str = "not recorded";

/// `v` with `decimals` decimals, or "n/a" when it is not finite.
pub fn num(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "n/a".into()
    }
}

/// A table cell's content: raw HTML (already escaped) or text (escaped when written).
#[derive(Debug, Clone)]
pub enum Cell {
    /// Text, escaped when written.
    Text(String),
    /// A number, right-aligned.
    Num(String),
    /// Markup made by this module (already escaped).
    Html(String),
}

impl Cell {
    /// A text cell.
    pub fn text(s: impl Into<String>) -> Self {
        Cell::Text(s.into())
    }

    /// A numeric cell with `decimals` decimals.
    pub fn num(v: f64, decimals: usize) -> Self {
        Cell::Num(num(v, decimals))
    }

    /// A pass/fail badge.
    pub fn verdict(pass: bool) -> Self {
        Cell::Html(if pass {
            r#"<span class="pass">pass</span>"#.into()
        } else {
            r#"<span class="fail">fail</span>"#.into()
        })
    }

    /// Text shown in grey ("not recorded", "n/a").
    pub fn muted(s: &str) -> Self {
        Cell::Html(format!(r#"<span class="muted">{}</span>"#, escape(s)))
    }
}

/// A table with a header row; `class` names the table for the style sheet and tests.
pub fn table(class: &str, header: &[&str], rows: &[Vec<Cell>]) -> String {
    let mut s = format!(r#"<table class="{}"><thead><tr>"#, escape(class));
    for h in header {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr></thead><tbody>");
    for row in rows {
        s.push_str("<tr>");
        for c in row {
            match c {
                Cell::Text(t) => {
                    let _ = write!(s, "<td>{}</td>", escape(t));
                }
                Cell::Num(t) => {
                    let _ = write!(s, r#"<td class="n">{}</td>"#, escape(t));
                }
                Cell::Html(h) => {
                    let _ = write!(s, "<td>{h}</td>");
                }
            }
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    s
}

/// A paragraph of text.
pub fn para(text: &str) -> String {
    format!("<p>{}</p>", escape(text))
}

/// A paragraph in grey.
pub fn note(text: &str) -> String {
    format!(r#"<p class="note">{}</p>"#, escape(text))
}

/// A section with a heading and an id.
pub fn section(id: &str, heading: &str, body: &str) -> String {
    format!(
        r#"<section id="{}"><h2>{}</h2>{body}</section>"#,
        escape(id),
        escape(heading)
    )
}

const STYLE: &str = "\
body{font-family:sans-serif;margin:16px 24px;color:#1a1a1a;background:#fff;font-size:14px}\
h1{font-size:22px;margin:0 0 4px}h2{font-size:17px;margin:22px 0 8px;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;margin:6px 0}th,td{border:1px solid #d0d0d0;padding:2px 6px;\
text-align:left;vertical-align:top}th{background:#f0f0f0}td.n{text-align:right;\
font-variant-numeric:tabular-nums}.pass{color:#fff;background:#1d7a35;padding:0 6px;\
border-radius:3px}.fail{color:#fff;background:#b3261e;padding:0 6px;border-radius:3px}\
.muted,.note{color:#666}.verdict{font-size:16px;margin:8px 0}code{font-size:12px}\
.plots{display:flex;flex-wrap:wrap;gap:12px}.plots figure{margin:0}\
figcaption{color:#444;max-width:560px;font-size:12px}\
svg.plot{background:#fff;border:1px solid #ccc}\
svg .area{fill:#fbfbfb;stroke:#444;stroke-width:1}svg .grid{stroke:#e4e4e4;stroke-width:1}\
svg .tick{stroke:#444;fill:#333;font-size:11px}svg text.tick{stroke:none}\
svg .label{font-size:12px;fill:#222}svg .title{font-size:13px;font-weight:bold;fill:#222}\
svg .mark{font-size:10px;fill:#222}svg .scale{font-size:11px;fill:#0a5a2a}\
svg .legend-bg{fill:#fff;fill-opacity:0.85;stroke:#ccc}\
";

/// The whole page: `title`, then `body` (already HTML).
pub fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width\">\
         <title>{}</title><style>{STYLE}</style></head><body>{body}</body></html>\n",
        escape(title)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup_and_quotes() {
        assert_eq!(
            escape(r#"<script>alert("x")</script> & 'y'"#),
            "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &#39;y&#39;"
        );
        let t = table(
            "t",
            &["<h>"],
            &[vec![Cell::text("a<b"), Cell::num(f64::NAN, 2)]],
        );
        assert!(t.contains("&lt;h&gt;") && t.contains("a&lt;b") && t.contains("n/a"));
    }
}
