//! The HTML and Markdown pages of `report` and `summarize`, rendered from
//! the templates in `src/report/templates/` (compiled into the binary) by
//! minijinja. Templates whose name ends in `.html` escape every value they
//! print (`&`, `<`, `>`, `"`, `'`), so no text from a log, a summary or a
//! path can change the page; `|safe` marks the few values that are markup
//! by construction (the inline CSS). The Markdown template escapes table
//! cells with the `md` filter ([`md_escape`]).
use std::sync::OnceLock;

use minijinja::Environment;
use serde::Serialize;

use crate::error::{Error, Result};

/// The report page (`report.html`).
pub const REPORT_HTML: &str = "report.html";
/// The report in Markdown (`report.md`).
pub const REPORT_MD: &str = "report.md";
/// The fleet table of `summarize --html`.
pub const FLEET_HTML: &str = "fleet.html";

/// A text for a Markdown table cell: `|` escaped, line breaks made spaces.
pub fn md_escape(s: &str) -> String {
    s.replace('|', "\\|").replace(['\r', '\n'], " ")
}

fn environment() -> &'static Environment<'static> {
    static ENV: OnceLock<Environment<'static>> = OnceLock::new();
    ENV.get_or_init(|| {
        let mut env = Environment::new();
        env.set_keep_trailing_newline(true);
        env.add_filter("md", |s: String| md_escape(&s));
        for (name, text) in [
            (REPORT_HTML, include_str!("templates/report.html")),
            (REPORT_MD, include_str!("templates/report.md")),
            (FLEET_HTML, include_str!("templates/fleet.html")),
        ] {
            // The templates are part of the source: one that does not parse
            // fails every test that renders it.
            env.add_template(name, text)
                .unwrap_or_else(|e| panic!("template {name}: {e}"));
        }
        env
    })
}

/// Renders the template `name` with the values of `ctx`.
pub fn render(name: &str, ctx: &impl Serialize) -> Result<String> {
    environment()
        .get_template(name)
        .and_then(|t| t.render(ctx))
        .map_err(|e| Error::Serialize(format!("rendering {name}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_is_escaped_markdown_is_not() {
        let ctx = serde_json::json!({
            "title": "<a href=\"x\">&'</a>",
            "rows": [], "totals": {},
        });
        let h = render(FLEET_HTML, &ctx).unwrap();
        assert!(
            h.contains("<h1>&lt;a href=&quot;x&quot;&gt;&amp;&#x27;&lt;&#x2f;a&gt;</h1>"),
            "{h}"
        );
        assert_eq!(md_escape("a|b\nc"), "a\\|b c");
    }
}
