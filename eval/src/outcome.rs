//! The contract between the run (sim's truth joined with measure's results)
//! and the scoring: plain structs that the `tireeye eval` adapter fills, one
//! [`SequenceOutcome`] per rendered sequence.
//!
//! Conventions:
//! - The depth error of a sequence is `estimate_mm − true_depth_mm`: positive
//!   means the method over-reads, as the paper's positive outliers.
//! - `true_depth_mm` is the geometry's (the groove the method looks at), never
//!   the paper's formula applied to analytic pixels.
//! - Pixel quantities follow DESIGN.md: `dp_px` is the vertical distance in
//!   the image between the tread line and the groove floor outline;
//!   `h_twi_px` (estimated) and `twi_raise_px` (analytic) are how far a TWI
//!   raises the floor outline at the frame chosen as the TWI frame.
//! - A frame or sequence counts as *estimated* when it has a finite estimate
//!   (and, for frames, the measurement flagged it valid); coverage is
//!   estimated / all.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::EvalError;

/// Nominal TWI height the paper's calibration uses: d = 1.6 mm · dp / (dp − dp_min)
/// (UNECE R30 legal minimum; the production tolerance is +0.6/−0 mm).
pub const TWI_NOMINAL_HEIGHT_MM: f64 = 1.6;

/// One rendered and measured sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceOutcome {
    /// Scenario name (the scenario file's stem, e.g. `setup-i`, `sweep-depth`).
    pub scenario: String,
    /// Sweep cell label (e.g. `depth_mm=3.2`) or `None` outside sweeps.
    pub cell: Option<String>,
    /// Sequence index within the scenario (`sequences/NNNN`).
    pub sequence: u32,
    /// The sequence's seed, so the case can be re-rendered alone.
    pub seed: u64,
    /// Scalar parameters of the sequence: the sweep variables and the drawn
    /// conditions worth plotting against (`depth_mm`, `sun_elevation_deg`,
    /// `speed_kmh`, `camera_height_mm`, …). Units in the key names.
    pub params: BTreeMap<String, f64>,
    /// True tread depth of the measured groove, mm (from the geometry).
    pub true_depth_mm: f64,
    /// The method's estimate, mm; `None` when it gave none.
    pub estimate_mm: Option<f64>,
    /// The paper's Eq. (3) on the same accepted passes, mm (measure's
    /// `depth_paper_mm`; equal to `estimate_mm` with `method = "paper"`).
    /// `None` in results without it.
    #[serde(default)]
    pub paper_estimate_mm: Option<f64>,
    /// Why there is no estimate (or a warning beside one), from measure.
    pub reason: Option<String>,
    /// Whether the estimate is measure's reading at or below the legal
    /// limit (the TWI flush with the tread; `at_legal_limit` in
    /// results.json). Scored like any estimate.
    #[serde(default)]
    pub at_legal_limit: bool,
    /// True heights of every TWI on the tire, mm (truth.json).
    pub twi_heights_true_mm: Vec<f64>,
    /// The TWI passes the estimate was computed from, with the analytic
    /// values of the same frames; empty when there is no estimate. Feeds the
    /// error decomposition ([`crate::decompose`]).
    pub passes: Vec<TwiPass>,
    /// Every frame of the sequence.
    pub frames: Vec<FrameOutcome>,
}

/// One TWI pass the method used: the frames it chose and their pixel values,
/// estimated (measure's results) and analytic (sim's frames.jsonl).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TwiPass {
    /// Frame whose `dp_px` was taken as the full groove depth.
    pub dp_frame: u32,
    /// Frame at which the TWI raise was taken (the `dp` minimum).
    pub twi_frame: u32,
    /// Estimated tread-to-floor distance at `dp_frame`, px.
    pub dp_px_est: f64,
    /// Estimated TWI raise (dp − dp_min), px.
    pub h_twi_px_est: f64,
    /// Analytic tread-to-floor distance at `dp_frame`, px.
    pub dp_px_true: f64,
    /// Analytic floor raise by the TWI at `twi_frame`, px.
    pub twi_raise_px_true: f64,
    /// True height of the TWI that caused this pass, mm.
    pub twi_height_true_mm: f64,
    /// With `method = "exact"`: the grazing-ray angles of the same frames
    /// (estimated and analytic), so the decomposition applies the exact
    /// solution instead of Eq. (3); `None` for the paper's method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exact: Option<ExactAngles>,
}

