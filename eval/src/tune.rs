//! The report side of `tireeye tune`: scores a grid over the edge-intensity
//! range `[lo, hi]` and the median-filter size on the same rendered frames,
//! picks the best cell and writes a heatmap, a table and the winning
//! settings as a TOML snippet.
//!
//! The edge-intensity range steers the adaptive Canny, whose edge curves
//! are the paper's outline (`outline = "curves"`). The traced outline
//! (`outline = "path"`, the measurement's default) does not use the Canny
//! edges, so there the range would only change the thresholds reported:
//! the grid is then measured with `outline = "curves"` and the report says
//! so, with the base configuration's own figures beside the grid
//! ([`TuneReport::reference`]).
//!
//! Rule for the best cell ([`pick_best`]): among cells with at least one
//! estimate, keep those whose coverage is within [`COVERAGE_SLACK`] (5
//! percentage points) of the highest coverage; of these, the lowest MAE
//! wins; ties go to the higher coverage, then the smaller median size, lo
//! and hi. Coverage comes first because a cell that estimates only the easy
//! sequences would otherwise win on MAE.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::atomic::write_atomic;
use crate::metrics::{ErrorStats, sequence_stats};
use crate::plots::{self, HeatCell};
use crate::{EvalError, SequenceOutcome};
use tireeye_measure::OutlineMode;

/// Coverage a cell may give up against the best coverage and still win on
/// MAE: 5 percentage points.
pub const COVERAGE_SLACK: f64 = 0.05;

/// One grid cell's settings and outcomes.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneCell {
    /// Lower edge-intensity bound.
    pub lo: f64,
    /// Upper edge-intensity bound.
    pub hi: f64,
    /// Median filter size, px.
    pub median_size: u32,
    /// Outcomes of every sequence measured with these settings.
    pub outcomes: Vec<SequenceOutcome>,
}

/// A scored cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellScore {
    /// Lower edge-intensity bound.
    pub lo: f64,
    /// Upper edge-intensity bound.
    pub hi: f64,
    /// Median filter size, px.
    pub median_size: u32,
    /// Sequence-level figures.
    pub stats: ErrorStats,
}

/// The winning settings, serialised as the TOML snippet.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BestSettings {
    /// Lower edge-intensity bound.
    pub edge_intensity_lo: f64,
    /// Upper edge-intensity bound.
    pub edge_intensity_hi: f64,
    /// Median filter size, px.
    pub median_size: u32,
    /// The outline mode the grid was measured with.
    pub outline: OutlineMode,
}

/// The base configuration's figures on the same dataset, for comparison
/// with a grid measured in another outline mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// The base configuration's outline mode.
    pub outline: OutlineMode,
    /// Its sequence-level figures.
    pub stats: ErrorStats,
}

/// The scored grid.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneReport {
    /// Every cell, in input order.
    pub cells: Vec<CellScore>,
    /// Index of the best cell in `cells`; `None` when no cell estimated anything.
    pub best: Option<usize>,
    /// The outline mode every cell was measured with.
    pub outline: OutlineMode,
    /// The base configuration's figures, when the grid's outline mode is
    /// not the base configuration's.
    pub reference: Option<Reference>,
}

/// Scores every cell (validating its outcomes) and picks the best; the
/// cells were measured with `outline = "curves"` and no reference.
pub fn score(cells: &[TuneCell]) -> Result<TuneReport, EvalError> {
    score_in(cells, OutlineMode::Curves, None)
}

/// [`score`] for cells measured in outline mode `outline`, with the base
/// configuration's outcomes `reference` (`(mode, outcomes)`) when it
/// measured in another mode.
pub fn score_in(
    cells: &[TuneCell],
    outline: OutlineMode,
    reference: Option<(OutlineMode, &[SequenceOutcome])>,
) -> Result<TuneReport, EvalError> {
    if cells.is_empty() {
        return Err(EvalError::Empty("tuning grid without cells"));
    }
    let mut scored = Vec::with_capacity(cells.len());
    for (i, c) in cells.iter().enumerate() {
        if cells[..i]
            .iter()
            .any(|d| d.lo == c.lo && d.hi == c.hi && d.median_size == c.median_size)
        {
            return Err(EvalError::Duplicate {
                what: "tuning cell",
                name: format!("lo={} hi={} median={}", c.lo, c.hi, c.median_size),
            });
        }
        for o in &c.outcomes {
            o.validate()?;
        }
        scored.push(CellScore {
            lo: c.lo,
            hi: c.hi,
            median_size: c.median_size,
            stats: sequence_stats(&c.outcomes),
        });
    }
    let best = pick_best(&scored);
    let reference = match reference {
        Some((mode, outcomes)) => {
            for o in outcomes {
                o.validate()?;
            }
            Some(Reference {
                outline: mode,
                stats: sequence_stats(outcomes),
            })
        }
        None => None,
    };
    Ok(TuneReport {
        cells: scored,
        best,
        outline,
        reference,
    })
}

