//! The report side of `tireeye tune`: the grid of the configured method's
//! own parameters, its scores on the development dataset, the pick, and the
//! winner beside the base configuration on a test dataset; a table, a CSV,
//! a heatmap per value of the first parameter and the winning settings.
//!
//! The grid depends on the base configuration's outline mode
//! ([`TunedParams`]), because each mode reads other parameters:
//!
//! - `outline = "curves"` (the paper's edge curves): the median-filter size
//!   and the adaptive Canny's edge-intensity range `[lo, hi]`
//!   (`median_size`, `intensity_lo`, `intensity_hi`; cells with lo ≥ hi are
//!   left out);
//! - `outline = "path"` (the traced outline, the default): the boundary
//!   map's variance floor and the path's costs (`outline_noise_floor`,
//!   `outline_jump_cost`, `outline_min_gain`): what a step of the path
//!   costs against what a column earns, and the gain below which a column
//!   earns nothing, decide whether the path follows the groove's notch or
//!   strays onto road texture; the floor decides which grey steps count.
//!
//! Every cell is measured on the development dataset and the best cell is
//! picked there ([`pick_best`]); then the winner and the base configuration
//! are measured on a test dataset (another seed) and reported side by side
//! ([`TestComparison`]): the test figures are the ones to quote.
//!
//! Rule for the best cell ([`pick_best`]): among cells with at least one
//! estimate, keep those whose coverage is within [`COVERAGE_SLACK`] (5
//! percentage points) of the highest coverage; of these, the lowest MAE
//! wins; ties go to the higher coverage, then to the base configuration's
//! cell (no change without evidence), then to the smaller values in the
//! parameters' order. Coverage comes first because a cell that estimates
//! only the easy sequences would otherwise win on MAE.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::atomic::write_atomic;
use crate::metrics::{ErrorStats, GROSS_ERROR_MM, sequence_stats};
use crate::plots::{self, HeatCell};
use crate::{EvalError, SequenceOutcome};
use tireeye_measure::{MeasureConfig, OutlineMode};

/// Coverage a cell may give up against the best coverage and still win on
/// MAE: 5 percentage points.
pub const COVERAGE_SLACK: f64 = 0.05;

/// The three parameters a grid varies, as measure.toml keys, in the order
/// of a cell's values (the heatmaps: one per value of the first, the second
/// on x, the third on y).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TunedParams {
    /// The outline mode whose parameters these are.
    pub outline: OutlineMode,
    /// measure.toml keys.
    pub keys: [&'static str; 3],
}

impl TunedParams {
    /// The parameters tuned for a configuration in outline mode `outline`
    /// (the module doc).
    pub fn of(outline: OutlineMode) -> Self {
        let keys = match outline {
            OutlineMode::Curves => ["median_size", "intensity_lo", "intensity_hi"],
            OutlineMode::Path => [
                "outline_noise_floor",
                "outline_jump_cost",
                "outline_min_gain",
            ],
        };
        Self { outline, keys }
    }

    /// The values of the three parameters in `config`.
    pub fn values(&self, config: &MeasureConfig) -> [f64; 3] {
        match self.outline {
            OutlineMode::Curves => [
                config.median_size as f64,
                config.intensity_lo,
                config.intensity_hi,
            ],
            OutlineMode::Path => [
                config.outline_noise_floor,
                config.outline_jump_cost,
                config.outline_min_gain,
            ],
        }
    }

    /// `config` with the three parameters set to `values`, checked
    /// ([`MeasureConfig::validate`]); an error names the cell.
    pub fn apply(
        &self,
        config: &MeasureConfig,
        values: [f64; 3],
    ) -> Result<MeasureConfig, EvalError> {
        let mut c = config.clone();
        match self.outline {
            OutlineMode::Curves => {
                let median = values[0];
                if !(median >= 0.0 && median.fract() == 0.0) {
                    return Err(EvalError::BadArgument(format!(
                        "tuning grid: median size {median} is not a whole number of pixels"
                    )));
                }
                c.median_size = median as usize;
                c.intensity_lo = values[1];
                c.intensity_hi = values[2];
            }
            OutlineMode::Path => {
                c.outline_noise_floor = values[0];
                c.outline_jump_cost = values[1];
                c.outline_min_gain = values[2];
            }
        }
        c.validate().map_err(|e| {
            EvalError::BadArgument(format!("tuning grid cell {}: {e}", self.label(values)))
        })?;
        Ok(c)
    }

