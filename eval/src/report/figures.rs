//! The report's plots (`OUT/plots/*.svg`, inline in `report.html`): the error
//! distribution per scenario (the paper's Figure 5), a Bland–Altman plot of
//! estimate against truth and, per sweep variable, the error against its
//! value. [`crate::plots`] draws them.

use super::schema::ScenarioRun;
use crate::metrics::sequence_stats;
use crate::plots::{self, BlandAltmanSeries, ErrorGroup, SweepPoint};
use crate::{EvalError, SequenceOutcome};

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

/// Each scenario's sequence errors, for the error-distribution plot.
pub fn error_groups(runs: &[ScenarioRun]) -> Vec<ErrorGroup> {
    runs.iter()
        .map(|r| ErrorGroup {
            name: r.name.clone(),
            errors_mm: r
                .outcomes
                .iter()
                .filter_map(SequenceOutcome::error_mm)
                .collect(),
            sequences: r.outcomes.len(),
        })
        .collect()
}

/// Draws every plot of the report.
pub fn render_plots(runs: &[ScenarioRun]) -> Result<Vec<Plot>, EvalError> {
    let mut out = Vec::new();
    let groups = error_groups(runs);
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