/// Applies the rule of the module doc.
pub fn pick_best(cells: &[CellScore]) -> Option<usize> {
    let best_coverage = cells
        .iter()
        .filter(|c| c.stats.mae.is_some())
        .filter_map(|c| c.stats.coverage)
        .fold(None, |m: Option<f64>, c| Some(m.map_or(c, |m| m.max(c))))?;
    let floor = best_coverage - COVERAGE_SLACK - 1e-12;
    cells
        .iter()
        .enumerate()
        .filter(|(_, c)| c.stats.mae.is_some() && c.stats.coverage.is_some_and(|v| v >= floor))
        .min_by(|(_, a), (_, b)| {
            let key = |c: &CellScore| {
                (
                    c.stats.mae.unwrap_or(f64::INFINITY),
                    -c.stats.coverage.unwrap_or(0.0),
                )
            };
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then(a.median_size.cmp(&b.median_size))
                .then(a.lo.total_cmp(&b.lo))
                .then(a.hi.total_cmp(&b.hi))
        })
        .map(|(i, _)| i)
}

impl TuneReport {
    /// The winning settings.
    pub fn best_settings(&self) -> Option<BestSettings> {
        self.best.map(|i| {
            let c = &self.cells[i];
            BestSettings {
                edge_intensity_lo: c.lo,
                edge_intensity_hi: c.hi,
                median_size: c.median_size,
                outline: self.outline,
            }
        })
    }

    /// Median sizes in the grid, ascending.
    pub fn median_sizes(&self) -> Vec<u32> {
        let mut v: Vec<u32> = self.cells.iter().map(|c| c.median_size).collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Table as CSV: lo, hi, median_size, sequences, estimated, coverage, MAE, RMSE, bias, P95, best.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "lo,hi,median_size,sequences,estimated,coverage,mae_mm,rmse_mm,bias_mm,p95_abs_mm,best\n",
        );
        let num = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
        for (i, c) in self.cells.iter().enumerate() {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{}",
                c.lo,
                c.hi,
                c.median_size,
                c.stats.n,
                c.stats.estimated,
                num(c.stats.coverage),
                num(c.stats.mae),
                num(c.stats.rmse),
                num(c.stats.bias),
                num(c.stats.p95_abs),
                self.best == Some(i)
            );
        }
        s
    }

    /// Table as Markdown, best cell marked, rule stated.
    pub fn markdown(&self) -> String {
        let f = |v: Option<f64>| v.map_or_else(|| "–".to_owned(), |v| format!("{v:.3}"));
        let p =
            |v: Option<f64>| v.map_or_else(|| "–".to_owned(), |v| format!("{:.1} %", 100.0 * v));
        let mut s = String::from("# tireeye tune\n\n");
        let _ = writeln!(
            s,
            "Every cell measured with `outline = \"{}\"`.\n",
            mode_name(self.outline)
        );
        if let Some(r) = &self.reference {
            let _ = writeln!(
                s,
                "The base configuration measures with `outline = \"{}\"`, which does not use the \
                 Canny edges, so the edge-intensity range would not change its outline; the grid \
                 is the paper's edge curves instead. The base configuration on the same dataset: \
                 {} sequences, coverage {}, MAE {} mm, RMSE {} mm, bias {} mm, P95 {} mm.\n",
                mode_name(r.outline),
                r.stats.n,
                p(r.stats.coverage),
                f(r.stats.mae),
                f(r.stats.rmse),
                f(r.stats.bias),
                f(r.stats.p95_abs),
            );
        }
        s.push_str(
            "Best cell: among cells within 5 percentage points of the highest coverage, the lowest MAE \
             (ties: higher coverage, smaller median size, lo, hi).\n\n",
        );
        s.push_str("| lo | hi | median | sequences | coverage | MAE mm | RMSE mm | bias mm | P95 mm | best |\n");
        s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
        for (i, c) in self.cells.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                c.lo,
                c.hi,
                c.median_size,
                c.stats.n,
                p(c.stats.coverage),
                f(c.stats.mae),
                f(c.stats.rmse),
                f(c.stats.bias),
                f(c.stats.p95_abs),
                if self.best == Some(i) { "**best**" } else { "" }
            );
        }
        s
    }

    /// The winning settings as TOML, with a comment stating the figures.
    pub fn toml_snippet(&self) -> Result<Option<String>, EvalError> {
        let (Some(i), Some(best)) = (self.best, self.best_settings()) else {
            return Ok(None);
        };
        let c = &self.cells[i];
        let mut s = format!(
            "# Best cell of tireeye tune: MAE {:.4} mm at coverage {:.1} % over {} sequences.\n",
            c.stats.mae.unwrap_or(f64::NAN),
            100.0 * c.stats.coverage.unwrap_or(0.0),
            c.stats.n
        );
        s.push_str(&toml::to_string(&best)?);
        Ok(Some(s))
    }

    /// Heatmap SVG for one median size.
    pub fn heatmap_svg(&self, median_size: u32) -> Result<String, EvalError> {
        let cells: Vec<HeatCell> = self
            .cells
            .iter()
            .filter(|c| c.median_size == median_size)
            .map(|c| HeatCell {
                lo: c.lo,
                hi: c.hi,
                mae_mm: c.stats.mae,
                coverage: c.stats.coverage,
            })
            .collect();
        let best = self
            .best
            .map(|i| &self.cells[i])
            .filter(|c| c.median_size == median_size)
            .map(|c| (c.lo, c.hi));
        let title = format!("MAE per edge-intensity range, median {median_size} px");
        plots::svg(plots::PLOT_SIZE, |root| {
            plots::draw_heatmap(root, &title, &cells, best)
        })
    }
}