    /// Whether a cell of these values is measured: for the curves, lo < hi.
    pub fn admits(&self, values: [f64; 3]) -> bool {
        self.outline != OutlineMode::Curves || values[1] < values[2]
    }

    /// `key = value` pairs of a cell, comma-separated.
    pub fn label(&self, values: [f64; 3]) -> String {
        self.keys
            .iter()
            .zip(values)
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// One grid cell's values and its outcomes on the development dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneCell {
    /// Values of the tuned parameters, in [`TunedParams::keys`] order.
    pub values: [f64; 3],
    /// Outcomes of every sequence measured with these values.
    pub outcomes: Vec<SequenceOutcome>,
}

/// A scored cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellScore {
    /// Values of the tuned parameters.
    pub values: [f64; 3],
    /// Sequence-level figures on the development dataset.
    pub stats: ErrorStats,
}

/// The winner and the base configuration on the test dataset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestComparison {
    /// The test dataset's scenario seed.
    pub seed: Option<u64>,
    /// The base configuration's figures.
    pub base: ErrorStats,
    /// The winner's figures.
    pub winner: ErrorStats,
}

/// The scored grid.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneReport {
    /// What the grid varies.
    pub params: TunedParams,
    /// Every cell, in input order.
    pub cells: Vec<CellScore>,
    /// Index of the best cell in `cells`; `None` when no cell estimated anything.
    pub best: Option<usize>,
    /// The development dataset's scenario seed.
    pub dev_seed: Option<u64>,
    /// The base configuration's values and its figures on the development dataset.
    pub base: CellScore,
    /// The winner and the base configuration on the test dataset, once measured.
    pub test: Option<TestComparison>,
}

/// Validates outcomes and scores them.
fn stats_of(outcomes: &[SequenceOutcome]) -> Result<ErrorStats, EvalError> {
    for o in outcomes {
        o.validate()?;
    }
    Ok(sequence_stats(outcomes))
}

/// Scores every cell and the base configuration (`base`: its values and
/// outcomes) on the development dataset (seed `dev_seed`) and picks the
/// best cell; the test comparison is added by [`TuneReport::with_test`].
pub fn score(
    params: TunedParams,
    cells: &[TuneCell],
    base: ([f64; 3], &[SequenceOutcome]),
    dev_seed: Option<u64>,
) -> Result<TuneReport, EvalError> {
    if cells.is_empty() {
        return Err(EvalError::Empty("tuning grid without cells"));
    }
    let mut scored = Vec::with_capacity(cells.len());
    for (i, c) in cells.iter().enumerate() {
        if cells[..i].iter().any(|d| d.values == c.values) {
            return Err(EvalError::Duplicate {
                what: "tuning cell",
                name: params.label(c.values),
            });
        }
        scored.push(CellScore {
            values: c.values,
            stats: stats_of(&c.outcomes)?,
        });
    }
    Ok(TuneReport {
        params,
        best: pick_best(&scored, Some(base.0)),
        cells: scored,
        dev_seed,
        base: CellScore {
            values: base.0,
            stats: stats_of(base.1)?,
        },
        test: None,
    })
}

/// Applies the rule of the module doc; `base` holds the base
/// configuration's values, which win a tie when a cell has them.
pub fn pick_best(cells: &[CellScore], base: Option<[f64; 3]>) -> Option<usize> {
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
            let mae = |c: &CellScore| c.stats.mae.unwrap_or(f64::INFINITY);
            let cov = |c: &CellScore| c.stats.coverage.unwrap_or(0.0);
            mae(a)
                .total_cmp(&mae(b))
                .then(cov(b).total_cmp(&cov(a)))
                .then_with(|| {
                    let is_base = |c: &CellScore| Some(c.values) == base;
                    is_base(b).cmp(&is_base(a))
                })
                .then_with(|| {
                    a.values
                        .iter()
                        .zip(&b.values)
                        .map(|(x, y)| x.total_cmp(y))
                        .find(|o| o.is_ne())
                        .unwrap_or(std::cmp::Ordering::Equal)
                })
        })
        .map(|(i, _)| i)
}

