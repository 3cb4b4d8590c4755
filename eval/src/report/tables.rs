//! The report's tables, shared by `report.md` and `report.html`: sequences
//! (beside the paper's MAE), the paper's Eq. (3) on the same passes, frames,
//! where the millimetres are lost (the decomposition), timing, sweep cells
//! and the worst sequences; each a heading, an explanation and a [`Table`]
//! of formatted cells ("–" for an undefined figure). Coverage stands beside
//! every error figure. Also the terminal summary table.

use std::fmt::Write as _;

use super::schema::{MmMetrics, Report, ScenarioRun};
use super::score::worst_sequences;
use crate::SequenceOutcome;

/// Sequences shown in the "worst sequences" table.
pub const WORST_SHOWN: usize = 10;

/// Column heading of the gross-error count ([`crate::metrics::GROSS_ERROR_MM`]).
const GROSS_HEADER: &str = "|e| > 0.5 mm";

/// "0.071" or "–" for an undefined figure.
fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".to_owned(), |v| format!("{v:.digits$}"))
}

/// "95.0 %" or "–".
fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_owned(), |v| format!("{:.1} %", 100.0 * v))
}

/// Terminal summary: scenario, split and seed, sequences, coverage, gross
/// errors, MAE, P95, bias, beside the paper's MAE for the setup.
pub fn summary_table(report: &Report) -> String {
    let width = report
        .scenarios
        .iter()
        .map(|s| s.name.len())
        .max()
        .unwrap_or(8)
        .max(8);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{:<width$}  {:>5}  {:>20}  {:>9}  {:>8}  {:>12}  {:>8}  {:>8}  {:>9}  {:>12}  {:>16}",
        "scenario",
        "split",
        "seed",
        "sequences",
        "coverage",
        "|e| > 0.5 mm",
        "MAE mm",
        "P95 mm",
        "bias mm",
        "Eq. 3 MAE mm",
        "paper MAE mm"
    );
    for s in &report.scenarios {
        let paper = match (&s.paper_setup, s.paper_mae_mm) {
            (Some(setup), Some(m)) => format!("{m:.2} (setup {setup})"),
            _ => "–".to_owned(),
        };
        let _ = writeln!(
            t,
            "{:<width$}  {:>5}  {:>20}  {:>9}  {:>8}  {:>12}  {:>8}  {:>8}  {:>9}  {:>12}  {:>16}",
            s.name,
            s.split.map_or("–", |s| s.name()),
            s.seed.map_or_else(|| "–".to_owned(), |s| s.to_string()),
            s.sequences,
            pct(s.metrics.coverage),
            s.metrics.gross_errors,
            fmt(s.metrics.mae_mm, 3),
            fmt(s.metrics.p95_abs_mm, 3),
            fmt(s.metrics.bias_mm, 3),
            fmt(s.paper_formula.and_then(|m| m.mae_mm), 3),
            paper
        );
    }
    t
}

/// A table as header + rows of cells; rendered to Markdown or HTML.
pub(super) struct Table {
    /// Column headings.
    pub(super) header: Vec<String>,
    /// Rows of cells, each as long as `header`.
    pub(super) rows: Vec<Vec<String>>,
}