/// A pass's grazing-ray angles for `method = "exact"`, radians, from the
/// sequence's `calibration.json` (the intrinsics the method used).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExactAngles {
    /// The tire's ISO outer radius, mm.
    pub outer_radius_mm: f64,
    /// Estimated tread → floor angle: median over the adjacent frames.
    pub floor_rad_est: f64,
    /// Estimated tread → TWI-top angle at `twi_frame`.
    pub twi_rad_est: f64,
    /// Analytic tread → floor angle: mean over the adjacent frames.
    pub floor_rad_true: f64,
    /// Analytic tread → raised-floor angle at `twi_frame`.
    pub twi_rad_true: f64,
}

/// A perceived floor further than this from the rubber's counts as occluded, px
/// (the truth's own in-view threshold).
pub const OCCLUSION_PX: f64 = 1e-3;

/// One frame of a sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameOutcome {
    /// Frame index within the sequence.
    pub index: u32,
    /// Measured tread-to-floor distance, px; `None` when not measured.
    pub dp_px_est: Option<f64>,
    /// Analytic tread-to-floor distance, px.
    pub dp_px_true: f64,
    /// Whether measure flagged the frame valid.
    pub valid: bool,
    /// Whether a TWI is in view (truth flag); such frames have a raised floor.
    pub twi_in_view: bool,
    /// What a perfect edge detector sees (mud, snow or a stone raising the
    /// visible floor), px; `None` in datasets without it (then `dp_px_true`).
    #[serde(default)]
    pub dp_px_perceived: Option<f64>,
    /// Image scale at the groove, mm per px, to express the frame's `dp`
    /// error in mm. `None`: eval uses the sequence's scale, true depth over
    /// the median analytic `dp_px` of the frames without a TWI in view.
    pub mm_per_px: Option<f64>,
}

impl SequenceOutcome {
    /// Signed depth error `estimate − truth`, mm; `None` without an estimate.
    pub fn error_mm(&self) -> Option<f64> {
        self.estimate_mm.map(|e| e - self.true_depth_mm)
    }