/// "0.071" or "–".
fn fmt3(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_owned(), |v| format!("{v:.3}"))
}

/// "95.0 %" or "–".
fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_owned(), |v| format!("{:.1} %", 100.0 * v))
}

/// "seed 2022" or "seed unknown".
fn seed_text(seed: Option<u64>) -> String {
    seed.map_or_else(|| "seed unknown".to_owned(), |s| format!("seed {s}"))
}

impl TuneReport {
    /// The test comparison of the winner (`winner`, its outcomes on the test
    /// dataset) and the base configuration (`base`) on a dataset of scenario
    /// seed `seed`.
    pub fn with_test(
        mut self,
        seed: Option<u64>,
        base: &[SequenceOutcome],
        winner: &[SequenceOutcome],
    ) -> Result<Self, EvalError> {
        self.test = Some(TestComparison {
            seed,
            base: stats_of(base)?,
            winner: stats_of(winner)?,
        });
        Ok(self)
    }

    /// The winning cell.
    pub fn winner(&self) -> Option<&CellScore> {
        self.best.map(|i| &self.cells[i])
    }

    /// Distinct values of the first parameter, ascending.
    pub fn first_values(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self.cells.iter().map(|c| c.values[0]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    }

    /// Table as CSV, one row per (split, configuration): every grid cell on
    /// dev, the base configuration on dev, and the base configuration and
    /// the winner on test. Columns: `split, seed, config` (`grid`, `base`,
    /// `winner`), the three parameters, `sequences, estimated, coverage,
    /// gross_errors, mae_mm, rmse_mm, bias_mm, p95_abs_mm, best`.
    pub fn csv(&self) -> String {
        let mut s = format!(
            "split,seed,config,{},sequences,estimated,coverage,gross_errors,mae_mm,rmse_mm,bias_mm,p95_abs_mm,best\n",
            self.params.keys.join(",")
        );
        let num = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
        let seed = |v: Option<u64>| v.map(|v| v.to_string()).unwrap_or_default();
        let mut row = |split: &str,
                       seed: String,
                       config: &str,
                       values: [f64; 3],
                       st: &ErrorStats,
                       best: bool| {
            let _ = writeln!(
                s,
                "{split},{seed},{config},{},{},{},{},{},{},{},{},{},{}",
                values.map(|v| v.to_string()).join(","),
                st.n,
                st.estimated,
                num(st.coverage),
                st.gross,
                num(st.mae),
                num(st.rmse),
                num(st.bias),
                num(st.p95_abs),
                best
            );
        };
        for (i, c) in self.cells.iter().enumerate() {
            row(
                "dev",
                seed(self.dev_seed),
                "grid",
                c.values,
                &c.stats,
                self.best == Some(i),
            );
        }
        row(
            "dev",
            seed(self.dev_seed),
            "base",
            self.base.values,
            &self.base.stats,
            false,
        );
        if let (Some(t), Some(w)) = (&self.test, self.winner()) {
            row(
                "test",
                seed(t.seed),
                "base",
                self.base.values,
                &t.base,
                false,
            );
            row("test", seed(t.seed), "winner", w.values, &t.winner, true);
        }
        s
    }

    /// Table as Markdown: the winner beside the base configuration on
    /// test (and dev), then the grid on dev with the best cell marked; the
    /// rule stated.
    pub fn markdown(&self) -> String {
        let keys = self.params.keys;
        let mut s = String::from("# tireeye tune\n\n");
        let _ = writeln!(
            s,
            "Tuned: the parameters of `outline = \"{}\"`: `{}`. Every cell measured on the \
             development dataset ({}); the winner and the base configuration measured again on \
             the test dataset (another seed). Quote the test figures.\n",
            mode_name(self.params.outline),
            keys.join("`, `"),
            seed_text(self.dev_seed),
        );
        s.push_str(
            "Best cell: among cells within 5 percentage points of the highest coverage, the lowest \
             dev MAE (ties: higher coverage, then the base configuration's cell, then smaller values \
             in the order above).\n\n",
        );
        let _ = writeln!(s, "## Winner and base configuration\n");
        let _ = writeln!(
            s,
            "| configuration | {} | split | seed | sequences | coverage | |e| > {GROSS_ERROR_MM} mm | MAE mm | RMSE mm | bias mm | P95 mm |",
            keys.join(" | ")
        );
        s.push_str(&format!("|{}\n", "---|".repeat(keys.len() + 10)));
        let mut row =
            |name: &str, values: [f64; 3], split: &str, seed: Option<u64>, st: &ErrorStats| {
                let _ = writeln!(
                    s,
                    "| {name} | {} | {split} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    values.map(|v| v.to_string()).join(" | "),
                    seed.map_or_else(|| "–".to_owned(), |v| v.to_string()),
                    st.n,
                    pct(st.coverage),
                    st.gross,
                    fmt3(st.mae),
                    fmt3(st.rmse),
                    fmt3(st.bias),
                    fmt3(st.p95_abs),
                );
            };
        if let (Some(t), Some(w)) = (&self.test, self.winner()) {
            row("base", self.base.values, "test", t.seed, &t.base);
            row("winner", w.values, "test", t.seed, &t.winner);
        }
        let base = &self.base;
        row("base", base.values, "dev", self.dev_seed, &base.stats);
        if let Some(w) = self.winner() {
            row("winner", w.values, "dev", self.dev_seed, &w.stats);
        }
        if self.best.is_none() {
            s.push_str("\nNo cell gave an estimate: no winner.\n");
        }
        let _ = writeln!(
            s,
            "\n## Grid on the development dataset ({})\n",
            seed_text(self.dev_seed)
        );
        let _ = writeln!(
            s,
            "| {} | sequences | coverage | |e| > {GROSS_ERROR_MM} mm | MAE mm | RMSE mm | bias mm | P95 mm | best |",
            keys.join(" | ")
        );
        s.push_str(&format!("|{}\n", "---|".repeat(keys.len() + 8)));
        for (i, c) in self.cells.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                c.values.map(|v| v.to_string()).join(" | "),
                c.stats.n,
                pct(c.stats.coverage),
                c.stats.gross,
                fmt3(c.stats.mae),
                fmt3(c.stats.rmse),
                fmt3(c.stats.bias),
                fmt3(c.stats.p95_abs),
                if self.best == Some(i) { "**best**" } else { "" }
            );
        }
        s
    }

    /// The test comparison as a TOML comment line (with its newline).
    pub fn test_comment(&self) -> Option<String> {
        self.test.map(|t| {
            format!(
                "# On test ({}): MAE {} mm at coverage {} (base configuration: MAE {} mm at coverage {}).\n",
                seed_text(t.seed),
                fmt3(t.winner.mae),
                pct(t.winner.coverage),
                fmt3(t.base.mae),
                pct(t.base.coverage)
            )
        })
    }

    /// The winning settings as TOML, with comments stating the dev and
    /// test figures.
    pub fn toml_snippet(&self) -> Result<Option<String>, EvalError> {
        let Some(w) = self.winner() else {
            return Ok(None);
        };
        let mut s = format!(
            "# Best cell of tireeye tune (outline = \"{}\"), picked on dev ({}): MAE {} mm at coverage {} over {} sequences.\n",
            mode_name(self.params.outline),
            seed_text(self.dev_seed),
            fmt3(w.stats.mae),
            pct(w.stats.coverage),
            w.stats.n
        );
        if let Some(line) = self.test_comment() {
            s.push_str(&line);
        }
        let mut table = toml::Table::new();
        for (k, v) in self.params.keys.iter().zip(w.values) {
            let value = if *k == "median_size" {
                toml::Value::Integer(v as i64)
            } else {
                toml::Value::Float(v)
            };
            table.insert((*k).to_owned(), value);
        }
        table.insert(
            "outline".into(),
            toml::Value::String(mode_name(self.params.outline).into()),
        );
        s.push_str(&toml::to_string(&table)?);
        Ok(Some(s))
    }

    /// Heatmap SVG of the dev MAE for one value of the first parameter,
    /// the winner's and the base configuration's test figures in the title
    /// of the winner's map.
    pub fn heatmap_svg(&self, first: f64) -> Result<String, EvalError> {
        let cells: Vec<HeatCell> = self
            .cells
            .iter()
            .filter(|c| c.values[0] == first)
            .map(|c| HeatCell {
                x: c.values[1],
                y: c.values[2],
                mae_mm: c.stats.mae,
                coverage: c.stats.coverage,
            })
            .collect();
        let best = self
            .winner()
            .filter(|c| c.values[0] == first)
            .map(|c| (c.values[1], c.values[2]));
        let mut title = format!("dev MAE, {} = {first}", self.params.keys[0]);
        if let (Some(t), Some(_)) = (&self.test, best) {
            let _ = write!(
                title,
                "; test: winner {} mm ({}), base {} mm ({})",
                fmt3(t.winner.mae),
                pct(t.winner.coverage),
                fmt3(t.base.mae),
                pct(t.base.coverage)
            );
        }
        plots::svg(plots::PLOT_SIZE, |root| {
            plots::draw_heatmap(
                root,
                &title,
                (self.params.keys[1], self.params.keys[2]),
                &cells,
                best,
            )
        })
    }
}

