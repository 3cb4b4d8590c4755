//! The report of `tireeye eval` (DESIGN.md, "Report written by tireeye
//! eval"), one module per part:
//!
//! - `schema`: the types of `report.json` and of what the caller hands over
//!   ([`ScenarioRun`], [`OverlayImage`]);
//! - `score`: the figures ([`build_report`], [`worst_sequences`],
//!   [`paper_figure`]);
//! - `figures`: the plots ([`render_plots`], [`sweep_points`]);
//! - `tables`: the tables shared by Markdown and HTML, and the terminal
//!   [`summary_table`];
//! - `markdown`, `html`, `csv`: one file format each ([`markdown`],
//!   [`html`] with its overlay [`thumbnail`]s, [`samples_csv`]);
//! - this module: [`write_report`], which writes them all.
//!
//! Files under `OUT/`: `report.json`, `report.md`, `report.html` (inline CSS
//! and SVG plots; each overlay as a small inline JPEG thumbnail linking to
//! its full-size PNG), `plots/*.svg`, `overlays/*.png` (when given) and
//! `samples.csv` (one row per sequence with its seed). Every file is written
//! atomically, and `report.json` last: its presence means the report is
//! complete.
//!
//! `report.json` holds per scenario and per sweep cell `name, sequences,
//! estimated, coverage, mae_mm, rmse_mm, bias_mm, median_abs_mm, p95_abs_mm,
//! max_abs_mm` (plus `sd_mm`, `loa_low_mm`, `loa_high_mm`), the same over
//! frames under `frame` (frame errors in mm at the frame's scale, and in px
//! under `frame.px`), and per scenario `timing`, `decomposition`, the
//! paper's MAE for the setup and `per_sequence` (each sequence's index,
//! seed, cell, true depth, estimate, error and reason: what the
//! regression gate compares). Undefined figures are `null`. Coverage stands
//! beside every error figure in every table.

mod csv;
mod figures;
mod html;
mod markdown;
mod schema;
mod score;
mod tables;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

pub use csv::samples_csv;
pub use figures::{Plot, error_groups, render_plots, sweep_points};
pub use html::{THUMBNAIL_JPEG_QUALITY, THUMBNAIL_WIDTH_PX, Thumbnail, html, thumbnail};
pub use markdown::markdown;
pub use schema::{
    CellReport, FrameMetrics, MmMetrics, OVERLAY_DIR, OverlayImage, PxMetrics, Report,
    ScenarioReport, ScenarioRun, SequenceReport, TOOL, Timing, TimingReport,
};
pub use score::{PAPER_MAE_MM, build_report, paper_figure, worst_sequences};
pub use tables::{WORST_SHOWN, summary_table};

use crate::EvalError;
use crate::atomic::write_atomic;

/// Paths of the written report.
#[derive(Debug, Clone, PartialEq)]
pub struct WrittenReport {
    /// The scored report (as in report.json).
    pub report: Report,
    /// Every file written, report.json last.
    pub files: Vec<PathBuf>,
}

/// Scores `runs` and writes the whole report under `out`.
pub fn write_report(
    out: &Path,
    runs: &[ScenarioRun],
    overlays: &[OverlayImage],
) -> Result<WrittenReport, EvalError> {
    let report = build_report(runs)?;
    let plots = render_plots(runs)?;
    let mut files = Vec::new();
    let mut put = |rel: PathBuf, bytes: &[u8]| -> Result<(), EvalError> {
        let path = out.join(rel);
        write_atomic(&path, bytes)?;
        files.push(path);
        Ok(())
    };
    for p in &plots {
        put(Path::new("plots").join(&p.file_name), p.svg.as_bytes())?;
    }
    for o in overlays {
        put(o.relative_path().into(), &o.png)?;
    }
    put("samples.csv".into(), samples_csv(runs).as_bytes())?;
    put(
        "report.md".into(),
        markdown(&report, runs, &plots, overlays).as_bytes(),
    )?;
    put(
        "report.html".into(),
        html(&report, runs, &plots, overlays)?.as_bytes(),
    )?;
    let json = serde_json::to_string_pretty(&report).map_err(|source| EvalError::Json {
        path: out.join("report.json"),
        source,
    })?;
    put("report.json".into(), json.as_bytes())?;
    Ok(WrittenReport { report, files })
}