    /// Checks that every value can be scored: finite numbers, positive depth
    /// and pixel distances where the formula divides by them. Names the
    /// field and value on failure.
    pub fn validate(&self) -> Result<(), EvalError> {
        let bad = |field: String, value: f64, expected: &'static str| EvalError::InvalidOutcome {
            scenario: self.scenario.clone(),
            sequence: self.sequence,
            field,
            value: value.to_string(),
            expected,
        };
        let positive = |field: String, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, v, "a finite number > 0"))
            }
        };
        let finite = |field: String, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(field, v, "a finite number"))
            }
        };
        positive("true_depth_mm".into(), self.true_depth_mm)?;
        if let Some(e) = self.estimate_mm {
            finite("estimate_mm".into(), e)?;
        }
        for (key, v) in &self.params {
            finite(format!("params.{key}"), *v)?;
        }
        for (i, h) in self.twi_heights_true_mm.iter().enumerate() {
            positive(format!("twi_heights_true_mm[{i}]"), *h)?;
        }
        for (i, p) in self.passes.iter().enumerate() {
            finite(format!("passes[{i}].dp_px_est"), p.dp_px_est)?;
            positive(format!("passes[{i}].h_twi_px_est"), p.h_twi_px_est)?;
            finite(format!("passes[{i}].dp_px_true"), p.dp_px_true)?;
            positive(
                format!("passes[{i}].twi_raise_px_true"),
                p.twi_raise_px_true,
            )?;
            positive(
                format!("passes[{i}].twi_height_true_mm"),
                p.twi_height_true_mm,
            )?;
        }
        for f in &self.frames {
            let i = f.index;
            finite(format!("frames[{i}].dp_px_true"), f.dp_px_true)?;
            if let Some(v) = f.dp_px_est {
                finite(format!("frames[{i}].dp_px_est"), v)?;
            }
            if let Some(s) = f.mm_per_px {
                positive(format!("frames[{i}].mm_per_px"), s)?;
            }
        }
        Ok(())
    }

    /// The sequence's default image scale at the groove, mm/px: true depth
    /// over the median analytic `dp_px` of frames without a TWI in view (all
    /// frames if every frame has one). `None` without usable frames.
    pub fn scale_mm_per_px(&self) -> Option<f64> {
        let pick = |twi_allowed: bool| -> Vec<f64> {
            self.frames
                .iter()
                .filter(|f| twi_allowed || !f.twi_in_view)
                .map(|f| f.dp_px_true)
                .filter(|v| v.is_finite() && *v > 0.0)
                .collect()
        };
        let mut dp = pick(false);
        if dp.is_empty() {
            dp = pick(true);
        }
        let median = crate::metrics::median(&mut dp)?;
        Some(self.true_depth_mm / median)
    }

    /// Per-frame errors of the frames that count as estimated: `(error_mm,
    /// error_px)` with `error_px = dp_px_est − dp_px_true` and `error_mm` its
    /// value at the frame's (or the sequence's) scale. Frames without any
    /// scale contribute no mm error.
    pub fn frame_errors(&self) -> Vec<(Option<f64>, f64)> {
        let scale = self.scale_mm_per_px();
        self.frames
            .iter()
            .filter(|f| f.valid)
            .filter_map(|f| {
                let est = f.dp_px_est?;
                let e_px = est - f.dp_px_true;
                Some((f.mm_per_px.or(scale).map(|s| s * e_px), e_px))
            })
            .collect()
    }

    /// `(frames whose visible floor is not the rubber's, dp error in px
    /// against what is visible for each estimated frame)`: separates the
    /// detector's error from occlusion by dirt (DESIGN: perceived-outline truth).
    pub fn perceived_errors(&self) -> (usize, Vec<f64>) {
        let seen = |f: &FrameOutcome| f.dp_px_perceived.unwrap_or(f.dp_px_true);
        let occluded = self
            .frames
            .iter()
            .filter(|f| (seen(f) - f.dp_px_true).abs() > OCCLUSION_PX)
            .count();
        let errors = self
            .frames
            .iter()
            .filter(|f| f.valid)
            .filter_map(|f| Some(f.dp_px_est? - seen(f)))
            .collect();
        (occluded, errors)
    }

    /// Whether a frame counts as estimated (valid and measured).
    pub fn frame_is_estimated(frame: &FrameOutcome) -> bool {
        frame.valid && frame.dp_px_est.is_some()
    }
}

#[cfg(test)]
pub(crate) mod fixtures {
    //! Small hand-made outcomes for the tests of every module.
    use super::*;