/// The name of an outline mode in measure.toml.
pub fn mode_name(mode: OutlineMode) -> &'static str {
    match mode {
        OutlineMode::Curves => "curves",
        OutlineMode::Path => "path",
    }
}

/// Writes `OUT/tune.md`, `OUT/tune.csv`, `OUT/plots/tune-<first key>-<value>.svg`
/// per value of the first parameter and `OUT/best.toml` (when a cell won).
/// Returns the paths.
pub fn write_tune(out: &Path, report: &TuneReport) -> Result<Vec<PathBuf>, EvalError> {
    let mut files = Vec::new();
    let mut put = |rel: PathBuf, bytes: &[u8]| -> Result<(), EvalError> {
        let path = out.join(rel);
        write_atomic(&path, bytes)?;
        files.push(path);
        Ok(())
    };
    for v in report.first_values() {
        put(
            Path::new("plots").join(format!("tune-{}-{v}.svg", report.params.keys[0])),
            report.heatmap_svg(v)?.as_bytes(),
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

    const CURVES: TunedParams = TunedParams {
        outline: OutlineMode::Curves,
        keys: ["median_size", "intensity_lo", "intensity_hi"],
    };

    /// `n` sequences of which the first `errs.len()` have the given errors.
    fn outcomes(n: usize, errs: &[f64]) -> Vec<SequenceOutcome> {
        (0..n)
            .map(|i| sequence("tune", i as u32, 6.0, errs.get(i).map(|e| 6.0 + e)))
            .collect()
    }

    fn cell(median: f64, lo: f64, hi: f64, n: usize, errs: &[f64]) -> TuneCell {
        TuneCell {
            values: [median, lo, hi],
            outcomes: outcomes(n, errs),
        }
    }

    fn scored(cells: &[TuneCell]) -> TuneReport {
        let base = outcomes(4, &[0.3; 4]);
        score(CURVES, cells, ([5.0, 0.002, 0.008], &base), Some(2022)).unwrap()
    }

    #[test]
    fn each_outline_mode_tunes_its_own_parameters() {
        let curves = TunedParams::of(OutlineMode::Curves);
        assert_eq!(curves, CURVES);
        let path = TunedParams::of(OutlineMode::Path);
        assert_eq!(
            path.keys,
            [
                "outline_noise_floor",
                "outline_jump_cost",
                "outline_min_gain"
            ]
        );
        let base = MeasureConfig::default();
        let c = path.apply(&base, [20.0, 6.0, 0.5]).unwrap();
        assert_eq!(
            (
                c.outline_noise_floor,
                c.outline_jump_cost,
                c.outline_min_gain
            ),
            (20.0, 6.0, 0.5)
        );
        assert_eq!(path.values(&c), [20.0, 6.0, 0.5]);
        // Nothing else changes.
        assert_eq!(
            MeasureConfig {
                outline_noise_floor: base.outline_noise_floor,
                outline_jump_cost: base.outline_jump_cost,
                outline_min_gain: base.outline_min_gain,
                ..c
            },
            base
        );
        let c = curves.apply(&base, [3.0, 0.001, 0.03]).unwrap();
        assert_eq!(
            (c.median_size, c.intensity_lo, c.intensity_hi),
            (3, 0.001, 0.03)
        );
        // A value measure rejects is a bad argument naming the cell.
        let e = path.apply(&base, [16.0, -1.0, 0.3]).unwrap_err();
        assert!(
            e.is_bad_input() && e.to_string().contains("outline_jump_cost = -1"),
            "{e}"
        );
        assert!(curves.apply(&base, [2.5, 0.001, 0.03]).is_err());
        assert!(curves.admits([3.0, 0.001, 0.03]) && !curves.admits([3.0, 0.03, 0.03]));
        assert!(path.admits([16.0, 30.0, 0.1]));
    }

    #[test]
    fn low_mae_with_poor_coverage_does_not_win() {
        let cells = [
            cell(3.0, 0.1, 0.3, 20, &[0.01; 10]), // 50 % coverage, tiny MAE
            cell(3.0, 0.2, 0.3, 20, &[0.20; 20]), // 100 %
            cell(3.0, 0.2, 0.4, 20, &[0.10; 19]), // 95 %: within 5 pp, lower MAE → wins
            cell(5.0, 0.1, 0.4, 20, &[0.15; 20]), // 100 %
        ];
        let r = scored(&cells);
        assert_eq!(r.best, Some(2));
        assert_eq!(r.winner().unwrap().values, [3.0, 0.2, 0.4]);
    }

    #[test]
    fn ties_go_to_coverage_then_the_base_then_smaller_values_in_order() {
        let cells = [
            cell(5.0, 0.3, 0.5, 10, &[0.1; 10]),
            cell(5.0, 0.2, 0.5, 10, &[0.1; 10]),
            cell(3.0, 0.2, 0.5, 10, &[0.1; 9]),
        ];
        assert_eq!(scored(&cells).best, Some(1));
        let cells = [
            cell(5.0, 0.2, 0.5, 10, &[0.1; 10]),
            cell(3.0, 0.3, 0.5, 10, &[0.1; 10]),
        ];
        assert_eq!(scored(&cells).best, Some(1));
        // A tie with the base configuration's cell keeps the base.
        let cells = [
            cell(3.0, 0.001, 0.008, 10, &[0.1; 10]),
            cell(5.0, 0.002, 0.008, 10, &[0.1; 10]),
            cell(5.0, 0.003, 0.008, 10, &[0.2; 10]),
        ];
        assert_eq!(scored(&cells).best, Some(1));
        assert_eq!(pick_best(&scored(&cells).cells, None), Some(0));
    }

    #[test]
    fn the_pick_is_on_dev_and_the_test_figures_are_reported_beside_the_base() {
        // On dev cell 1 is best; on test it is worse than the base: the
        // pick does not change, and both test figures are reported.
        let cells = [
            cell(5.0, 0.002, 0.008, 4, &[0.3; 4]),
            cell(5.0, 0.005, 0.02, 4, &[0.05; 4]),
        ];
        let r = scored(&cells);
        assert_eq!(r.best, Some(1));
        assert_eq!(r.base.stats.mae.map(|m| (m * 1e6).round()), Some(300_000.0));
        let base_test = outcomes(5, &[0.2, -0.2, 0.2, -0.2, 0.6]);
        let winner_test = outcomes(5, &[0.4, 0.4, 0.4, 0.4]);
        let r = r.with_test(Some(77), &base_test, &winner_test).unwrap();
        assert_eq!(r.best, Some(1), "the test split never changes the pick");
        let t = r.test.unwrap();
        assert_eq!((t.base.n, t.base.estimated, t.base.gross), (5, 5, 1));
        assert_eq!((t.winner.n, t.winner.estimated), (5, 4));
        let md = r.markdown();
        for want in [
            "| base | 5 | 0.002 | 0.008 | test | 77 | 5 | 100.0 % | 1 | 0.280 |",
            "| winner | 5 | 0.005 | 0.02 | test | 77 | 5 | 80.0 % | 0 | 0.400 |",
            "| winner | 5 | 0.005 | 0.02 | dev | 2022 | 4 | 100.0 % | 0 | 0.050 |",
            "development dataset (seed 2022)",
        ] {
            assert!(md.contains(want), "missing {want:?} in\n{md}");
        }
        let csv = r.csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 1 + 2 + 1 + 2, "{csv}");
        assert!(lines[0].starts_with("split,seed,config,median_size,intensity_lo,intensity_hi,"));
        assert!(
            lines[2].starts_with("dev,2022,grid,5,0.005,0.02,4,4,1,0,")
                && lines[2].ends_with(",true")
        );
        assert!(
            lines[4].starts_with("test,77,base,5,0.002,0.008,5,5,1,1,"),
            "{csv}"
        );
        assert!(
            lines[5].starts_with("test,77,winner,5,0.005,0.02,5,4,0.8,0,")
                && lines[5].ends_with(",true")
        );
        let snippet = r.toml_snippet().unwrap().unwrap();
        assert!(
            snippet.contains("# On test (seed 77): MAE 0.400 mm at coverage 80.0 %"),
            "{snippet}"
        );
        let svg = r.heatmap_svg(5.0).unwrap();
        assert!(
            svg.contains("test: winner 0.400 mm (80.0 %), base 0.280 mm (100.0 %)"),
            "{svg}"
        );
    }

    #[test]
    fn no_estimates_no_winner_and_bad_grids() {
        let r = scored(&[cell(3.0, 0.1, 0.2, 5, &[])]);
        assert_eq!(r.best, None);
        assert_eq!(r.toml_snippet().unwrap(), None);
        assert!(r.markdown().contains("No cell gave an estimate"));
        let base = outcomes(1, &[]);
        assert!(matches!(
            score(CURVES, &[], ([5.0, 0.1, 0.2], &base), None),
            Err(EvalError::Empty(_))
        ));
        let dup = [
            cell(3.0, 0.1, 0.2, 5, &[0.1]),
            cell(3.0, 0.1, 0.2, 5, &[0.2]),
        ];
        assert!(matches!(
            score(CURVES, &dup, ([5.0, 0.1, 0.2], &base), None),
            Err(EvalError::Duplicate { .. })
        ));
    }

    #[test]
    fn toml_snippet_parses_back_into_a_measure_config() {
        let r = scored(&[cell(3.0, 0.1, 0.3, 4, &[0.1, -0.1, 0.2, 0.0])]);
        let text = r.toml_snippet().unwrap().unwrap();
        assert!(text.starts_with("# Best cell") && text.contains("coverage 100.0 %"));
        let c: MeasureConfig = toml::from_str(&text).unwrap();
        assert_eq!(
            (c.median_size, c.intensity_lo, c.intensity_hi),
            (3, 0.1, 0.3)
        );
        assert_eq!(c.outline, OutlineMode::Curves);
        let path = TunedParams::of(OutlineMode::Path);
        let base = outcomes(2, &[0.1]);
        let r = score(
            path,
            &[TuneCell {
                values: [16.0, 6.0, 0.5],
                outcomes: outcomes(2, &[0.1, 0.1]),
            }],
            ([16.0, 10.0, 0.3], &base),
            None,
        )
        .unwrap();
        let c: MeasureConfig = toml::from_str(&r.toml_snippet().unwrap().unwrap()).unwrap();
        assert_eq!((c.outline_jump_cost, c.outline_min_gain), (6.0, 0.5));
        assert_eq!(c.outline, OutlineMode::Path);
    }

    #[test]
    fn writes_heatmaps_tables_and_toml() {
        let cells = [
            cell(3.0, 0.1, 0.3, 4, &[0.1, 0.1, 0.1, 0.1]),
            cell(3.0, 0.2, 0.3, 4, &[0.3, 0.3]),
            cell(5.0, 0.1, 0.3, 4, &[0.2; 4]),
        ];
        let r = scored(&cells);
        let dir = tempfile::tempdir().unwrap();
        let files = write_tune(dir.path(), &r).unwrap();
        assert_eq!(files.len(), 5);
        let svg = std::fs::read_to_string(dir.path().join("plots/tune-median_size-3.svg")).unwrap();
        assert!(svg.contains("0.100 mm") && svg.contains("cov 50 %"));
        assert!(dir.path().join("plots/tune-median_size-5.svg").is_file());
        let csv = std::fs::read_to_string(dir.path().join("tune.csv")).unwrap();
        assert_eq!(csv.lines().count(), 5);
        assert!(csv.lines().nth(1).unwrap().ends_with(",true"));
        assert!(
            std::fs::read_to_string(dir.path().join("tune.md"))
                .unwrap()
                .contains("**best**")
        );
        assert!(dir.path().join("best.toml").is_file());
    }
}