/// Header of a table of sequence figures: the row label, the count, then
/// every figure of [`MmMetrics`].
fn metric_header(first: &str, count: &str) -> Vec<String> {
    [
        first,
        count,
        "estimated",
        "coverage",
        GROSS_HEADER,
        "MAE mm",
        "RMSE mm",
        "bias mm",
        "median |e| mm",
        "P95 |e| mm",
        "max |e| mm",
        "LoA mm",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect()
}

/// A row under [`metric_header`].
fn metric_row(name: &str, count: usize, m: &MmMetrics) -> Vec<String> {
    vec![
        name.to_owned(),
        count.to_string(),
        m.estimated.to_string(),
        pct(m.coverage),
        m.gross_errors.to_string(),
        fmt(m.mae_mm, 3),
        fmt(m.rmse_mm, 3),
        fmt(m.bias_mm, 3),
        fmt(m.median_abs_mm, 3),
        fmt(m.p95_abs_mm, 3),
        fmt(m.max_abs_mm, 3),
        match (m.loa_low_mm, m.loa_high_mm) {
            (Some(a), Some(b)) => format!("{a:+.3} … {b:+.3}"),
            _ => "–".to_owned(),
        },
    ]
}

/// The report's sections as (heading, explanation, table).
pub(super) fn sections(report: &Report, runs: &[ScenarioRun]) -> Vec<(String, String, Table)> {
    let mut out = Vec::new();
    let mut split = Table {
        header: [
            "scenario",
            "split",
            "seed",
            "sequences",
            "estimated",
            "coverage",
            GROSS_HEADER,
        ]
        .iter()
        .map(|s| (*s).to_owned())
        .collect(),
        rows: vec![],
    };
    for s in &report.scenarios {
        split.rows.push(vec![
            s.name.clone(),
            s.split.map_or("–", |s| s.name()).to_owned(),
            s.seed.map_or_else(|| "–".to_owned(), |s| s.to_string()),
            s.sequences.to_string(),
            s.metrics.estimated.to_string(),
            pct(s.metrics.coverage),
            s.metrics.gross_errors.to_string(),
        ]);
    }
    out.push((
        "Split and gross errors".to_owned(),
        format!(
            "dev = the scenario's own seed (what tuning and defaults are chosen on); test = any other \
             seed (`--split test`: a fixed derivation of the scenario's seed; `--seed S`). Sequences \
             derive their seeds from (seed, index). Gross errors: estimates with |error| > {} mm, \
             a wrong depth rather than an imprecise one; the target is 0.",
            report.gross_error_mm
        ),
        split,
    ));
    let mut summary = Table {
        header: metric_header("scenario", "sequences"),
        rows: vec![],
    };
    summary.header.push("paper MAE mm".into());
    for s in &report.scenarios {
        let mut row = metric_row(&s.name, s.sequences, &s.metrics);
        row.push(match (&s.paper_setup, s.paper_mae_mm) {
            (Some(setup), Some(m)) => format!("{m:.2} (setup {setup})"),
            _ => "–".into(),
        });
        summary.rows.push(row);
    }
    out.push((
        "Sequences".to_owned(),
        "Error = estimate − true depth per sequence; coverage = sequences with an estimate / all. \
         LoA = bias ± 1.96 sd (Bland–Altman). The paper's MAE is for its setup with real tires."
            .to_owned(),
        summary,
    ));
    let mut eq3 = Table {
        header: metric_header("scenario", "sequences"),
        rows: vec![],
    };
    for s in &report.scenarios {
        if let Some(m) = &s.paper_formula {
            eq3.rows.push(metric_row(&s.name, s.sequences, m));
        }
    }
    out.push((
        "The paper's Eq. (3) on the same passes".to_owned(),
        "d = 1.6 mm · dp / (dp − dp_min) on the TWI passes the configured method accepted \
         (the same frames and pixels): with method = \"paper\" this equals the table above; \
         with method = \"exact\" it shows what the grazing-ray geometry gains."
            .to_owned(),
        eq3,
    ));
    let mut frames = Table {
        header: metric_header("scenario", "frames"),
        rows: vec![],
    };
    frames.header.extend([
        "MAE px".to_owned(),
        "bias px".to_owned(),
        "P95 |e| px".to_owned(),
        "occluded".to_owned(),
        "MAE px vs perceived".to_owned(),
    ]);
    for s in &report.scenarios {
        let mut row = metric_row(&s.name, s.frame.frames, &s.frame.mm);
        row.extend([
            fmt(s.frame.px.mae_px, 2),
            fmt(s.frame.px.bias_px, 2),
            fmt(s.frame.px.p95_abs_px, 2),
            s.frame.occluded.to_string(),
            fmt(s.frame.mae_vs_perceived_px, 2),
        ]);
        frames.rows.push(row);
    }
    out.push((
        "Frames".to_owned(),
        "Per frame: dp_px measured − analytic, in px and in mm at the frame's scale; \
         coverage = valid measured frames / all frames; occluded = frames whose visible \
         floor is not the rubber's (mud, snow, a stone), and the MAE against that \
         perceived outline."
            .to_owned(),
        frames,
    ));
    let mut dec = Table {
        header: [
            "scenario",
            "decomposed",
            "coverage",
            "total mm",
            "edge localisation mm",
            "TWI tolerance mm",
            "perspective + timing mm",
            "remainder mm",
            "dp error px",
            "h_twi error px",
        ]
        .iter()
        .map(|s| (*s).to_owned())
        .collect(),
        rows: vec![],
    };
    for s in &report.scenarios {
        let d = &s.decomposition;
        let cell = |p: &crate::decompose::PartSummary, digits: usize| {
            format!("{} (abs {})", fmt(p.mean, digits), fmt(p.mean_abs, digits))
        };
        let coverage = (s.sequences > 0).then(|| d.sequences as f64 / s.sequences as f64);
        dec.rows.push(vec![
            s.name.clone(),
            d.sequences.to_string(),
            pct(coverage),
            cell(&d.total_mm, 3),
            cell(&d.edge_localisation_mm, 3),
            cell(&d.twi_tolerance_mm, 3),
            cell(&d.perspective_timing_mm, 3),
            cell(&d.remainder_mm, 3),
            cell(&d.dp_px_error, 2),
            cell(&d.h_twi_px_error, 2),
        ]);
    }
    out.push((
        "Where the millimetres are lost".to_owned(),
        "Mean signed part (mean absolute part as \"abs\") over the decomposed sequences; the four parts add up \
         to the total. Edge localisation: estimated against analytic dp/h_twi pixels. TWI tolerance: 1.6 mm \
         assumed against each TWI's true height. Perspective + timing: the formula on the analytic pixels of the \
         chosen frames against the true depth. Remainder: the estimator beyond the formula on the reported passes."
            .to_owned(),
        dec,
    ));
    let mut timing = Table {
        header: [
            "scenario",
            "render s",
            "frames rendered",
            "render fps",
            "measure s",
            "frames measured",
            "measure fps",
        ]
        .iter()
        .map(|s| (*s).to_owned())
        .collect(),
        rows: vec![],
    };
    for s in &report.scenarios {
        let t = &s.timing;
        timing.rows.push(vec![
            s.name.clone(),
            format!("{:.1}", t.render_s),
            t.frames_rendered.to_string(),
            fmt(t.render_fps, 1),
            format!("{:.1}", t.measure_s),
            t.frames_measured.to_string(),
            fmt(t.measure_fps, 1),
        ]);
    }
    out.push(("Timing".to_owned(), String::new(), timing));
    for s in report.scenarios.iter().filter(|s| !s.cells.is_empty()) {
        let mut cells = Table {
            header: metric_header("cell", "sequences"),
            rows: vec![],
        };
        for c in &s.cells {
            cells
                .rows
                .push(metric_row(&c.name, c.sequences, &c.metrics));
        }
        out.push((
            format!("Sweep cells of {}", s.name),
            format!("Sweep variables: {}", s.sweep_keys.join(", ")),
            cells,
        ));
    }
    let mut worst = Table {
        header: [
            "scenario",
            "sequence",
            "seed",
            "cell",
            "true mm",
            "estimate mm",
            "error mm",
        ]
        .iter()
        .map(|s| (*s).to_owned())
        .collect(),
        rows: vec![],
    };
    let all: Vec<SequenceOutcome> = runs
        .iter()
        .flat_map(|r| r.outcomes.iter().cloned())
        .collect();
    for o in worst_sequences(&all, WORST_SHOWN) {
        worst.rows.push(vec![
            o.scenario.clone(),
            o.sequence.to_string(),
            o.seed.to_string(),
            o.cell.clone().unwrap_or_default(),
            format!("{:.3}", o.true_depth_mm),
            fmt(o.estimate_mm, 3),
            fmt(o.error_mm(), 3),
        ]);
    }
    out.push((
        "Worst sequences".to_owned(),
        "Largest |error| first; re-render one alone with its scenario and seed (samples.csv has all).".to_owned(),
        worst,
    ));
    out
}
