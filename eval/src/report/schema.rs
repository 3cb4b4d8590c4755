//! The report's schema: what `report.json` holds (DESIGN.md, "Report written
//! by tireeye eval") and what a caller hands to the report (one
//! [`ScenarioRun`] per scenario, [`OverlayImage`]s of the worst frames).
//!
//! Serde field names are the file's keys. Undefined figures are `None`
//! (JSON `null`), never NaN. Fields added after the first version carry
//! `#[serde(default)]`, so older reports still read.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::SequenceOutcome;
use crate::decompose::DecompositionSummary;
use crate::metrics::{ErrorStats, GROSS_ERROR_MM};
use crate::split::{Split, SplitSeed};

/// `tool` field of report.json.
pub const TOOL: &str = "tireeye eval";

/// Folder of the full-size overlays under `OUT/`.
pub const OVERLAY_DIR: &str = "overlays";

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
    /// The split and scenario seed the sequences were rendered with;
    /// `None` for outcomes that do not come from a rendered scenario.
    pub split: Option<SplitSeed>,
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
    /// Estimates off by more than [`Report::gross_error_mm`] (|e| > 0.5 mm):
    /// wrong depths rather than imprecise ones; the target is zero.
    #[serde(default)]
    pub gross_errors: usize,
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
            gross_errors: s.gross,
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
    /// The split of the seed in force: `dev` (the scenario's own seed) or
    /// `test` ([`crate::split`]); `null` when not from a rendered scenario.
    #[serde(default)]
    pub split: Option<Split>,
    /// The scenario seed in force (the dataset manifest's for `--dataset`).
    #[serde(default)]
    pub seed: Option<u64>,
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
    /// |error| beyond which an estimate counts in `gross_errors`, mm.
    #[serde(default = "gross_error_mm")]
    pub gross_error_mm: f64,
    /// Per-scenario figures, in run order.
    pub scenarios: Vec<ScenarioReport>,
}

/// [`GROSS_ERROR_MM`], the threshold of reports that do not record one.
fn gross_error_mm() -> f64 {
    GROSS_ERROR_MM
}

impl OverlayImage {
    /// Where the full-size PNG is written, relative to `OUT/`:
    /// `overlays/<file name>`, the name kept inside its folder. The Markdown
    /// and HTML reports link this path.
    pub fn relative_path(&self) -> String {
        format!("{OVERLAY_DIR}/{}", slug_file(&self.file_name))
    }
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