/// The name of an outline mode in measure.toml.
fn mode_name(mode: OutlineMode) -> &'static str {
    match mode {
        OutlineMode::Curves => "curves",
        OutlineMode::Path => "path",
    }
}

/// Writes `OUT/tune.md`, `OUT/tune.csv`, `OUT/plots/tune-median-N.svg` per
/// median size and `OUT/best.toml` (when a cell won). Returns the paths.
pub fn write_tune(out: &Path, report: &TuneReport) -> Result<Vec<PathBuf>, EvalError> {
    let mut files = Vec::new();
    let mut put = |rel: PathBuf, bytes: &[u8]| -> Result<(), EvalError> {
        let path = out.join(rel);
        write_atomic(&path, bytes)?;
        files.push(path);
        Ok(())
    };
    for m in report.median_sizes() {
        put(
            Path::new("plots").join(format!("tune-median-{m}.svg")),
            report.heatmap_svg(m)?.as_bytes(),
        )?;
    }
    put("tune.csv".into(), report.csv().as_bytes())?;
    put("tune.md".into(), report.markdown().as_bytes())?;
    if let Some(toml) = report.toml_snippet()? {
        put("best.toml".into(), toml.as_bytes())?;
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outcome::fixtures::sequence;

    /// A cell with `n` sequences of which the first `errs.len()` have the given errors.
    fn cell(lo: f64, hi: f64, median: u32, n: usize, errs: &[f64]) -> TuneCell {
        TuneCell {
            lo,
            hi,
            median_size: median,
            outcomes: (0..n)
                .map(|i| sequence("tune", i as u32, 6.0, errs.get(i).map(|e| 6.0 + e)))
                .collect(),
        }
    }

    #[test]
    fn low_mae_with_poor_coverage_does_not_win() {
        let cells = [
            cell(0.1, 0.3, 3, 20, &[0.01; 10]), // 50 % coverage, tiny MAE
            cell(0.2, 0.3, 3, 20, &[0.20; 20]), // 100 %
            cell(0.2, 0.4, 3, 20, &[0.10; 19]), // 95 %: within 5 pp, lower MAE → wins
            cell(0.1, 0.4, 5, 20, &[0.15; 20]), // 100 %
        ];
        let r = score(&cells).unwrap();
        assert_eq!(r.best, Some(2));
        let best = r.best_settings().unwrap();
        assert_eq!(
            (
                best.edge_intensity_lo,
                best.edge_intensity_hi,
                best.median_size
            ),
            (0.2, 0.4, 3)
        );
    }

    #[test]
    fn a_grid_in_another_outline_mode_reports_the_base_configuration() {
        let cells = [
            cell(0.1, 0.3, 5, 4, &[0.2; 4]),
            cell(0.2, 0.3, 5, 4, &[0.1; 3]),
        ];
        let base: Vec<SequenceOutcome> = (0..4)
            .map(|i| sequence("tune", i, 6.0, (i < 2).then_some(6.05)))
            .collect();
        let r = score_in(
            &cells,
            OutlineMode::Curves,
            Some((OutlineMode::Path, &base)),
        )
        .unwrap();
        let reference = r.reference.unwrap();
        assert_eq!(reference.outline, OutlineMode::Path);
        assert_eq!((reference.stats.n, reference.stats.estimated), (4, 2));
        let md = r.markdown();
        assert!(md.contains("measures with `outline = \"path\"`"), "{md}");
        assert!(md.contains("coverage 50.0 %, MAE 0.050 mm"), "{md}");
        let snippet = r.toml_snippet().unwrap().unwrap();
        assert!(snippet.contains("outline = \"curves\""), "{snippet}");
        // Without a reference the report does not claim one.
        assert!(
            !score(&cells)
                .unwrap()
                .markdown()
                .contains("base configuration")
        );
    }

    #[test]
    fn ties_go_to_coverage_then_smaller_settings() {
        let cells = [
            cell(0.3, 0.5, 5, 10, &[0.1; 10]),
            cell(0.2, 0.5, 5, 10, &[0.1; 10]),
            cell(0.2, 0.5, 3, 10, &[0.1; 9]),
        ];
        assert_eq!(score(&cells).unwrap().best, Some(1));
    }

    #[test]
    fn no_estimates_no_winner_and_bad_grids() {
        let r = score(&[cell(0.1, 0.2, 3, 5, &[])]).unwrap();
        assert_eq!(r.best, None);
        assert_eq!(r.toml_snippet().unwrap(), None);
        assert!(matches!(score(&[]), Err(EvalError::Empty(_))));
        let dup = [cell(0.1, 0.2, 3, 5, &[0.1]), cell(0.1, 0.2, 3, 5, &[0.2])];
        assert!(matches!(score(&dup), Err(EvalError::Duplicate { .. })));
    }

    #[test]
    fn toml_snippet_parses_back() {
        let r = score(&[cell(0.1, 0.3, 3, 4, &[0.1, -0.1, 0.2, 0.0])]).unwrap();
        let text = r.toml_snippet().unwrap().unwrap();
        assert!(text.starts_with("# Best cell") && text.contains("coverage 100.0 %"));
        let v: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(v["edge_intensity_lo"].as_float(), Some(0.1));
        assert_eq!(v["edge_intensity_hi"].as_float(), Some(0.3));
        assert_eq!(v["median_size"].as_integer(), Some(3));
    }

    #[test]
    fn writes_heatmaps_tables_and_toml() {
        let cells = [
            cell(0.1, 0.3, 3, 4, &[0.1, 0.1, 0.1, 0.1]),
            cell(0.2, 0.3, 3, 4, &[0.3, 0.3]),
            cell(0.1, 0.3, 5, 4, &[0.2; 4]),
        ];
        let r = score(&cells).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let files = write_tune(dir.path(), &r).unwrap();
        assert_eq!(files.len(), 5);
        let svg = std::fs::read_to_string(dir.path().join("plots/tune-median-3.svg")).unwrap();
        assert!(svg.contains("0.100 mm") && svg.contains("cov 50 %"));
        let csv = std::fs::read_to_string(dir.path().join("tune.csv")).unwrap();
        assert_eq!(csv.lines().count(), 4);
        assert!(csv.lines().nth(1).unwrap().ends_with(",true"));
        assert!(
            std::fs::read_to_string(dir.path().join("tune.md"))
                .unwrap()
                .contains("**best**")
        );
        assert!(dir.path().join("best.toml").is_file());
    }
}
