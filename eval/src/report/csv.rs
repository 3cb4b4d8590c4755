//! `samples.csv`: one row per sequence with its scenario, cell, seed, true
//! depth, estimate, error and reason, whether the estimate is a reading
//! at the legal limit (`at_legal_limit`: the TWI flush with the tread),
//! its frame counts, its error
//! decomposition and its drawn parameters (`param:KEY` columns). Fields
//! holding a separator, quote or line break are quoted (RFC 4180).

use std::collections::BTreeSet;

use super::schema::ScenarioRun;
use crate::SequenceOutcome;
use crate::decompose::decompose;

/// CSV field, quoted when it holds a separator, quote or line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// A number as Rust prints it (shortest round-trip form); empty for none.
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
        "at_legal_limit",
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
            o.at_legal_limit.to_string(),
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
