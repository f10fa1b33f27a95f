//! The HTML replay: one self-contained file (data, script and style inside, no URL of any
//! kind), that replays a trace in any browser.
//!
//! The page is `viewer.html` with `viewer.css` and `viewer.js` put in; the trace goes in
//! verbatim as JSON in a `<script type="application/json" id="rhoplan-trace">`, and the colour
//! table of [`super::style`] in another, so the viewer and the pictures share one palette.
//! Inside the JSON, `<`, `>`, `&` and `/` are written as escapes (`\u003c`, `\u003e`,
//! `\u0026`, `\/`), so that no text of the trace can close the script element or look like a
//! URL; `JSON.parse` reads them back to the same characters.

use std::io::{self, Write};

use anyhow::{bail, Context, Result};
use rhoplan::trace::Trace;

use super::style::ViewerStyle;

const TEMPLATE: &str = include_str!("viewer.html");
const CSS: &str = include_str!("viewer.css");
const SCRIPT: &str = include_str!("viewer.js");

/// Write the HTML replay of `trace` into `w`.
pub fn write_html(w: &mut dyn Write, trace: &Trace) -> Result<()> {
    let mut rest = TEMPLATE;
    while let Some(open) = rest.find("{{") {
        w.write_all(&rest.as_bytes()[..open])?;
        let after = &rest[open + 2..];
        let Some(close) = after.find("}}") else {
            bail!("viewer template: unclosed placeholder");
        };
        match &after[..close] {
            "TITLE" => w.write_all(escape_text(&title(trace)).as_bytes())?,
            "CSS" => w.write_all(CSS.as_bytes())?,
            "SCRIPT" => w.write_all(SCRIPT.as_bytes())?,
            "STYLE" => serde_json::to_writer(JsonEscaper(&mut *w), &ViewerStyle::new())
                .context("writing the viewer's colours")?,
            "TRACE" => serde_json::to_writer(JsonEscaper(&mut *w), trace)
                .context("writing the trace into the viewer")?,
            other => bail!("viewer template: unknown placeholder {other}"),
        }
        rest = &after[close + 2..];
    }
    w.write_all(rest.as_bytes())?;
    Ok(())
}

/// The page title: the map, the robots and the policy.
fn title(trace: &Trace) -> String {
    let mut t = format!(
        "rhoplan replay: {}×{} map, {} robots, {} steps",
        trace.width,
        trace.height,
        trace.robots.len(),
        trace.steps.len()
    );
    if let Some(info) = &trace.info {
        t.push_str(&format!(
            ", policy {}, ω {} %",
            info.policy, info.change_rate
        ));
    }
    t
}

/// `s` as HTML text (no markup, and no `/` so that nothing reads as a URL).
fn escape_text(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            '/' => out.push_str("&#47;"),
            c => out.push(c),
        }
    }
    out
}

/// A writer of JSON text that escapes `<`, `>`, `&` and `/`. These characters occur in JSON
/// only inside strings, where the escapes mean the same characters.
struct JsonEscaper<'w>(&'w mut dyn Write);

impl Write for JsonEscaper<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let mut start = 0;
        for (i, &b) in buf.iter().enumerate() {
            let escape: &[u8] = match b {
                b'<' => b"\\u003c",
                b'>' => b"\\u003e",
                b'&' => b"\\u0026",
                b'/' => b"\\/",
                _ => continue,
            };
            self.0.write_all(&buf[start..i])?;
            self.0.write_all(escape)?;
            start = i + 1;
        }
        self.0.write_all(&buf[start..])?;
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::display::scene::tests::small;

    fn embedded(html: &str, id: &str) -> String {
        let open = format!("<script type=\"application/json\" id=\"{id}\">");
        let start = html.find(&open).unwrap() + open.len();
        let end = start + html[start..].find("</script>").unwrap();
        html[start..end].to_string()
    }

    #[test]
    fn hostile_text_stays_inside_the_json() {
        let mut trace = small();
        trace.info = Some(rhoplan::trace::TraceInfo {
            policy: "</script><script>alert(1)</script> http://x & y".to_string(),
            change_rate: 5.0,
            seed: 1,
            resolution: true,
            visibility: None,
            communication: None,
            motion: None,
            tasks: None,
            following: None,
            revealed: false,
        });
        let mut out = Vec::new();
        write_html(&mut out, &trace).unwrap();
        let html = String::from_utf8(out).unwrap();
        assert!(!html.contains("//"), "a URL-like text in the page");
        assert!(!html.contains("alert(1)</script>"));
        let back: Trace = serde_json::from_str(&embedded(&html, "rhoplan-trace")).unwrap();
        assert_eq!(back, trace);
        let style: serde_json::Value =
            serde_json::from_str(&embedded(&html, "rhoplan-style")).unwrap();
        assert_eq!(style["obstacle"], "#4D4D4D");
        assert_eq!(style["task_done"], "#00D26A");
        assert!(!html.contains("{{"), "a placeholder left in the page");
    }
}
