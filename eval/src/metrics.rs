//! Error statistics over a set of items (sequences or frames).
//!
//! For `n` items of which `estimated` gave a finite error `e_i` (signed,
//! estimate − truth):
//! - coverage = estimated / n;
//! - MAE = mean |e|, RMSE = √(mean e²), bias = mean e;
//! - sd = sample standard deviation of e (n − 1 in the denominator);
//! - median |e| and P95 |e| by linear interpolation between the closest ranks
//!   (percentile p of sorted x₀…x_{m−1} sits at rank p/100 · (m − 1); numpy's
//!   default, R type 7); max |e|;
//! - limits of agreement (Bland–Altman) = bias ± 1.96 sd;
//! - gross errors = estimates with |e| > [`GROSS_ERROR_MM`] (0.5; the
//!   report's figures are in mm, where an estimate that far off is a wrong
//!   depth rather than an imprecise one).
//!
//! Every figure is `None` where it is undefined: all of them for zero
//! estimates, coverage for n = 0, sd and the limits for fewer than two
//! estimates. Nothing is ever NaN, so JSON holds `null`, never `NaN`.

use serde::{Deserialize, Serialize};

/// Normal quantile for 95 % limits of agreement (Bland & Altman 1986).
pub const LOA_Z: f64 = 1.96;

/// Percentile reported as "P95".
pub const P95: f64 = 95.0;

/// |error| beyond which an estimate counts as a gross error, mm.
pub const GROSS_ERROR_MM: f64 = 0.5;

/// Statistics of one set of signed errors, in the errors' unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Items in the set (estimated or not).
    pub n: usize,
    /// Items with an error (an estimate).
    pub estimated: usize,
    /// estimated / n; `None` for an empty set.
    pub coverage: Option<f64>,
    /// Mean absolute error.
    pub mae: Option<f64>,
    /// Root mean square error.
    pub rmse: Option<f64>,
    /// Mean signed error.
    pub bias: Option<f64>,
    /// Sample standard deviation of the signed error.
    pub sd: Option<f64>,
    /// Median absolute error.
    pub median_abs: Option<f64>,
    /// 95th percentile of the absolute error.
    pub p95_abs: Option<f64>,
    /// Largest absolute error.
    pub max_abs: Option<f64>,
    /// Lower limit of agreement, bias − 1.96 sd.
    pub loa_low: Option<f64>,
    /// Upper limit of agreement, bias + 1.96 sd.
    pub loa_high: Option<f64>,
    /// Estimates with |e| > [`GROSS_ERROR_MM`].
    #[serde(default)]
    pub gross: usize,
}

/// Percentile `p` (0–100) of `sorted` (ascending, finite) by linear
/// interpolation between closest ranks; `None` when empty.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let rank = (p.clamp(0.0, 100.0) / 100.0) * last as f64;
    let lo = rank.floor() as usize;
    let hi = rank.ceil() as usize;
    let frac = rank - lo as f64;
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * frac)
}

/// Median of `values` (sorted in place); `None` when empty.
pub fn median(values: &mut [f64]) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    percentile_sorted(values, 50.0)
}

/// Statistics of `errors` (the finite signed errors of the estimated items)
/// out of `n` items. Non-finite errors are not counted as estimated.
pub fn error_stats(n: usize, errors: &[f64]) -> ErrorStats {
    let errors: Vec<f64> = errors.iter().copied().filter(|e| e.is_finite()).collect();
    let m = errors.len();
    let coverage = (n > 0).then(|| m as f64 / n as f64);
    if m == 0 {
        return ErrorStats {
            n,
            estimated: 0,
            coverage,
            mae: None,
            rmse: None,
            bias: None,
            sd: None,
            median_abs: None,
            p95_abs: None,
            max_abs: None,
            loa_low: None,
            loa_high: None,
            gross: 0,
        };
    }
    let mf = m as f64;
    let bias = errors.iter().sum::<f64>() / mf;
    let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let mae = abs.iter().sum::<f64>() / mf;
    let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / mf).sqrt();
    let sd = (m >= 2).then(|| {
        let ss: f64 = errors.iter().map(|e| (e - bias).powi(2)).sum();
        (ss / (mf - 1.0)).sqrt()
    });
    ErrorStats {
        n: n.max(m),
        estimated: m,
        coverage: coverage.map(|c| c.min(1.0)),
        mae: Some(mae),
        rmse: Some(rmse),
        bias: Some(bias),
        sd,
        median_abs: percentile_sorted(&abs, 50.0),
        p95_abs: percentile_sorted(&abs, P95),
        max_abs: abs.last().copied(),
        loa_low: sd.map(|s| bias - LOA_Z * s),
        loa_high: sd.map(|s| bias + LOA_Z * s),
        gross: abs.iter().filter(|e| **e > GROSS_ERROR_MM).count(),
    }
}

