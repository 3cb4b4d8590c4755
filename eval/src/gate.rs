//! Regression gate: compares a new `report.json` with a baseline.
//!
//! Renders are deterministic, so the first line is per sequence, in every
//! scenario present in both reports: a violation when a sequence's
//! estimate moves by more than `max_change_mm` (|new − baseline| > X;
//! default [`DEFAULT_MAX_CHANGE_MM`]), when a sequence the baseline
//! estimated has no estimate now (or is missing from the new report), or
//! when a sequence's seed differs (the reports are of different
//! sequences). Sequences estimated now but not in the baseline are listed,
//! not gated. Every sequence whose estimate changed at all is shown in
//! the summary's table.
//!
//! The second line is per scenario: a violation when the MAE rises by
//! more than `max_regression_mm` (new − baseline > X), when the coverage
//! falls (new < baseline, beyond [`COVERAGE_EPSILON`]), or when the baseline
//! had an MAE and the new run has none (no estimate at all). Scenarios only
//! in one report are listed; they fail the gate only with `fail_on_missing`
//! (running a subset of the scenarios against a full baseline is normal).
//!
//! Before anything is rendered, [`check_split`] refuses a baseline whose
//! split or scenario seed differs from the run's in a scenario both hold
//! (or that records none): its figures are of other sequences, and the
//! committed baseline comes from a test split.
//!
//! The gate reads only `scenarios[].name`, `split`, `seed`, `mae_mm`,
//! `coverage` and `per_sequence[].{sequence, seed, estimate_mm}`, so a
//! baseline from an older tool version with other fields still works for
//! [`check`]; one without `per_sequence` is compared per scenario only,
//! with a note to regenerate it.

use std::path::Path;

use serde::Deserialize;

use crate::EvalError;
use crate::split::{Split, SplitSeed};

/// Coverage differences below this count as equal: coverage is a ratio of
/// counts written with 17 digits; this only absorbs float round-off.
pub const COVERAGE_EPSILON: f64 = 1e-9;

/// Default largest move of one sequence's estimate, mm: renders and
/// measurement are deterministic, so any real change of the method moves
/// some estimate by more; this only absorbs float noise across builds.
pub const DEFAULT_MAX_CHANGE_MM: f64 = 0.01;

/// The fields of one scenario the gate compares.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct GateScenario {
    /// Scenario name.
    pub name: String,
    /// The split of the run (`null` in reports of earlier versions).
    #[serde(default)]
    pub split: Option<Split>,
    /// The scenario seed in force (`null` in reports of earlier versions).
    #[serde(default)]
    pub seed: Option<u64>,
    /// MAE, mm (`null` when nothing was estimated).
    pub mae_mm: Option<f64>,
    /// Coverage, 0–1 (`null` for no sequences).
    pub coverage: Option<f64>,
    /// Per-sequence estimates; empty in reports of earlier versions.
    #[serde(default)]
    pub per_sequence: Vec<GateSequence>,
}

/// The fields of one sequence the gate compares.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct GateSequence {
    /// Sequence index within the scenario.
    pub sequence: u32,
    /// Its seed.
    pub seed: u64,
    /// The estimate, mm (`null`: none).
    pub estimate_mm: Option<f64>,
}

/// The part of a report the gate reads.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct GateReport {
    /// Per-scenario figures.
    pub scenarios: Vec<GateScenario>,
}

