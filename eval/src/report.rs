//! The report of `tireeye eval` (DESIGN.md, "Report written by tireeye eval").
//!
//! Files under `OUT/`: `report.json`, `report.md`, `report.html`
//! (self-contained: SVG inline, overlays as `data:` PNGs), `plots/*.svg`,
//! `overlays/*.png` (when given) and `samples.csv` (one row per sequence
//! with its seed). Every file is written atomically, and `report.json` last:
//! its presence means the report is complete.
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

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::atomic::write_atomic;
use crate::decompose::{DecompositionSummary, decompose, summarise};
use crate::metrics::{ErrorStats, frame_stats, sequence_stats};
use crate::plots::{self, BlandAltmanSeries, ErrorGroup, SweepPoint};
use crate::{EvalError, SequenceOutcome};

/// `tool` field of report.json.
pub const TOOL: &str = "tireeye eval";

/// The paper's MAE per setup (PHM Society 2022, Table 2), mm.
pub const PAPER_MAE_MM: [(&str, f64); 3] = [("I", 0.07), ("II", 0.21), ("III", 0.57)];

/// Sequences shown in the "worst sequences" table.
pub const WORST_SHOWN: usize = 10;

/// Timing of one scenario's run, as measured by the caller.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// Wall time of rendering, s (0 when a dataset was reused).
    pub render_s: f64,
    /// Wall time of measuring, s.
    pub measure_s: f64,
    /// Frames rendered.
    pub frames_rendered: usize,
    /// Frames measured.
    pub frames_measured: usize,
}

/// One scenario's outcomes as handed to the report.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioRun {
    /// Scenario name (file stem).
    pub name: String,
    /// Sweep variables (keys of `params`) in the scenario's `[sweep]` order;
    /// empty outside sweeps.
    pub sweep_keys: Vec<String>,
    /// Every sequence of the scenario.
    pub outcomes: Vec<SequenceOutcome>,
    /// Timing of the run.
    pub timing: Timing,
}

/// An overlay image for the report (PNG bytes from [`crate::overlay`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayImage {
    /// File name under `OUT/overlays/` (e.g. `setup-i-0003.png`).
    pub file_name: String,
    /// Caption (scenario, sequence, seed, error).
    pub caption: String,
    /// PNG bytes.
    pub png: Vec<u8>,
}

/// Error figures in mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MmMetrics {
    /// Items with an estimate.
    pub estimated: usize,
    /// estimated / items.
    pub coverage: Option<f64>,
    /// Mean |e|.
    pub mae_mm: Option<f64>,
    /// √ mean e².
    pub rmse_mm: Option<f64>,
    /// Mean e (estimate − truth).
    pub bias_mm: Option<f64>,
    /// Sample sd of e.
    pub sd_mm: Option<f64>,
    /// Median |e|.
    pub median_abs_mm: Option<f64>,
    /// P95 |e|.
    pub p95_abs_mm: Option<f64>,
    /// Max |e|.
    pub max_abs_mm: Option<f64>,
    /// bias − 1.96 sd.
    pub loa_low_mm: Option<f64>,
    /// bias + 1.96 sd.
    pub loa_high_mm: Option<f64>,
}

impl From<ErrorStats> for MmMetrics {
    fn from(s: ErrorStats) -> Self {
        Self {
            estimated: s.estimated,
            coverage: s.coverage,
            mae_mm: s.mae,
            rmse_mm: s.rmse,
            bias_mm: s.bias,
            sd_mm: s.sd,
            median_abs_mm: s.median_abs,
            p95_abs_mm: s.p95_abs,
            max_abs_mm: s.max_abs,
            loa_low_mm: s.loa_low,
            loa_high_mm: s.loa_high,
        }
    }
}

/// Error figures in px (frame `dp_px` errors).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PxMetrics {
    /// Frames with a valid `dp_px`.
    pub estimated: usize,
    /// estimated / frames.
    pub coverage: Option<f64>,
    /// Mean |e|.
    pub mae_px: Option<f64>,
    /// √ mean e².
    pub rmse_px: Option<f64>,
    /// Mean e.
    pub bias_px: Option<f64>,
    /// Median |e|.
    pub median_abs_px: Option<f64>,
    /// P95 |e|.
    pub p95_abs_px: Option<f64>,
    /// Max |e|.
    pub max_abs_px: Option<f64>,
}

