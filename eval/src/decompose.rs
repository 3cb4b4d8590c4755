//! Error decomposition: where the millimetres are lost.
//!
//! The paper's calibration for one TWI pass is
//! `F(h, dp, r) = h · dp / r`, with `h` the TWI height (nominal 1.6 mm),
//! `dp` the tread-to-floor distance and `r` the TWI's raise of the floor
//! outline, both in px. For a sequence with estimate `E` and true depth `D`,
//! over the `k` passes `i` the method used (estimated `dp̂ᵢ`, `ĥᵢ`; analytic
//! `dpᵢ`, `rᵢ`; true TWI height `hᵢ`; nominal `h₀`), with `mean` over passes:
//!
//! - `A  = mean F(h₀, dp̂ᵢ, ĥᵢ)`: the formula on the estimated pixels — what the
//!   method computes from the frames it chose;
//! - `A' = mean F(hᵢ, dp̂ᵢ, ĥᵢ)`: the same with each TWI's true height;
//! - `C  = mean F(hᵢ, dpᵢ, rᵢ)`: the same on the analytic pixels of the same
//!   frames — what a perfect edge detector would give.
//!
//! Then, with the total error `E − D`:
//!
//! | part | definition | meaning |
//! |---|---|---|
//! | `twi_tolerance_mm` | `A − A'` | assuming 1.6 mm where the TWI is taller (UNECE R30: +0.6/−0 mm) |
//! | `edge_localisation_mm` | `A' − C` | outline positions `dp̂`, `ĥ` against the analytic `dp`, `r` |
//! | `perspective_timing_mm` | `C − D` | the formula itself on perfect pixels: grazing-ray perspective, and a TWI frame chosen off the raise's peak |
//! | `remainder_mm` | `E − A` | what the estimator does beyond the formula on the reported passes (aggregation, filtering, rounding) |
//!
//! With `method = "exact"` the same parts hold with `F` the grazing-ray
//! solution ([`tireeye_measure::exact`]) on the pass's angles instead of
//! Eq. (3) on its pixels ([`crate::ExactAngles`]): `C − D` is then what
//! the exact geometry leaves from perfect pixels (the TWI frame's timing,
//! the calibration's error, the tread radius taken from the ISO size).
//!
//! The four parts add up to `E − D` exactly (a telescoping sum), so their
//! means over a scenario add up to its bias. The pixel errors `dp̂ − dp` and
//! `ĥ − r` are reported as well (mean over passes, px).

use serde::{Deserialize, Serialize};

use crate::metrics::error_stats;
use crate::{SequenceOutcome, TWI_NOMINAL_HEIGHT_MM};

/// The paper's calibration: depth = TWI height · dp / raise.
pub fn twi_formula_mm(twi_height_mm: f64, dp_px: f64, raise_px: f64) -> f64 {
    twi_height_mm * dp_px / raise_px
}

/// The method's depth for one pass with TWI height `twi_mm`, from the
/// analytic (`analytic`) or the estimated values: Eq. (3) on pixels, or the
/// grazing-ray solution on angles where the pass has them (NaN where that
/// has no solution).
fn pass_depth_mm(p: &crate::TwiPass, twi_mm: f64, analytic: bool) -> f64 {
    match (&p.exact, analytic) {
        (Some(e), false) => exact_mm(e.outer_radius_mm, twi_mm, e.floor_rad_est, e.twi_rad_est),
        (Some(e), true) => exact_mm(e.outer_radius_mm, twi_mm, e.floor_rad_true, e.twi_rad_true),
        (None, false) => twi_formula_mm(twi_mm, p.dp_px_est, p.h_twi_px_est),
        (None, true) => twi_formula_mm(twi_mm, p.dp_px_true, p.twi_raise_px_true),
    }
}

fn exact_mm(outer_radius_mm: f64, twi_mm: f64, floor_rad: f64, twi_rad: f64) -> f64 {
    tireeye_measure::exact::solve_iso(outer_radius_mm, twi_mm, floor_rad, twi_rad)
        .map_or(f64::NAN, |s| s.depth_mm)
}