impl GateReport {
    /// Reads the gate's fields from a `report.json`.
    pub fn load(path: &Path) -> Result<Self, EvalError> {
        let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|source| EvalError::Json {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// Gate settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateOptions {
    /// Largest allowed move of one sequence's estimate, mm.
    pub max_change_mm: f64,
    /// Largest allowed MAE rise, mm.
    pub max_regression_mm: f64,
    /// Whether a baseline scenario missing from the new report fails the gate.
    pub fail_on_missing: bool,
}

impl GateOptions {
    /// Checks that both limits are finite and not negative, naming the
    /// command-line flag of the one that is not.
    pub fn validate(&self) -> Result<(), EvalError> {
        for (flag, v) in [
            ("--max-change-mm", self.max_change_mm),
            ("--max-regression-mm", self.max_regression_mm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EvalError::BadArgument(format!(
                    "{flag} {v}: expected a finite number >= 0"
                )));
            }
        }
        Ok(())
    }
}

/// One broken rule.
#[derive(Debug, Clone, PartialEq)]
pub enum Violation {
    /// A sequence's estimate moved by more than allowed.
    Moved {
        /// Scenario.
        scenario: String,
        /// Sequence index.
        sequence: u32,
        /// Baseline estimate, mm.
        baseline_mm: f64,
        /// New estimate, mm.
        new_mm: f64,
        /// Allowed move, mm.
        allowed_mm: f64,
    },
    /// A sequence the baseline estimated has no estimate now (`new_present`
    /// false: it is not in the new report at all).
    Lost {
        /// Scenario.
        scenario: String,
        /// Sequence index.
        sequence: u32,
        /// Baseline estimate, mm.
        baseline_mm: f64,
        /// Whether the new report holds the sequence.
        new_present: bool,
    },
    /// A sequence has another seed than in the baseline: not the same data.
    Seed {
        /// Scenario.
        scenario: String,
        /// Sequence index.
        sequence: u32,
        /// Baseline seed.
        baseline: u64,
        /// New seed.
        new: u64,
    },
    /// MAE rose by more than allowed.
    Mae {
        /// Scenario.
        scenario: String,
        /// Baseline MAE, mm.
        baseline_mm: f64,
        /// New MAE, mm.
        new_mm: f64,
        /// Allowed rise, mm.
        allowed_mm: f64,
    },
    /// The new run has no estimate where the baseline had an MAE.
    MaeLost {
        /// Scenario.
        scenario: String,
        /// Baseline MAE, mm.
        baseline_mm: f64,
    },
    /// Coverage fell.
    Coverage {
        /// Scenario.
        scenario: String,
        /// Baseline coverage, 0–1.
        baseline: f64,
        /// New coverage, 0–1 (0 when the new report has none).
        new: f64,
    },
    /// A baseline scenario is missing from the new report (only with `fail_on_missing`).
    Missing {
        /// Scenario.
        scenario: String,
    },
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Violation::Moved {
                scenario,
                sequence,
                baseline_mm,
                new_mm,
                allowed_mm,
            } => write!(
                f,
                "{scenario} sequence {sequence}: estimate moved from {baseline_mm:.4} mm to {new_mm:.4} mm ({:+.4} mm, allowed ±{allowed_mm:.4} mm)",
                new_mm - baseline_mm
            ),
            Violation::Lost {
                scenario,
                sequence,
                baseline_mm,
                new_present,
            } => {
                let now = if *new_present {
                    "now none"
                } else {
                    "the sequence is not in the new report"
                };
                write!(
                    f,
                    "{scenario} sequence {sequence}: estimate lost (was {baseline_mm:.4} mm, {now})"
                )
            }
            Violation::Seed {
                scenario,
                sequence,
                baseline,
                new,
            } => write!(
                f,
                "{scenario} sequence {sequence}: seed {new}, the baseline's is {baseline}: the reports are of different sequences"
            ),
            Violation::Mae {
                scenario,
                baseline_mm,
                new_mm,
                allowed_mm,
            } => write!(
                f,
                "{scenario}: MAE rose from {baseline_mm:.4} mm to {new_mm:.4} mm (+{:.4} mm, allowed +{allowed_mm:.4} mm)",
                new_mm - baseline_mm
            ),
            Violation::MaeLost {
                scenario,
                baseline_mm,
            } => {
                write!(
                    f,
                    "{scenario}: MAE was {baseline_mm:.4} mm, now no sequence is estimated"
                )
            }
            Violation::Coverage {
                scenario,
                baseline,
                new,
            } => write!(
                f,
                "{scenario}: coverage fell from {:.1} % to {:.1} %",
                100.0 * baseline,
                100.0 * new
            ),
            Violation::Missing { scenario } => {
                write!(f, "{scenario}: in the baseline but not in the new report")
            }
        }
    }
}