impl From<ErrorStats> for PxMetrics {
    fn from(s: ErrorStats) -> Self {
        Self {
            estimated: s.estimated,
            coverage: s.coverage,
            mae_px: s.mae,
            rmse_px: s.rmse,
            bias_px: s.bias,
            median_abs_px: s.median_abs,
            p95_abs_px: s.p95_abs,
            max_abs_px: s.max_abs,
        }
    }
}

/// Frame-level figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameMetrics {
    /// Frames in the set.
    pub frames: usize,
    /// Figures in mm (the frame's `dp` error at its scale).
    #[serde(flatten)]
    pub mm: MmMetrics,
    /// Figures in px.
    pub px: PxMetrics,
    /// Frames whose visible floor is not the rubber's (mud, snow, a stone).
    #[serde(default)]
    pub occluded: usize,
    /// Mean |dp error| in px against the perceived outline (what a perfect
    /// edge detector sees) over the estimated frames.
    #[serde(default)]
    pub mae_vs_perceived_px: Option<f64>,
}

/// Timing figures of report.json.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimingReport {
    /// Rendering wall time, s.
    pub render_s: f64,
    /// Measuring wall time, s.
    pub measure_s: f64,
    /// Frames rendered.
    pub frames_rendered: usize,
    /// Frames measured.
    pub frames_measured: usize,
    /// Rendered frames per second; `null` without rendering.
    pub render_fps: Option<f64>,
    /// Measured frames per second; `null` without measuring.
    pub measure_fps: Option<f64>,
}

impl From<Timing> for TimingReport {
    fn from(t: Timing) -> Self {
        let fps = |frames: usize, s: f64| {
            (frames > 0 && s > 0.0 && s.is_finite()).then(|| frames as f64 / s)
        };
        Self {
            render_s: t.render_s,
            measure_s: t.measure_s,
            frames_rendered: t.frames_rendered,
            frames_measured: t.frames_measured,
            render_fps: fps(t.frames_rendered, t.render_s),
            measure_fps: fps(t.frames_measured, t.measure_s),
        }
    }
}

/// One sweep cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellReport {
    /// Cell label.
    pub name: String,
    /// Values of the sweep variables in this cell.
    pub params: BTreeMap<String, f64>,
    /// Sequences in the cell.
    pub sequences: usize,
    /// Sequence-level figures.
    #[serde(flatten)]
    pub metrics: MmMetrics,
    /// Frame-level figures.
    pub frame: FrameMetrics,
}

/// One scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioReport {
    /// Scenario name.
    pub name: String,
    /// Sequences.
    pub sequences: usize,
    /// Sequence-level figures.
    #[serde(flatten)]
    pub metrics: MmMetrics,
    /// Frame-level figures.
    pub frame: FrameMetrics,
    /// Timing.
    pub timing: TimingReport,
    /// The paper's Eq. (3) on the same accepted TWI passes as `metrics`
    /// (the same frames; equal to `metrics` with `method = "paper"`), so
    /// every report shows the paper's method beside the configured one.
    #[serde(default)]
    pub paper_formula: Option<MmMetrics>,
    /// Error decomposition ([`crate::decompose`]).
    pub decomposition: DecompositionSummary,
    /// The paper's setup matched by name (`I`, `II`, `III`).
    pub paper_setup: Option<String>,
    /// The paper's MAE for that setup, mm.
    pub paper_mae_mm: Option<f64>,
    /// Sweep variables.
    pub sweep_keys: Vec<String>,
    /// Sweep cells in first-appearance order; empty outside sweeps.
    pub cells: Vec<CellReport>,
    /// Every sequence's estimate, in sequence order: what the regression
    /// gate compares sequence by sequence ([`crate::gate`]). Absent from
    /// reports of earlier versions (read as empty).
    #[serde(default)]
    pub per_sequence: Vec<SequenceReport>,
}

/// One sequence's row of `per_sequence` (the estimate columns of
/// `samples.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceReport {
    /// Sequence index within the scenario (`sequences/NNNN`).
    pub sequence: u32,
    /// Its seed.
    pub seed: u64,
    /// Sweep cell label; `null` outside sweeps.
    pub cell: Option<String>,
    /// True depth, mm.
    pub true_depth_mm: f64,
    /// The estimate, mm; `null` when there is none.
    pub estimate_mm: Option<f64>,
    /// estimate − truth, mm.
    pub error_mm: Option<f64>,
    /// Why there is no estimate (or a note beside one).
    pub reason: Option<String>,
}

