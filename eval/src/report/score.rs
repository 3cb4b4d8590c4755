//! Scoring: the figures of `report.json` from the scenario runs. Per
//! scenario and per sweep cell the sequence figures ([`crate::metrics`]), the
//! same over frames, the paper's Eq. (3) on the same passes, the error
//! decomposition ([`crate::decompose`]) and the paper's MAE for the setup the
//! name refers to; and the worst sequences of a run.

use std::collections::BTreeSet;

use super::schema::{
    CellReport, FrameMetrics, Report, ScenarioReport, ScenarioRun, SequenceReport, TOOL,
};
use crate::decompose::summarise;
use crate::metrics::{frame_stats, sequence_stats};
use crate::{EvalError, SequenceOutcome};

/// The paper's MAE per setup (PHM Society 2022, Table 2), mm.
pub const PAPER_MAE_MM: [(&str, f64); 3] = [("I", 0.07), ("II", 0.21), ("III", 0.57)];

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
        split: run.split.map(|s| s.split),
        seed: run.split.map(|s| s.seed),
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
        gross_error_mm: crate::metrics::GROSS_ERROR_MM,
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