/// A sequence whose estimate changed (any amount, or appeared or vanished).
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    /// Scenario.
    pub scenario: String,
    /// Sequence index.
    pub sequence: u32,
    /// Its seed (the new report's).
    pub seed: u64,
    /// Baseline estimate, mm.
    pub baseline_mm: Option<f64>,
    /// New estimate, mm (`None` also when the sequence is gone).
    pub new_mm: Option<f64>,
    /// Whether the change breaks the gate.
    pub fails: bool,
}

/// The gate's verdict.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GateResult {
    /// Broken rules; empty means the gate passes.
    pub violations: Vec<Violation>,
    /// Every sequence whose estimate changed, in scenario and sequence order.
    pub changes: Vec<Change>,
    /// Scenarios compared per scenario only: the baseline has no
    /// per-sequence estimates (an earlier version's report).
    pub without_sequences: Vec<String>,
    /// Baseline scenarios the new report lacks.
    pub missing_in_new: Vec<String>,
    /// New scenarios the baseline lacks (not gated).
    pub missing_in_baseline: Vec<String>,
    /// Scenarios compared.
    pub compared: Vec<String>,
}

impl GateResult {
    /// Whether the gate passes.
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }

    /// Human-readable summary, one line per finding.
    pub fn summary(&self) -> String {
        let mut out = String::new();
        let verdict = if self.passed() { "PASSED" } else { "FAILED" };
        out.push_str(&format!(
            "regression gate {verdict}: {} scenario(s) compared, {} violation(s)\n",
            self.compared.len(),
            self.violations.len()
        ));
        if !self.changes.is_empty() {
            out.push_str(&self.change_table());
        }
        for v in &self.violations {
            out.push_str(&format!("  violation: {v}\n"));
        }
        for s in &self.without_sequences {
            out.push_str(&format!(
                "  {s}: the baseline has no per-sequence estimates (an earlier version's report): compared per scenario only; regenerate it\n"
            ));
        }
        for s in &self.missing_in_new {
            out.push_str(&format!("  {s}: in the baseline, not in the new report\n"));
        }
        for s in &self.missing_in_baseline {
            out.push_str(&format!("  {s}: new, not in the baseline (not gated)\n"));
        }
        out
    }
}

impl GateResult {
    /// The table of changed sequences, one line each, aligned.
    fn change_table(&self) -> String {
        let mm = |v: Option<f64>| v.map_or_else(|| "–".to_owned(), |v| format!("{v:.4}"));
        let width = self
            .changes
            .iter()
            .map(|c| c.scenario.len())
            .max()
            .unwrap_or(0)
            .max("scenario".len());
        let mut out = format!(
            "  {:<width$}  {:>8}  {:>20}  {:>11}  {:>9}  {:>10}  verdict\n",
            "scenario", "sequence", "seed", "baseline mm", "new mm", "change mm"
        );
        for c in &self.changes {
            let change = match (c.baseline_mm, c.new_mm) {
                (Some(b), Some(n)) => format!("{:+.4}", n - b),
                _ => "–".to_owned(),
            };
            let verdict = match (c.fails, c.baseline_mm, c.new_mm) {
                (true, Some(_), None) => "FAIL (lost)",
                (true, ..) => "FAIL",
                (false, None, Some(_)) => "gained",
                (false, ..) => "within tolerance",
            };
            out.push_str(&format!(
                "  {:<width$}  {:>8}  {:>20}  {:>11}  {:>9}  {:>10}  {verdict}\n",
                c.scenario,
                c.sequence,
                c.seed,
                mm(c.baseline_mm),
                mm(c.new_mm),
                change
            ));
        }
        out
    }
}

