//! Regression gate: compares a new `report.json` with a baseline.
//!
//! Rule, per scenario present in both: a violation when the MAE rises by
//! more than `max_regression_mm` (new − baseline > X), when the coverage
//! falls (new < baseline, beyond [`COVERAGE_EPSILON`]), or when the baseline
//! had an MAE and the new run has none (no estimate at all). Scenarios only
//! in one report are listed; they fail the gate only with `fail_on_missing`
//! (running a subset of the scenarios against a full baseline is normal).
//!
//! The gate reads only `scenarios[].name`, `mae_mm` and `coverage`, so a
//! baseline from an older tool version with other fields still works.

use std::path::Path;

use serde::Deserialize;

use crate::EvalError;

/// Coverage differences below this count as equal: coverage is a ratio of
/// counts written with 17 digits; this only absorbs float round-off.
pub const COVERAGE_EPSILON: f64 = 1e-9;

/// The fields of one scenario the gate compares.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct GateScenario {
    /// Scenario name.
    pub name: String,
    /// MAE, mm (`null` when nothing was estimated).
    pub mae_mm: Option<f64>,
    /// Coverage, 0–1 (`null` for no sequences).
    pub coverage: Option<f64>,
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
    /// Largest allowed MAE rise, mm.
    pub max_regression_mm: f64,
    /// Whether a baseline scenario missing from the new report fails the gate.
    pub fail_on_missing: bool,
}

/// One broken rule.
#[derive(Debug, Clone, PartialEq)]
pub enum Violation {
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

/// The gate's verdict.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GateResult {
    /// Broken rules; empty means the gate passes.
    pub violations: Vec<Violation>,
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
        for v in &self.violations {
            out.push_str(&format!("  violation: {v}\n"));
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
                    mae_mm: *m,
                    coverage: *c,
                })
                .collect(),
        }
    }

    const OPTS: GateOptions = GateOptions {
        max_regression_mm: 0.05,
        fail_on_missing: false,
    };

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