impl From<&SequenceOutcome> for SequenceReport {
    fn from(o: &SequenceOutcome) -> Self {
        Self {
            sequence: o.sequence,
            seed: o.seed,
            cell: o.cell.clone(),
            true_depth_mm: o.true_depth_mm,
            estimate_mm: o.estimate_mm,
            error_mm: o.error_mm(),
            reason: o.reason.clone(),
        }
    }
}

/// The whole report.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Always [`TOOL`].
    pub tool: String,
    /// Version of the crate that wrote it.
    pub version: String,
    /// Per-scenario figures, in run order.
    pub scenarios: Vec<ScenarioReport>,
}

/// The paper's setup (`I`, `II`, `III`) a scenario name refers to, and its
/// MAE: the name holds `setup-` followed by exactly that numeral (so
/// `setup-ii` is II, not I, and `setup-iv` is none).
pub fn paper_figure(name: &str) -> Option<(&'static str, f64)> {
    let lower = name.to_ascii_lowercase();
    let mut rest = lower.as_str();
    while let Some(at) = rest.find("setup-") {
        rest = &rest[at + "setup-".len()..];
        let numeral: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect();
        if let Some(&(setup, mae)) = PAPER_MAE_MM
            .iter()
            .find(|(s, _)| s.eq_ignore_ascii_case(&numeral))
        {
            return Some((setup, mae));
        }
    }
    None
}

fn frame_metrics<'a>(
    outcomes: impl IntoIterator<Item = &'a SequenceOutcome> + Clone,
) -> FrameMetrics {
    let frames = outcomes.clone().into_iter().map(|o| o.frames.len()).sum();
    let (mut occluded, mut seen) = (0, Vec::new());
    for o in outcomes.clone() {
        let (n, e) = o.perceived_errors();
        occluded += n;
        seen.extend(e);
    }
    let (mm, px) = frame_stats(outcomes);
    FrameMetrics {
        frames,
        mm: mm.into(),
        px: px.into(),
        occluded,
        mae_vs_perceived_px: (!seen.is_empty())
            .then(|| seen.iter().map(|e| e.abs()).sum::<f64>() / seen.len() as f64),
    }
}

/// Groups outcomes by sweep cell in first-appearance order.
fn cells_of(run: &ScenarioRun) -> Vec<(String, Vec<&SequenceOutcome>)> {
    let mut cells: Vec<(String, Vec<&SequenceOutcome>)> = Vec::new();
    for o in &run.outcomes {
        let Some(cell) = &o.cell else { continue };
        match cells.iter_mut().find(|(name, _)| name == cell) {
            Some((_, v)) => v.push(o),
            None => cells.push((cell.clone(), vec![o])),
        }
    }
    cells
}

/// The sequence figures of the paper's Eq. (3) on the same passes
/// ([`SequenceOutcome::paper_estimate_mm`]).
fn paper_formula_stats(outcomes: &[SequenceOutcome]) -> crate::metrics::ErrorStats {
    let paper: Vec<SequenceOutcome> = outcomes
        .iter()
        .map(|o| SequenceOutcome {
            estimate_mm: o.paper_estimate_mm,
            passes: Vec::new(),
            frames: Vec::new(),
            ..o.clone()
        })
        .collect();
    sequence_stats(&paper)
}

/// Scores one scenario (outcomes must be valid).
fn scenario_report(run: &ScenarioRun) -> ScenarioReport {
    let cells = cells_of(run)
        .into_iter()
        .map(|(name, outcomes)| CellReport {
            params: run
                .sweep_keys
                .iter()
                .filter_map(|k| {
                    outcomes
                        .first()
                        .and_then(|o| o.params.get(k))
                        .map(|v| (k.clone(), *v))
                })
                .collect(),
            sequences: outcomes.len(),
            metrics: sequence_stats(outcomes.iter().copied()).into(),
            frame: frame_metrics(outcomes.iter().copied()),
            name,
        })
        .collect();
    let paper = paper_figure(&run.name);
    ScenarioReport {
        name: run.name.clone(),
        sequences: run.outcomes.len(),
        metrics: sequence_stats(&run.outcomes).into(),
        frame: frame_metrics(&run.outcomes),
        timing: run.timing.into(),
        paper_formula: Some(paper_formula_stats(&run.outcomes).into()),
        decomposition: summarise(&run.outcomes),
        paper_setup: paper.map(|(s, _)| s.to_owned()),
        paper_mae_mm: paper.map(|(_, m)| m),
        sweep_keys: run.sweep_keys.clone(),
        cells,
        per_sequence: run.outcomes.iter().map(SequenceReport::from).collect(),
    }
}