/// Sequence-level statistics: error = estimate − true depth, mm.
pub fn sequence_stats<'a>(
    outcomes: impl IntoIterator<Item = &'a crate::SequenceOutcome>,
) -> ErrorStats {
    let mut n = 0;
    let mut errors = Vec::new();
    for o in outcomes {
        n += 1;
        errors.extend(o.error_mm());
    }
    error_stats(n, &errors)
}

/// Frame-level statistics in mm and in px: (mm, px). A frame counts as
/// estimated when measure flagged it valid and gave a `dp_px`; its error is
/// `dp_px_est − dp_px_true`, in mm at the frame's scale
/// ([`crate::SequenceOutcome::frame_errors`]).
pub fn frame_stats<'a>(
    outcomes: impl IntoIterator<Item = &'a crate::SequenceOutcome>,
) -> (ErrorStats, ErrorStats) {
    let mut n = 0;
    let mut mm = Vec::new();
    let mut px = Vec::new();
    for o in outcomes {
        n += o.frames.len();
        for (e_mm, e_px) in o.frame_errors() {
            mm.extend(e_mm);
            px.push(e_px);
        }
    }
    (error_stats(n, &mm), error_stats(n, &px))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: Option<f64>, b: f64) -> bool {
        a.is_some_and(|a| (a - b).abs() <= 1e-9 * (1.0 + b.abs()))
    }

    #[test]
    fn exact_small_case() {
        // errors −1, 0, 2, 3 out of 5 items
        let s = error_stats(5, &[2.0, -1.0, 3.0, 0.0]);
        assert_eq!((s.n, s.estimated), (5, 4));
        assert!(close(s.coverage, 0.8));
        assert!(close(s.mae, 1.5));
        assert!(close(s.bias, 1.0));
        assert!(close(s.rmse, (14.0f64 / 4.0).sqrt()));
        // abs sorted 0,1,2,3: median 1.5, P95 at rank 2.85 → 2.85, max 3
        assert!(close(s.median_abs, 1.5));
        assert!(close(s.p95_abs, 2.85));
        assert!(close(s.max_abs, 3.0));
        // sample sd of −1,0,2,3: mean 1, ss = 4+1+1+4 = 10, /3
        let sd = (10.0f64 / 3.0).sqrt();
        assert!(close(s.sd, sd));
        assert!(close(s.loa_low, 1.0 - 1.96 * sd));
        assert!(close(s.loa_high, 1.0 + 1.96 * sd));
    }

    #[test]
    fn empty_and_zero_coverage_are_none_not_nan() {
        let empty = error_stats(0, &[]);
        assert_eq!(empty.coverage, None);
        assert_eq!(empty.mae, None);
        let none = error_stats(3, &[f64::NAN]);
        assert_eq!(none.estimated, 0);
        assert_eq!(none.coverage, Some(0.0));
        assert_eq!(
            (none.mae, none.rmse, none.bias, none.p95_abs),
            (None, None, None, None)
        );
        let json = serde_json::to_string(&none).unwrap();
        assert!(
            !json.contains("NaN") && json.contains("\"mae\":null"),
            "{json}"
        );
    }

    #[test]
    fn gross_errors_count_estimates_beyond_half_a_millimetre() {
        // 0.5 itself is not gross; the sign does not matter; a missing
        // estimate (NaN) is not an estimate and so not a gross error.
        let s = error_stats(7, &[0.5, -0.5, 0.51, -0.7, 0.1, 3.0, f64::NAN]);
        assert_eq!((s.estimated, s.gross), (6, 3));
        assert_eq!(error_stats(4, &[]).gross, 0);
        use crate::outcome::fixtures::sequence;
        let seqs = [
            sequence("a", 0, 6.0, Some(6.6)),
            sequence("a", 1, 6.0, Some(5.45)),
            sequence("a", 2, 6.0, Some(6.4)),
            sequence("a", 3, 6.0, None),
        ];
        assert_eq!(sequence_stats(&seqs).gross, 2);
    }

    #[test]
    fn single_estimate_has_no_spread() {
        let s = error_stats(1, &[-0.5]);
        assert!(close(s.mae, 0.5) && close(s.bias, -0.5) && close(s.p95_abs, 0.5));
        assert_eq!((s.sd, s.loa_low, s.loa_high), (None, None, None));
    }

    #[test]
    fn sequence_and_frame_stats_over_fixtures() {
        use crate::outcome::fixtures::sequence;
        let seqs = [
            sequence("a", 0, 6.0, Some(6.5)),
            sequence("a", 1, 6.0, Some(5.75)),
            sequence("a", 2, 6.0, None),
        ];
        let s = sequence_stats(&seqs);
        assert_eq!((s.n, s.estimated), (3, 2));
        assert!(close(s.mae, 0.375) && close(s.bias, 0.125));
        let (mm, px) = frame_stats(&seqs);
        assert_eq!((mm.n, mm.estimated, px.estimated), (30, 18, 18));
        // px errors: frames 0..8 of two sequences, +1 (even) / −0.5 (odd): 5×+1, 4×−0.5 each
        assert!(close(px.bias, (5.0 - 2.0) / 9.0));
        assert!(close(px.max_abs, 1.0));
        // mm scale 6 mm / 100 px
        assert!(close(mm.max_abs, 0.06));
    }

    /// Deliberately naive reference: percentiles by explicit rank formula on
    /// a freshly sorted copy, sums by index loops.
    fn naive(n: usize, errors: &[f64]) -> (f64, f64, f64, f64, f64, f64, f64) {
        let m = errors.len();
        let mut abs = Vec::new();
        for e in errors {
            abs.push(if *e < 0.0 { -*e } else { *e });
        }
        for i in 0..abs.len() {
            for j in 0..abs.len() - 1 - i {
                if abs[j] > abs[j + 1] {
                    abs.swap(j, j + 1);
                }
            }
        }
        let pct = |p: f64| {
            let r = p * (m - 1) as f64;
            let i = r as usize;
            if i + 1 < m {
                abs[i] * (1.0 - (r - i as f64)) + abs[i + 1] * (r - i as f64)
            } else {
                abs[i]
            }
        };
        let mut sum = 0.0;
        let mut sum_abs = 0.0;
        let mut sum_sq = 0.0;
        for i in 0..m {
            sum += errors[i];
            sum_abs += abs[i];
            sum_sq += errors[i] * errors[i];
        }
        (
            m as f64 / n as f64,
            sum_abs / m as f64,
            (sum_sq / m as f64).sqrt(),
            sum / m as f64,
            pct(0.5),
            pct(0.95),
            abs[m - 1],
        )
    }

    proptest! {
        #[test]
        fn matches_naive_reference(errors in proptest::collection::vec(-10.0f64..10.0, 1..60), missing in 0usize..20) {
            let n = errors.len() + missing;
            let s = error_stats(n, &errors);
            let (cov, mae, rmse, bias, med, p95, max) = naive(n, &errors);
            prop_assert!(close(s.coverage, cov));
            prop_assert!(close(s.mae, mae));
            prop_assert!(close(s.rmse, rmse));
            prop_assert!(close(s.bias, bias));
            prop_assert!(close(s.median_abs, med));
            prop_assert!(close(s.p95_abs, p95));
            prop_assert!(close(s.max_abs, max));
            prop_assert_eq!(s.gross, errors.iter().filter(|e| e.abs() > GROSS_ERROR_MM).count());
            prop_assert!(s.median_abs <= s.p95_abs && s.p95_abs <= s.max_abs);
            prop_assert!(s.mae <= s.rmse.map(|r| r + 1e-12));
        }

        #[test]
        fn loa_brackets_bias_symmetrically(errors in proptest::collection::vec(-5.0f64..5.0, 2..40)) {
            let s = error_stats(errors.len(), &errors);
            let (lo, hi, b) = (s.loa_low.unwrap(), s.loa_high.unwrap(), s.bias.unwrap());
            prop_assert!(lo <= b && b <= hi);
            prop_assert!(((hi - b) - (b - lo)).abs() < 1e-9);
        }
    }
}