    /// A sequence whose pixels follow the formula exactly: `passes` is one
    /// pass at the nominal TWI height whose estimate equals `estimate`.
    pub fn sequence(
        scenario: &str,
        sequence: u32,
        truth: f64,
        estimate: Option<f64>,
    ) -> SequenceOutcome {
        let dp_true = 100.0;
        let raise_true = dp_true * TWI_NOMINAL_HEIGHT_MM / truth;
        let passes = match estimate {
            Some(e) => vec![TwiPass {
                dp_frame: 3,
                twi_frame: 7,
                dp_px_est: dp_true,
                h_twi_px_est: dp_true * TWI_NOMINAL_HEIGHT_MM / e,
                dp_px_true: dp_true,
                twi_raise_px_true: raise_true,
                twi_height_true_mm: TWI_NOMINAL_HEIGHT_MM,
                exact: None,
            }],
            None => vec![],
        };
        let frames = (0..10)
            .map(|i| FrameOutcome {
                index: i,
                dp_px_est: estimate.map(|_| dp_true + if i % 2 == 0 { 1.0 } else { -0.5 }),
                dp_px_true: dp_true,
                valid: estimate.is_some() && i != 9,
                twi_in_view: i == 7,
                dp_px_perceived: (i == 3).then_some(dp_true - 4.0),
                mm_per_px: None,
            })
            .collect();
        SequenceOutcome {
            scenario: scenario.to_owned(),
            cell: None,
            sequence,
            seed: 1000 + u64::from(sequence),
            params: BTreeMap::from([("depth_mm".to_owned(), truth)]),
            true_depth_mm: truth,
            estimate_mm: estimate,
            paper_estimate_mm: estimate,
            reason: if estimate.is_none() {
                Some("no TWI found".to_owned())
            } else {
                None
            },
            at_legal_limit: false,
            twi_heights_true_mm: vec![TWI_NOMINAL_HEIGHT_MM; 6],
            passes,
            frames,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::sequence;
    use super::*;

    #[test]
    fn perceived_errors_count_occluded_frames_and_score_against_what_is_visible() {
        // Frame 3's visible floor is 4 px above the rubber's (mud); its
        // estimate reads −0.5 px against the rubber, +3.5 against the mud.
        let s = sequence("setup-iii", 0, 6.0, Some(6.0));
        let (occluded, e) = s.perceived_errors();
        assert_eq!(occluded, 1);
        assert_eq!(e.len(), 9, "frame 9 is invalid");
        assert_eq!(e[3], 3.5);
        assert_eq!(e[2], 1.0);
        // Against the rubber the same frame is −0.5.
        assert_eq!(s.frame_errors()[3].1, -0.5);
        // No estimate: occlusion still counted, nothing scored.
        let none = sequence("setup-iii", 1, 6.0, None);
        assert_eq!(none.perceived_errors(), (1, vec![]));
    }

    #[test]
    fn error_sign_is_estimate_minus_truth() {
        let s = sequence("setup-i", 0, 6.0, Some(6.25));
        assert!((s.error_mm().unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(sequence("setup-i", 1, 6.0, None).error_mm(), None);
    }

    #[test]
    fn validate_names_field_and_value() {
        let mut s = sequence("setup-ii", 4, 3.2, Some(3.0));
        s.validate().unwrap();
        s.passes[0].h_twi_px_est = 0.0;
        let msg = s.validate().unwrap_err().to_string();
        assert!(
            msg.contains("setup-ii") && msg.contains("sequence 4"),
            "{msg}"
        );
        assert!(
            msg.contains("passes[0].h_twi_px_est") && msg.contains("= 0"),
            "{msg}"
        );
        let mut s = sequence("setup-ii", 4, 3.2, Some(f64::NAN));
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("estimate_mm")
        );
        s.estimate_mm = Some(3.0);
        s.true_depth_mm = -1.0;
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("true_depth_mm")
        );
    }

    #[test]
    fn frame_errors_use_sequence_scale_and_skip_invalid() {
        let s = sequence("setup-i", 0, 5.0, Some(5.0));
        // dp_true = 100 px everywhere, depth 5 mm: 0.05 mm/px.
        assert!((s.scale_mm_per_px().unwrap() - 0.05).abs() < 1e-12);
        let errs = s.frame_errors();
        assert_eq!(errs.len(), 9, "frame 9 is invalid");
        assert!((errs[0].1 - 1.0).abs() < 1e-12);
        assert!((errs[0].0.unwrap() - 0.05).abs() < 1e-12);
        assert!((errs[1].0.unwrap() + 0.025).abs() < 1e-12);
    }

    #[test]
    fn frame_scale_overrides_sequence_scale() {
        let mut s = sequence("setup-i", 0, 5.0, Some(5.0));
        s.frames[0].mm_per_px = Some(0.1);
        assert!((s.frame_errors()[0].0.unwrap() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn json_round_trip() {
        let s = sequence("setup-iii", 2, 5.0, Some(5.3));
        let text = serde_json::to_string(&s).unwrap();
        let back: SequenceOutcome = serde_json::from_str(&text).unwrap();
        assert_eq!(back, s);
    }
}