/// Validates every outcome and scores every scenario.
pub fn build_report(runs: &[ScenarioRun]) -> Result<Report, EvalError> {
    let mut seen = BTreeSet::new();
    for run in runs {
        if !seen.insert(run.name.as_str()) {
            return Err(EvalError::Duplicate {
                what: "scenario",
                name: run.name.clone(),
            });
        }
        for o in &run.outcomes {
            o.validate()?;
        }
    }
    Ok(Report {
        tool: TOOL.to_owned(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
        scenarios: runs.iter().map(scenario_report).collect(),
    })
}

/// The `k` estimated sequences with the largest |error|, largest first.
pub fn worst_sequences(outcomes: &[SequenceOutcome], k: usize) -> Vec<&SequenceOutcome> {
    let mut v: Vec<&SequenceOutcome> = outcomes.iter().filter(|o| o.error_mm().is_some()).collect();
    v.sort_by(|a, b| {
        let e = |o: &SequenceOutcome| o.error_mm().map_or(0.0, f64::abs);
        e(b).total_cmp(&e(a)).then(a.sequence.cmp(&b.sequence))
    });
    v.truncate(k);
    v
}

/// Per-value figures of one sweep variable (all sequences having `key`).
pub fn sweep_points(run: &ScenarioRun, key: &str) -> Vec<SweepPoint> {
    let mut groups: Vec<(f64, Vec<&SequenceOutcome>)> = Vec::new();
    for o in &run.outcomes {
        let Some(x) = o.params.get(key).copied() else {
            continue;
        };
        match groups.iter_mut().find(|(v, _)| *v == x) {
            Some((_, g)) => g.push(o),
            None => groups.push((x, vec![o])),
        }
    }
    groups.sort_by(|a, b| a.0.total_cmp(&b.0));
    groups
        .into_iter()
        .map(|(x, g)| {
            let s = sequence_stats(g.iter().copied());
            SweepPoint {
                x,
                sequences: s.n,
                estimated: s.estimated,
                mean_abs_mm: s.mae,
                median_abs_mm: s.median_abs,
                bias_mm: s.bias,
            }
        })
        .collect()
}

/// A plot of the report: file name under `plots/`, title, SVG text.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// File name under `plots/`.
    pub file_name: String,
    /// Title shown above it in the report.
    pub title: String,
    /// SVG document.
    pub svg: String,
}

/// File-name-safe form of a label.
fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Draws every plot of the report.
pub fn render_plots(runs: &[ScenarioRun]) -> Result<Vec<Plot>, EvalError> {
    let mut out = Vec::new();
    let groups: Vec<ErrorGroup> = runs
        .iter()
        .map(|r| ErrorGroup {
            name: r.name.clone(),
            errors_mm: r
                .outcomes
                .iter()
                .filter_map(SequenceOutcome::error_mm)
                .collect(),
            sequences: r.outcomes.len(),
        })
        .collect();
    out.push(Plot {
        file_name: "error-distribution.svg".into(),
        title: "Error distribution per scenario (the paper's Figure 5)".into(),
        svg: plots::svg(plots::PLOT_SIZE, |root| {
            plots::draw_error_distribution(root, "error per sequence", &groups)
        })?,
    });
    let series: Vec<BlandAltmanSeries> = runs
        .iter()
        .map(|r| BlandAltmanSeries {
            name: r.name.clone(),
            pairs_mm: r
                .outcomes
                .iter()
                .filter_map(|o| o.estimate_mm.map(|e| (o.true_depth_mm, e)))
                .collect(),
        })
        .collect();
    out.push(Plot {
        file_name: "bland-altman.svg".into(),
        title: "Bland–Altman plot".into(),
        svg: plots::svg(plots::PLOT_SIZE, |root| {
            plots::draw_bland_altman(root, &series)
        })?,
    });
    for run in runs {
        for key in &run.sweep_keys {
            let points = sweep_points(run, key);
            out.push(Plot {
                file_name: format!("sweep-{}-{}.svg", slug(&run.name), slug(key)),
                title: format!("{}: error against {key}", run.name),
                svg: plots::svg(plots::PLOT_SIZE, |root| {
                    plots::draw_sweep(root, key, &points)
                })?,
            });
        }
    }
    Ok(out)
}

