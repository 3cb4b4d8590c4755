//! `report.md`: the report's tables as Markdown (pipes in cells escaped),
//! the plots as image links to `plots/*.svg` and the worst frames as image
//! links to their full-size overlays under `overlays/`.

use std::fmt::Write as _;

use super::figures::Plot;
use super::schema::{OverlayImage, Report, ScenarioRun};
use super::tables::{Table, sections};

impl Table {
    /// The table in Markdown.
    pub(super) fn markdown(&self) -> String {
        let esc = |c: &String| c.replace('|', "\\|");
        let mut s = format!(
            "| {} |\n",
            self.header.iter().map(esc).collect::<Vec<_>>().join(" | ")
        );
        s.push_str(&format!("|{}\n", "---|".repeat(self.header.len())));
        for r in &self.rows {
            s.push_str(&format!(
                "| {} |\n",
                r.iter()
                    .map(|c| c.replace('|', "\\|"))
                    .collect::<Vec<_>>()
                    .join(" | ")
            ));
        }
        s
    }
}

/// `report.md`.
pub fn markdown(
    report: &Report,
    runs: &[ScenarioRun],
    plots: &[Plot],
    overlays: &[OverlayImage],
) -> String {
    let mut md = format!(
        "# tireeye eval report\n\n{} {}\n\n",
        report.tool, report.version
    );
    for (heading, text, table) in sections(report, runs) {
        let _ = write!(md, "## {heading}\n\n");
        if !text.is_empty() {
            let _ = write!(md, "{text}\n\n");
        }
        md.push_str(&table.markdown());
        md.push('\n');
    }
    md.push_str("## Plots\n\n");
    for p in plots {
        let _ = write!(
            md,
            "### {}\n\n![{}](plots/{})\n\n",
            p.title, p.title, p.file_name
        );
    }
    if !overlays.is_empty() {
        md.push_str("## Worst frames\n\n");
        for o in overlays {
            let _ = write!(
                md,
                "![{}]({})\n\n{}\n\n",
                o.caption,
                o.relative_path(),
                o.caption
            );
        }
    }
    md
}