/// One sequence's error split into parts (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Decomposition {
    /// `estimate − truth`, mm.
    pub total_mm: f64,
    /// `A' − C`: outline localisation, mm.
    pub edge_localisation_mm: f64,
    /// `A − A'`: TWI production tolerance, mm.
    pub twi_tolerance_mm: f64,
    /// `C − D`: perspective and timing, mm.
    pub perspective_timing_mm: f64,
    /// `E − A`: the estimator beyond the formula, mm.
    pub remainder_mm: f64,
    /// Mean `dp̂ − dp` over the passes, px.
    pub dp_px_error: f64,
    /// Mean `ĥ − r` over the passes, px.
    pub h_twi_px_error: f64,
    /// The estimate recomputed with the true TWI heights (`A' + E − A`), mm.
    pub estimate_true_twi_mm: f64,
}

impl Decomposition {
    /// Sum of the four parts (equals `total_mm` up to rounding).
    pub fn sum_of_parts_mm(&self) -> f64 {
        self.edge_localisation_mm
            + self.twi_tolerance_mm
            + self.perspective_timing_mm
            + self.remainder_mm
    }
}

/// Decomposes one sequence's error with the nominal TWI height
/// [`TWI_NOMINAL_HEIGHT_MM`]. `None` without an estimate or without passes.
/// Expects a validated outcome (positive raises).
pub fn decompose(outcome: &SequenceOutcome) -> Option<Decomposition> {
    decompose_with(outcome, TWI_NOMINAL_HEIGHT_MM)
}

/// As [`decompose`] with another nominal TWI height (a measure config may set one).
pub fn decompose_with(outcome: &SequenceOutcome, nominal_twi_mm: f64) -> Option<Decomposition> {
    let estimate = outcome.estimate_mm?;
    if outcome.passes.is_empty() {
        return None;
    }
    let k = outcome.passes.len() as f64;
    let mean = |f: &dyn Fn(&crate::TwiPass) -> f64| outcome.passes.iter().map(f).sum::<f64>() / k;
    let a = mean(&|p| pass_depth_mm(p, nominal_twi_mm, false));
    let a_true_h = mean(&|p| pass_depth_mm(p, p.twi_height_true_mm, false));
    let c = mean(&|p| pass_depth_mm(p, p.twi_height_true_mm, true));
    let parts = Decomposition {
        total_mm: estimate - outcome.true_depth_mm,
        edge_localisation_mm: a_true_h - c,
        twi_tolerance_mm: a - a_true_h,
        perspective_timing_mm: c - outcome.true_depth_mm,
        remainder_mm: estimate - a,
        dp_px_error: mean(&|p| p.dp_px_est - p.dp_px_true),
        h_twi_px_error: mean(&|p| p.h_twi_px_est - p.twi_raise_px_true),
        estimate_true_twi_mm: a_true_h + (estimate - a),
    };
    parts.is_finite().then_some(parts)
}