/// The per-sequence rules for one scenario present in both reports.
fn check_sequences(
    b: &GateScenario,
    n: &GateScenario,
    options: GateOptions,
    result: &mut GateResult,
) {
    if b.per_sequence.is_empty() {
        result.without_sequences.push(b.name.clone());
        return;
    }
    let scenario = || b.name.clone();
    for bs in &b.per_sequence {
        let ns = n.per_sequence.iter().find(|s| s.sequence == bs.sequence);
        if let Some(ns) = ns.filter(|ns| ns.seed != bs.seed) {
            result.violations.push(Violation::Seed {
                scenario: scenario(),
                sequence: bs.sequence,
                baseline: bs.seed,
                new: ns.seed,
            });
            continue;
        }
        let new_mm = ns.and_then(|s| s.estimate_mm);
        let violation = match (bs.estimate_mm, new_mm) {
            (Some(bm), None) => Some(Violation::Lost {
                scenario: scenario(),
                sequence: bs.sequence,
                baseline_mm: bm,
                new_present: ns.is_some(),
            }),
            // Estimates are finite (outcomes are validated before a report).
            (Some(bm), Some(nm)) if (nm - bm).abs() > options.max_change_mm => {
                Some(Violation::Moved {
                    scenario: scenario(),
                    sequence: bs.sequence,
                    baseline_mm: bm,
                    new_mm: nm,
                    allowed_mm: options.max_change_mm,
                })
            }
            _ => None,
        };
        if bs.estimate_mm != new_mm {
            result.changes.push(Change {
                scenario: scenario(),
                sequence: bs.sequence,
                seed: ns.map_or(bs.seed, |s| s.seed),
                baseline_mm: bs.estimate_mm,
                new_mm,
                fails: violation.is_some(),
            });
        }
        result.violations.extend(violation);
    }
    // Sequences only in the new report: shown when estimated, not gated.
    for ns in &n.per_sequence {
        if ns.estimate_mm.is_some() && !b.per_sequence.iter().any(|s| s.sequence == ns.sequence) {
            result.changes.push(Change {
                scenario: scenario(),
                sequence: ns.sequence,
                seed: ns.seed,
                baseline_mm: None,
                new_mm: ns.estimate_mm,
                fails: false,
            });
        }
    }
}

/// Compares `new` against `baseline` under `options`.
pub fn check(baseline: &GateReport, new: &GateReport, options: GateOptions) -> GateResult {
    let mut result = GateResult::default();
    for b in &baseline.scenarios {
        let Some(n) = new.scenarios.iter().find(|n| n.name == b.name) else {
            result.missing_in_new.push(b.name.clone());
            if options.fail_on_missing {
                result.violations.push(Violation::Missing {
                    scenario: b.name.clone(),
                });
            }
            continue;
        };
        result.compared.push(b.name.clone());
        check_sequences(b, n, options, &mut result);
        match (b.mae_mm, n.mae_mm) {
            (Some(bm), Some(nm)) if nm - bm > options.max_regression_mm => {
                result.violations.push(Violation::Mae {
                    scenario: b.name.clone(),
                    baseline_mm: bm,
                    new_mm: nm,
                    allowed_mm: options.max_regression_mm,
                })
            }
            (Some(bm), None) => result.violations.push(Violation::MaeLost {
                scenario: b.name.clone(),
                baseline_mm: bm,
            }),
            _ => {}
        }
        if let Some(bc) = b.coverage {
            let nc = n.coverage.unwrap_or(0.0);
            if nc < bc - COVERAGE_EPSILON {
                result.violations.push(Violation::Coverage {
                    scenario: b.name.clone(),
                    baseline: bc,
                    new: nc,
                });
            }
        }
    }
    for n in &new.scenarios {
        if !baseline.scenarios.iter().any(|b| b.name == n.name) {
            result.missing_in_baseline.push(n.name.clone());
        }
    }
    result
}