/// "0.071" or "–" for an undefined figure.
fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".to_owned(), |v| format!("{v:.digits$}"))
}

/// "95.0 %" or "–".
fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_owned(), |v| format!("{:.1} %", 100.0 * v))
}

/// Terminal summary: scenario, sequences, coverage, MAE, P95, bias, beside
/// the paper's MAE for the setup.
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
        "{:<width$}  {:>9}  {:>8}  {:>8}  {:>8}  {:>9}  {:>12}  {:>16}",
        "scenario",
        "sequences",
        "coverage",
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
            "{:<width$}  {:>9}  {:>8}  {:>8}  {:>8}  {:>9}  {:>12}  {:>16}",
            s.name,
            s.sequences,
            pct(s.metrics.coverage),
            fmt(s.metrics.mae_mm, 3),
            fmt(s.metrics.p95_abs_mm, 3),
            fmt(s.metrics.bias_mm, 3),
            fmt(s.paper_formula.and_then(|m| m.mae_mm), 3),
            paper
        );
    }
    t
}

/// CSV field, quoted when it holds a separator, quote or line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

fn opt_num(v: Option<f64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// `samples.csv`: one row per sequence with its seed, estimate, error,
/// decomposition and parameters (`param:KEY` columns, union over all runs).
pub fn samples_csv(runs: &[ScenarioRun]) -> String {
    let keys: BTreeSet<&str> = runs
        .iter()
        .flat_map(|r| {
            r.outcomes
                .iter()
                .flat_map(|o| o.params.keys().map(String::as_str))
        })
        .collect();
    let mut header: Vec<String> = [
        "scenario",
        "cell",
        "sequence",
        "seed",
        "true_depth_mm",
        "estimate_mm",
        "error_mm",
        "abs_error_mm",
        "reason",
        "twi_heights_true_mm",
        "frames",
        "frames_estimated",
        "edge_localisation_mm",
        "twi_tolerance_mm",
        "perspective_timing_mm",
        "remainder_mm",
        "estimate_true_twi_mm",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    header.extend(keys.iter().map(|k| format!("param:{k}")));
    let mut out = header
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for o in runs.iter().flat_map(|r| &r.outcomes) {
        let d = decompose(o);
        let mut row = vec![
            o.scenario.clone(),
            o.cell.clone().unwrap_or_default(),
            o.sequence.to_string(),
            o.seed.to_string(),
            o.true_depth_mm.to_string(),
            opt_num(o.estimate_mm),
            opt_num(o.error_mm()),
            opt_num(o.error_mm().map(f64::abs)),
            o.reason.clone().unwrap_or_default(),
            o.twi_heights_true_mm
                .iter()
                .map(f64::to_string)
                .collect::<Vec<_>>()
                .join(";"),
            o.frames.len().to_string(),
            o.frames
                .iter()
                .filter(|f| SequenceOutcome::frame_is_estimated(f))
                .count()
                .to_string(),
            opt_num(d.map(|d| d.edge_localisation_mm)),
            opt_num(d.map(|d| d.twi_tolerance_mm)),
            opt_num(d.map(|d| d.perspective_timing_mm)),
            opt_num(d.map(|d| d.remainder_mm)),
            opt_num(d.map(|d| d.estimate_true_twi_mm)),
        ];
        row.extend(keys.iter().map(|k| opt_num(o.params.get(*k).copied())));
        out.push_str(
            &row.iter()
                .map(|f| csv_field(f))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
    }
    out
}

/// A table as header + rows of cells; rendered to Markdown or HTML.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn markdown(&self) -> String {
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

    fn html(&self) -> String {
        let mut s = String::from("<table>\n<tr>");
        for h in &self.header {
            s.push_str(&format!("<th>{}</th>", html_escape(h)));
        }
        s.push_str("</tr>\n");
        for r in &self.rows {
            s.push_str("<tr>");
            for c in r {
                s.push_str(&format!("<td>{}</td>", html_escape(c)));
            }
            s.push_str("</tr>\n");
        }
        s.push_str("</table>\n");
        s
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn metric_header(first: &str, count: &str) -> Vec<String> {
    [
        first,
        count,
        "estimated",
        "coverage",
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

fn metric_row(name: &str, count: usize, m: &MmMetrics) -> Vec<String> {
    vec![
        name.to_owned(),
        count.to_string(),
        m.estimated.to_string(),
        pct(m.coverage),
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
fn sections(report: &Report, runs: &[ScenarioRun]) -> Vec<(String, String, Table)> {
    let mut out = Vec::new();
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
                "![{}](overlays/{})\n\n{}\n\n",
                o.caption, o.file_name, o.caption
            );
        }
    }
    md
}

/// Standard base64 (RFC 4648) for `data:` URIs, so the HTML needs no files.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Strips an XML declaration so the SVG can sit inline in HTML.
fn inline_svg(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(at) => &svg[at..],
        None => svg,
    }
}

/// `report.html`: self-contained (inline CSS and SVG, overlays as data URIs).
pub fn html(
    report: &Report,
    runs: &[ScenarioRun],
    plots: &[Plot],
    overlays: &[OverlayImage],
) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>tireeye eval report</title>\n\
         <style>\nbody{font-family:sans-serif;margin:2em;max-width:1400px}\n\
         table{border-collapse:collapse;margin:0.5em 0 1.5em}\n\
         th,td{border:1px solid #bbb;padding:3px 8px;text-align:right}\n\
         th{background:#eee}td:first-child,th:first-child{text-align:left}\n\
         .plots{display:flex;flex-wrap:wrap;gap:1em}\nfigure{margin:0}\nimg{max-width:100%}\n</style>\n</head>\n<body>\n",
    );
    let _ = writeln!(
        h,
        "<h1>tireeye eval report</h1>\n<p>{} {}</p>",
        html_escape(&report.tool),
        html_escape(&report.version)
    );
    for (heading, text, table) in sections(report, runs) {
        let _ = writeln!(h, "<h2>{}</h2>", html_escape(&heading));
        if !text.is_empty() {
            let _ = writeln!(h, "<p>{}</p>", html_escape(&text));
        }
        h.push_str(&table.html());
    }
    h.push_str("<h2>Plots</h2>\n<div class=\"plots\">\n");
    for p in plots {
        let _ = writeln!(
            h,
            "<figure>\n{}\n<figcaption>{}</figcaption>\n</figure>",
            inline_svg(&p.svg),
            html_escape(&p.title)
        );
    }
    h.push_str("</div>\n");
    if !overlays.is_empty() {
        h.push_str("<h2>Worst frames</h2>\n");
        for o in overlays {
            let _ = writeln!(
                h,
                "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
                html_escape(&o.caption),
                base64(&o.png),
                html_escape(&o.caption)
            );
        }
    }
    h.push_str("</body>\n</html>\n");
    h
}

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
        put(Path::new("overlays").join(slug_file(&o.file_name)), &o.png)?;
    }
    put("samples.csv".into(), samples_csv(runs).as_bytes())?;
    put(
        "report.md".into(),
        markdown(&report, runs, &plots, overlays).as_bytes(),
    )?;
    put(
        "report.html".into(),
        html(&report, runs, &plots, overlays).as_bytes(),
    )?;
    let json = serde_json::to_string_pretty(&report).map_err(|source| EvalError::Json {
        path: out.join("report.json"),
        source,
    })?;
    put("report.json".into(), json.as_bytes())?;
    Ok(WrittenReport { report, files })
}

/// File name kept inside its folder (no separators or `..`).
fn slug_file(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    s.trim_start_matches('.').to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outcome::fixtures::sequence;

    fn runs() -> Vec<ScenarioRun> {
        let setup = |name: &str, truth: f64, errs: &[Option<f64>]| ScenarioRun {
            name: name.to_owned(),
            sweep_keys: vec![],
            outcomes: errs
                .iter()
                .enumerate()
                .map(|(i, e)| sequence(name, i as u32, truth, e.map(|e| truth + e)))
                .collect(),
            timing: Timing {
                render_s: 2.0,
                measure_s: 0.5,
                frames_rendered: 40,
                frames_measured: 40,
            },
        };
        let mut sweep = ScenarioRun {
            name: "sweep-depth".into(),
            sweep_keys: vec!["depth_mm".into()],
            outcomes: vec![],
            timing: Timing::default(),
        };
        for (i, (d, e)) in [
            (1.6, Some(0.1)),
            (1.6, None),
            (4.0, Some(-0.2)),
            (4.0, Some(0.3)),
            (8.0, Some(0.5)),
        ]
        .into_iter()
        .enumerate()
        {
            let mut o = sequence("sweep-depth", i as u32, d, e.map(|e| d + e));
            o.cell = Some(format!("depth_mm={d}"));
            o.reason = Some("note, with \"quotes\"".into());
            sweep.outcomes.push(o);
        }
        vec![
            setup("setup-i", 6.0, &[Some(0.05), Some(-0.1), Some(0.02), None]),
            setup("setup-iii", 5.0, &[Some(0.6), Some(-0.4)]),
            sweep,
        ]
    }

    #[test]
    fn paper_figures_match_by_numeral() {
        assert_eq!(paper_figure("setup-i"), Some(("I", 0.07)));
        assert_eq!(paper_figure("ci-setup-ii-small"), Some(("II", 0.21)));
        assert_eq!(paper_figure("Setup-III"), Some(("III", 0.57)));
        assert_eq!(paper_figure("setup-iv"), None);
        assert_eq!(paper_figure("sweep-depth"), None);
    }

    #[test]
    fn report_figures_and_cells() {
        let r = build_report(&runs()).unwrap();
        let s1 = &r.scenarios[0];
        assert_eq!((s1.sequences, s1.metrics.estimated), (4, 3));
        assert!((s1.metrics.coverage.unwrap() - 0.75).abs() < 1e-12);
        assert!((s1.metrics.mae_mm.unwrap() - 0.17 / 3.0).abs() < 1e-12);
        assert_eq!(s1.paper_mae_mm, Some(0.07));
        assert!((s1.timing.render_fps.unwrap() - 20.0).abs() < 1e-12);
        let sweep = &r.scenarios[2];
        let names: Vec<_> = sweep.cells.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["depth_mm=1.6", "depth_mm=4", "depth_mm=8"]);
        assert_eq!(sweep.cells[0].params["depth_mm"], 1.6);
        assert!((sweep.cells[0].metrics.coverage.unwrap() - 0.5).abs() < 1e-12);
        assert!((sweep.cells[1].metrics.bias_mm.unwrap() - 0.05).abs() < 1e-12);
        // decomposition: fixtures follow the formula exactly → all perspective
        let d = &s1.decomposition;
        assert_eq!(d.sequences, 3);
        assert!(d.edge_localisation_mm.mean_abs.unwrap() > 0.0);
        assert!(d.remainder_mm.mean_abs.unwrap() < 1e-9);
    }

    #[test]
    fn duplicate_and_invalid_inputs_are_errors() {
        let mut r = runs();
        r.push(r[0].clone());
        assert!(matches!(build_report(&r), Err(EvalError::Duplicate { .. })));
        let mut r = runs();
        r[1].outcomes[0].true_depth_mm = f64::NAN;
        assert!(
            build_report(&r)
                .unwrap_err()
                .to_string()
                .contains("setup-iii")
        );
    }

    #[test]
    fn json_has_design_fields_and_round_trips() {
        let r = build_report(&runs()).unwrap();
        let v: serde_json::Value = serde_json::to_value(&r).unwrap();
        let s = &v["scenarios"][0];
        for key in [
            "name",
            "sequences",
            "estimated",
            "coverage",
            "mae_mm",
            "rmse_mm",
            "bias_mm",
            "median_abs_mm",
            "p95_abs_mm",
            "max_abs_mm",
            "frame",
            "timing",
        ] {
            assert!(s.get(key).is_some(), "missing {key}");
        }
        for key in ["frames", "coverage", "mae_mm", "p95_abs_mm", "px"] {
            assert!(s["frame"].get(key).is_some(), "missing frame.{key}");
        }
        for key in ["render_s", "measure_s", "render_fps", "measure_fps"] {
            assert!(s["timing"].get(key).is_some(), "missing timing.{key}");
        }
        assert!(v["scenarios"][2]["cells"][0].get("mae_mm").is_some());
        let back: Report = serde_json::from_value(v).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn empty_scenario_is_null_not_nan() {
        let run = ScenarioRun {
            name: "setup-ii".into(),
            sweep_keys: vec![],
            outcomes: vec![sequence("setup-ii", 0, 3.2, None)],
            timing: Timing::default(),
        };
        let r = build_report(std::slice::from_ref(&run)).unwrap();
        let json = serde_json::to_string(&r).unwrap();
        assert!(!json.contains("NaN") && !json.contains("inf"));
        assert!(json.contains("\"mae_mm\":null") && json.contains("\"coverage\":0.0"));
        assert!(json.contains("\"render_fps\":null"));
        assert!(summary_table(&r).contains("0.0 %"));
    }

    #[test]
    fn summary_table_shows_paper_figures() {
        let t = summary_table(&build_report(&runs()).unwrap());
        let line = t.lines().find(|l| l.starts_with("setup-iii")).unwrap();
        assert!(
            line.contains("100.0 %") && line.contains("0.500") && line.contains("0.57 (setup III)"),
            "{t}"
        );
        assert!(
            t.lines()
                .find(|l| l.starts_with("setup-i "))
                .unwrap()
                .contains("75.0 %")
        );
        assert!(
            t.lines()
                .find(|l| l.starts_with("sweep-depth"))
                .unwrap()
                .trim_end()
                .ends_with('–')
        );
    }

    #[test]
    fn csv_has_one_row_per_sequence_with_seed() {
        let csv = samples_csv(&runs());
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 1 + 4 + 2 + 5);
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(header[3], "seed");
        assert!(header.contains(&"param:depth_mm"));
        assert!(lines[1].starts_with("setup-i,,0,1000,6,"));
        assert!(
            csv.contains("\"note, with \"\"quotes\"\"\""),
            "quoted reason"
        );
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, out) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), out);
        }
    }

    #[test]
    fn sweep_points_group_by_value() {
        let r = runs();
        let pts = sweep_points(&r[2], "depth_mm");
        assert_eq!(pts.iter().map(|p| p.x).collect::<Vec<_>>(), [1.6, 4.0, 8.0]);
        assert_eq!((pts[0].sequences, pts[0].estimated), (2, 1));
        assert!((pts[1].mean_abs_mm.unwrap() - 0.25).abs() < 1e-12);
    }

    #[test]
    fn written_report_is_complete_and_html_self_contained() {
        let dir = tempfile::tempdir().unwrap();
        let overlay = OverlayImage {
            file_name: "setup-iii-0000.png".into(),
            caption: "setup-iii seq 0: +0.6 mm".into(),
            png: crate::overlay::encode_png(2, 2, &[0u8; 12]).unwrap(),
        };
        let w = write_report(dir.path(), &runs(), &[overlay]).unwrap();
        assert_eq!(w.files.last().unwrap().file_name().unwrap(), "report.json");
        for rel in [
            "report.json",
            "report.md",
            "report.html",
            "samples.csv",
            "plots/error-distribution.svg",
            "plots/bland-altman.svg",
            "plots/sweep-sweep-depth-depth_mm.svg",
            "overlays/setup-iii-0000.png",
        ] {
            assert!(dir.path().join(rel).is_file(), "missing {rel}");
        }
        let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
        assert!(html.matches("<svg").count() >= 3, "inline SVG plots");
        assert!(html.contains("data:image/png;base64,"));
        // self-contained: no attribute pulls anything from outside the file
        for attr in ["href=", "src=", "url("] {
            for (at, _) in html.match_indices(attr) {
                let tail = &html[at + attr.len()..];
                let target = tail.trim_start_matches(['"', '\'', '(']);
                assert!(
                    target.starts_with("data:") || target.starts_with('#'),
                    "external reference: {}",
                    &html[at..(at + 60).min(html.len())]
                );
            }
        }
        assert!(!html.contains("<link") && !html.contains("<script"));
        let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
        assert!(
            md.contains("| setup-i | 4 | 3 | 75.0 % |"),
            "coverage beside MAE in the table"
        );
        assert!(md.contains("(plots/bland-altman.svg)"));
        assert!(
            md.contains("| median \\|e\\| mm |"),
            "pipes in headers escaped"
        );
        // every table line of the summary has the header's column count
        let cols = |l: &str| l.replace("\\|", "").matches('|').count();
        let summary: Vec<&str> = md
            .lines()
            .skip_while(|l| !l.starts_with("| scenario"))
            .take(5)
            .collect();
        assert!(
            summary.iter().all(|l| cols(l) == cols(summary[0])),
            "{summary:?}"
        );
        let json: Report =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
                .unwrap();
        // serde_json's default float parser may differ in the last ulp: compare figures, not bits
        assert_eq!(json.scenarios.len(), w.report.scenarios.len());
        for (a, b) in json.scenarios.iter().zip(&w.report.scenarios) {
            assert_eq!(
                (&a.name, a.sequences, a.cells.len()),
                (&b.name, b.sequences, b.cells.len())
            );
            assert!((a.metrics.mae_mm.unwrap() - b.metrics.mae_mm.unwrap()).abs() < 1e-12);
        }
        // the gate reads it
        let g = crate::gate::GateReport::load(&dir.path().join("report.json")).unwrap();
        assert_eq!(g.scenarios.len(), 3);
    }
}