impl Decomposition {
    fn is_finite(&self) -> bool {
        [
            self.total_mm,
            self.edge_localisation_mm,
            self.twi_tolerance_mm,
            self.perspective_timing_mm,
            self.remainder_mm,
            self.dp_px_error,
            self.h_twi_px_error,
            self.estimate_true_twi_mm,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// Mean and mean-absolute of one part over the decomposed sequences.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PartSummary {
    /// Mean signed contribution; the means of the four parts add up to the
    /// mean total (the bias of the decomposed sequences).
    pub mean: Option<f64>,
    /// Mean absolute contribution: how much the part moves single estimates.
    pub mean_abs: Option<f64>,
}

/// Decomposition over a set of sequences.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecompositionSummary {
    /// Sequences that could be decomposed (estimate and passes present).
    pub sequences: usize,
    /// Total error, mm.
    pub total_mm: PartSummary,
    /// Edge localisation, mm.
    pub edge_localisation_mm: PartSummary,
    /// TWI production tolerance, mm.
    pub twi_tolerance_mm: PartSummary,
    /// Perspective and timing, mm.
    pub perspective_timing_mm: PartSummary,
    /// Remainder, mm.
    pub remainder_mm: PartSummary,
    /// `dp̂ − dp`, px.
    pub dp_px_error: PartSummary,
    /// `ĥ − r`, px.
    pub h_twi_px_error: PartSummary,
}

fn part(values: &[f64]) -> PartSummary {
    let s = error_stats(values.len(), values);
    PartSummary {
        mean: s.bias,
        mean_abs: s.mae,
    }
}

/// Summarises the decomposition of `outcomes`.
pub fn summarise<'a>(
    outcomes: impl IntoIterator<Item = &'a SequenceOutcome>,
) -> DecompositionSummary {
    let parts: Vec<Decomposition> = outcomes.into_iter().filter_map(decompose).collect();
    let col = |f: fn(&Decomposition) -> f64| part(&parts.iter().map(f).collect::<Vec<_>>());
    DecompositionSummary {
        sequences: parts.len(),
        total_mm: col(|d| d.total_mm),
        edge_localisation_mm: col(|d| d.edge_localisation_mm),
        twi_tolerance_mm: col(|d| d.twi_tolerance_mm),
        perspective_timing_mm: col(|d| d.perspective_timing_mm),
        remainder_mm: col(|d| d.remainder_mm),
        dp_px_error: col(|d| d.dp_px_error),
        h_twi_px_error: col(|d| d.h_twi_px_error),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TwiPass;
    use crate::outcome::fixtures::sequence;
    use proptest::prelude::*;

    fn pass(dp_est: f64, h_est: f64, dp: f64, r: f64, h: f64) -> TwiPass {
        TwiPass {
            dp_frame: 0,
            twi_frame: 5,
            dp_px_est: dp_est,
            h_twi_px_est: h_est,
            dp_px_true: dp,
            twi_raise_px_true: r,
            twi_height_true_mm: h,
            exact: None,
        }
    }

    #[test]
    fn perfect_pixels_leave_only_perspective() {
        // True depth 7 mm; analytic pixels give 7.5 mm with the true 1.6 mm TWI
        // (the perspective over-read); estimated pixels equal the analytic ones.
        let mut s = sequence("setup-i", 0, 7.0, Some(7.5));
        s.passes = vec![pass(75.0, 16.0, 75.0, 16.0, 1.6)];
        let d = decompose(&s).unwrap();
        assert!((d.perspective_timing_mm - 0.5).abs() < 1e-12);
        assert!(d.edge_localisation_mm.abs() < 1e-12);
        assert!(d.twi_tolerance_mm.abs() < 1e-12);
        assert!(d.remainder_mm.abs() < 1e-12);
    }

    #[test]
    fn exact_angles_leave_no_perspective_part() {
        // 6 mm groove, tread 316.4 mm (ISO 318.4 worn by 2 mm), camera
        // 120 mm above its front: closed-form grazing angles. Perfect
        // angles leave nothing; a 1e-5 rad floor error is edge localisation.
        let (outer, r, d, h) = (318.4_f64, 316.4_f64, 6.0, 1.6);
        let c = r.hypot(120.0);
        let ray = |rho: f64| (r / c).asin() - (rho / c).asin();
        let (floor, twi) = (ray(r - d), ray(r - d + h));
        let mut p = pass(75.0, 16.0, 75.0, 16.0, h);
        p.exact = Some(crate::ExactAngles {
            outer_radius_mm: outer,
            floor_rad_est: floor + 1e-5,
            twi_rad_est: twi,
            floor_rad_true: floor,
            twi_rad_true: twi,
        });
        let est = tireeye_measure::exact::solve_iso(outer, h, floor + 1e-5, twi).unwrap();
        let mut s = sequence("setup-i", 0, d, Some(est.depth_mm));
        s.passes = vec![p];
        let parts = decompose(&s).unwrap();
        assert!(parts.perspective_timing_mm.abs() < 1e-6, "{parts:?}");
        assert!(parts.remainder_mm.abs() < 1e-9 && parts.twi_tolerance_mm.abs() < 1e-9);
        assert!((parts.edge_localisation_mm - (est.depth_mm - d)).abs() < 1e-6);
        assert!(parts.edge_localisation_mm.abs() > 1e-3, "{parts:?}");
    }

    #[test]
    fn tall_twi_shows_as_tolerance() {
        // TWI 2.0 mm tall: raise 20 px for a 60 px dp at 6 mm; the method
        // assumes 1.6 mm and reads 1.6·60/20 = 4.8 mm.
        let mut s = sequence("setup-i", 0, 6.0, Some(4.8));
        s.passes = vec![pass(60.0, 20.0, 60.0, 20.0, 2.0)];
        let d = decompose(&s).unwrap();
        assert!((d.twi_tolerance_mm + 1.2).abs() < 1e-12);
        assert!((d.estimate_true_twi_mm - 6.0).abs() < 1e-12);
        assert!(d.perspective_timing_mm.abs() < 1e-12 && d.edge_localisation_mm.abs() < 1e-12);
    }

    #[test]
    fn edge_error_and_remainder() {
        // Edge detector reads dp 2 px long: 1.6·62/16 = 6.2 vs 1.6·60/16 = 6.0;
        // the estimator reports 6.3 (e.g. averaging in another frame).
        let mut s = sequence("setup-i", 0, 6.0, Some(6.3));
        s.passes = vec![pass(62.0, 16.0, 60.0, 16.0, 1.6)];
        let d = decompose(&s).unwrap();
        assert!((d.edge_localisation_mm - 0.2).abs() < 1e-12);
        assert!((d.remainder_mm - 0.1).abs() < 1e-12);
        assert!((d.dp_px_error - 2.0).abs() < 1e-12 && d.h_twi_px_error.abs() < 1e-12);
    }

    #[test]
    fn nothing_to_decompose() {
        assert!(decompose(&sequence("a", 0, 6.0, None)).is_none());
        let mut s = sequence("a", 0, 6.0, Some(6.0));
        s.passes.clear();
        assert!(decompose(&s).is_none());
    }

    #[test]
    fn summary_means_add_up_to_bias() {
        let mut a = sequence("a", 0, 6.0, Some(6.3));
        a.passes = vec![pass(62.0, 16.0, 60.0, 16.0, 1.7)];
        let mut b = sequence("a", 1, 6.0, Some(5.9));
        b.passes = vec![
            pass(59.0, 16.5, 61.0, 16.0, 1.6),
            pass(60.0, 16.0, 60.0, 15.5, 1.65),
        ];
        let c = sequence("a", 2, 6.0, None);
        let s = summarise([&a, &b, &c]);
        assert_eq!(s.sequences, 2);
        let sum = s.edge_localisation_mm.mean.unwrap()
            + s.twi_tolerance_mm.mean.unwrap()
            + s.perspective_timing_mm.mean.unwrap()
            + s.remainder_mm.mean.unwrap();
        assert!((sum - s.total_mm.mean.unwrap()).abs() < 1e-12);
        assert!((s.total_mm.mean.unwrap() - 0.1).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn parts_add_up(
            truth in 1.0f64..9.0,
            est in 0.5f64..12.0,
            passes in proptest::collection::vec((20.0f64..120.0, 5.0f64..30.0, 20.0f64..120.0, 5.0f64..30.0, 1.6f64..2.2), 1..4),
        ) {
            let mut s = sequence("p", 0, truth, Some(est));
            s.passes = passes.into_iter().map(|(a, b, c, d, h)| pass(a, b, c, d, h)).collect();
            let d = decompose(&s).unwrap();
            prop_assert!((d.sum_of_parts_mm() - d.total_mm).abs() < 1e-9);
            prop_assert!((d.total_mm - (est - truth)).abs() < 1e-12);
            // the tolerance part never over-reads: true heights ≥ nominal
            prop_assert!(d.twi_tolerance_mm <= 1e-12);
        }
    }
}