/// Checks that the baseline is of the same split and scenario seed as the
/// run in every scenario both hold (`run`: name, split and seed of each of
/// the run's scenarios); the error ([`EvalError::BadArgument`], exit 2)
/// names the scenario and both, or says the baseline records none.
pub fn check_split(baseline: &GateReport, run: &[(String, SplitSeed)]) -> Result<(), EvalError> {
    for (name, split) in run {
        let Some(b) = baseline.scenarios.iter().find(|b| &b.name == name) else {
            continue;
        };
        match (b.split, b.seed) {
            (Some(bs), Some(seed)) if bs == split.split && seed == split.seed => {}
            (Some(bs), Some(seed)) => {
                return Err(EvalError::BadArgument(format!(
                    "baseline scenario {name:?} is of the {bs} split, seed {seed}; this run is of the {} \
                     split, seed {}: the figures are of other sequences (the committed baseline \
                     comes from `--split test`)",
                    split.split, split.seed
                )));
            }
            _ => {
                return Err(EvalError::BadArgument(format!(
                    "baseline scenario {name:?} records no split and seed (a report of an earlier \
                     version): regenerate it with `tireeye eval --split test`"
                )));
            }
        }
    }
    Ok(())
}

/// Loads both reports and compares them.
pub fn check_files(
    baseline: &Path,
    new: &Path,
    options: GateOptions,
) -> Result<GateResult, EvalError> {
    Ok(check(
        &GateReport::load(baseline)?,
        &GateReport::load(new)?,
        options,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(rows: &[(&str, Option<f64>, Option<f64>)]) -> GateReport {
        GateReport {
            scenarios: rows
                .iter()
                .map(|(n, m, c)| GateScenario {
                    name: (*n).into(),
                    split: None,
                    seed: None,
                    mae_mm: *m,
                    coverage: *c,
                    per_sequence: Vec::new(),
                })
                .collect(),
        }
    }

    /// One scenario `s` with these sequences' estimates (seed = 100 + index).
    fn sequences(estimates: &[Option<f64>]) -> GateReport {
        let per_sequence: Vec<GateSequence> = estimates
            .iter()
            .enumerate()
            .map(|(i, &e)| GateSequence {
                sequence: i as u32,
                seed: 100 + i as u64,
                estimate_mm: e,
            })
            .collect();
        let n = estimates.len() as f64;
        GateReport {
            scenarios: vec![GateScenario {
                name: "s".into(),
                split: None,
                seed: None,
                mae_mm: Some(0.1),
                coverage: Some(estimates.iter().flatten().count() as f64 / n),
                per_sequence,
            }],
        }
    }

    const OPTS: GateOptions = GateOptions {
        max_change_mm: DEFAULT_MAX_CHANGE_MM,
        max_regression_mm: 0.05,
        fail_on_missing: false,
    };

    #[test]
    fn a_sequence_moving_by_0_02_mm_fails_and_one_within_tolerance_passes() {
        let base = sequences(&[Some(6.10), Some(5.90), Some(6.05)]);
        let moved = sequences(&[Some(6.10), Some(5.92), Some(6.05)]);
        let r = check(&base, &moved, OPTS);
        assert!(!r.passed(), "{}", r.summary());
        assert_eq!(r.violations.len(), 1, "{}", r.summary());
        let Violation::Moved {
            sequence, new_mm, ..
        } = &r.violations[0]
        else {
            panic!("{:?}", r.violations)
        };
        assert_eq!((*sequence, *new_mm), (1, 5.92));
        let summary = r.summary();
        assert!(
            summary.contains("FAILED")
                && summary.contains("5.9000")
                && summary.contains("5.9200")
                && summary.contains("+0.0200")
                && summary.contains("FAIL"),
            "{summary}"
        );
        let within = sequences(&[Some(6.10), Some(5.905), Some(6.05)]);
        let r = check(&base, &within, OPTS);
        assert!(r.passed(), "{}", r.summary());
        assert_eq!(r.changes.len(), 1, "the change is shown");
        assert!(r.summary().contains("within tolerance"), "{}", r.summary());
        // A wider tolerance lets the 0.02 mm move pass.
        let wide = GateOptions {
            max_change_mm: 0.05,
            ..OPTS
        };
        assert!(check(&base, &moved, wide).passed());
        assert!(check(&base, &base, OPTS).changes.is_empty());
    }

    #[test]
    fn a_lost_or_missing_sequence_and_another_seed_fail() {
        let base = sequences(&[Some(6.1), Some(5.9), None]);
        // Sequence 1 lost its estimate; sequence 2 gained one (shown only).
        let new = sequences(&[Some(6.1), None, Some(6.0)]);
        let r = check(&base, &new, OPTS);
        assert!(
            r.violations.iter().any(|v| matches!(
                v,
                Violation::Lost {
                    sequence: 1,
                    new_present: true,
                    ..
                }
            )),
            "{}",
            r.summary()
        );
        assert!(r.summary().contains("FAIL (lost)") && r.summary().contains("gained"));
        // Sequence 2 missing from the new report altogether.
        let mut short = sequences(&[Some(6.1), Some(5.9)]);
        short.scenarios[0].coverage = base.scenarios[0].coverage;
        let base2 = sequences(&[Some(6.1), Some(5.9), Some(6.0)]);
        let r = check(&base2, &short, OPTS);
        assert!(
            r.violations.iter().any(|v| matches!(
                v,
                Violation::Lost {
                    sequence: 2,
                    new_present: false,
                    ..
                }
            )),
            "{}",
            r.summary()
        );
        // Another seed: not the same sequence.
        let mut reseeded = base2.clone();
        reseeded.scenarios[0].per_sequence[0].seed = 7;
        let r = check(&base2, &reseeded, OPTS);
        assert!(matches!(r.violations[..], [Violation::Seed { new: 7, .. }]));
    }

    #[test]
    fn a_baseline_without_per_sequence_estimates_is_gated_per_scenario_with_a_note() {
        let base = report(&[("s", Some(0.1), Some(1.0))]);
        let new = sequences(&[Some(6.1), Some(5.9)]);
        let r = check(&base, &new, OPTS);
        assert!(r.passed(), "{}", r.summary());
        assert_eq!(r.without_sequences, vec!["s"]);
        assert!(r.summary().contains("regenerate it"), "{}", r.summary());
    }

    #[test]
    fn a_baseline_of_another_split_or_seed_or_of_none_is_refused() {
        let mut baseline = sequences(&[Some(6.0)]);
        baseline.scenarios[0].split = Some(Split::Test);
        baseline.scenarios[0].seed = Some(77);
        let run = |split, seed| vec![("s".to_owned(), SplitSeed { split, seed })];
        assert!(check_split(&baseline, &run(Split::Test, 77)).is_ok());
        let e = check_split(&baseline, &run(Split::Dev, 2022)).unwrap_err();
        assert!(e.is_bad_input(), "{e}");
        let t = e.to_string();
        assert!(
            t.contains("\"s\" is of the test split, seed 77")
                && t.contains("this run is of the dev split, seed 2022"),
            "{t}"
        );
        let e = check_split(&baseline, &run(Split::Test, 78)).unwrap_err();
        assert!(e.to_string().contains("seed 78"), "{e}");
        // Scenarios only in the run are not checked.
        assert!(
            check_split(
                &baseline,
                &[(
                    "other".to_owned(),
                    SplitSeed {
                        split: Split::Dev,
                        seed: 1
                    }
                )]
            )
            .is_ok()
        );
        // A baseline without a split: regenerate it.
        let old = sequences(&[Some(6.0)]);
        let e = check_split(&old, &run(Split::Test, 77)).unwrap_err();
        assert!(e.to_string().contains("regenerate"), "{e}");
        // The fields are read from report.json.
        let r: GateReport = serde_json::from_str(
            r#"{"scenarios":[{"name":"s","split":"test","seed":77,"mae_mm":0.1,"coverage":1.0}]}"#,
        )
        .unwrap();
        assert_eq!(
            (r.scenarios[0].split, r.scenarios[0].seed),
            (Some(Split::Test), Some(77))
        );
    }

    #[test]
    fn options_name_the_bad_flag() {
        for (opts, flag) in [
            (
                GateOptions {
                    max_change_mm: f64::NAN,
                    ..OPTS
                },
                "--max-change-mm",
            ),
            (
                GateOptions {
                    max_regression_mm: -1.0,
                    ..OPTS
                },
                "--max-regression-mm",
            ),
        ] {
            let e = opts.validate().unwrap_err();
            assert!(e.is_bad_input() && e.to_string().contains(flag), "{e}");
        }
        assert!(OPTS.validate().is_ok());
    }

    #[test]
    fn passes_within_tolerance_and_on_improvement() {
        let base = report(&[
            ("setup-i", Some(0.10), Some(0.9)),
            ("setup-ii", Some(0.3), Some(0.8)),
        ]);
        let new = report(&[
            ("setup-i", Some(0.149), Some(0.9)),
            ("setup-ii", Some(0.1), Some(0.95)),
        ]);
        let r = check(&base, &new, OPTS);
        assert!(r.passed(), "{}", r.summary());
        assert_eq!(r.compared, vec!["setup-i", "setup-ii"]);
    }

    #[test]
    fn mae_rise_names_scenario_and_both_figures() {
        let base = report(&[("setup-i", Some(0.10), Some(0.9))]);
        let new = report(&[("setup-i", Some(0.20), Some(0.9))]);
        let r = check(&base, &new, OPTS);
        assert!(!r.passed());
        let text = r.violations[0].to_string();
        assert!(
            text.contains("setup-i") && text.contains("0.1000") && text.contains("0.2000"),
            "{text}"
        );
    }

    #[test]
    fn coverage_drop_fails() {
        let base = report(&[("setup-iii", Some(0.5), Some(0.95))]);
        let new = report(&[("setup-iii", Some(0.4), Some(0.9))]);
        let r = check(&base, &new, OPTS);
        assert_eq!(
            r.violations,
            vec![Violation::Coverage {
                scenario: "setup-iii".into(),
                baseline: 0.95,
                new: 0.9
            }]
        );
        assert!(r.violations[0].to_string().contains("95.0 %"));
    }

    #[test]
    fn losing_every_estimate_fails_twice() {
        let base = report(&[("s", Some(0.5), Some(0.5))]);
        let new = report(&[("s", None, Some(0.0))]);
        let r = check(&base, &new, OPTS);
        assert_eq!(r.violations.len(), 2);
        assert!(matches!(r.violations[0], Violation::MaeLost { .. }));
    }

    #[test]
    fn missing_scenarios_are_reported() {
        let base = report(&[("a", Some(0.1), Some(1.0)), ("b", Some(0.1), Some(1.0))]);
        let new = report(&[("a", Some(0.1), Some(1.0)), ("c", Some(0.1), Some(1.0))]);
        let r = check(&base, &new, OPTS);
        assert!(r.passed());
        assert_eq!(r.missing_in_new, vec!["b"]);
        assert_eq!(r.missing_in_baseline, vec!["c"]);
        assert!(r.summary().contains("b: in the baseline") && r.summary().contains("c: new"));
        let strict = check(
            &base,
            &new,
            GateOptions {
                fail_on_missing: true,
                ..OPTS
            },
        );
        assert_eq!(
            strict.violations,
            vec![Violation::Missing {
                scenario: "b".into()
            }]
        );
    }

    #[test]
    fn reads_report_json_with_extra_fields() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("report.json");
        std::fs::write(
            &path,
            r#"{"tool":"x","scenarios":[{"name":"setup-i","sequences":3,"mae_mm":0.1,"coverage":1.0,"frame":{}}]}"#,
        )
        .unwrap();
        let r = GateReport::load(&path).unwrap();
        assert_eq!(r.scenarios[0].mae_mm, Some(0.1));
        assert!(r.scenarios[0].per_sequence.is_empty());
        let bad = dir.path().join("bad.json");
        std::fs::write(&bad, "{").unwrap();
        assert!(
            GateReport::load(&bad)
                .unwrap_err()
                .to_string()
                .contains("bad.json")
        );
    }
}
