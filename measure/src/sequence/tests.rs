use super::*;
use proptest::prelude::*;

proptest! {
    /// Equal weights: the plain median; integer weights: the median of
    /// each value repeated that many times.
    #[test]
    fn weighted_median_is_the_median_of_repeated_values(
        pairs in proptest::collection::vec((-50i32..50, 1usize..5), 1..12)
    ) {
        let mut plain: Vec<f64> = pairs.iter().map(|p| f64::from(p.0)).collect();
        let mut equal: Vec<(f64, f64)> = plain.iter().map(|&v| (v, 1.0)).collect();
        prop_assert_eq!(weighted_median(&mut equal), median(&mut plain));
        let mut repeated: Vec<f64> = pairs
            .iter()
            .flat_map(|&(v, w)| std::iter::repeat_n(f64::from(v), w))
            .collect();
        let mut weighted: Vec<(f64, f64)> =
            pairs.iter().map(|&(v, w)| (f64::from(v), w as f64)).collect();
        prop_assert_eq!(weighted_median(&mut weighted), median(&mut repeated));
    }
}

#[test]
fn weighted_median_of_nothing() {
    assert_eq!(weighted_median(&mut []), None);
}

fn pass_with_share(share: f64) -> PassEstimate {
    PassEstimate {
        frames: vec![0],
        adjacent_frames: vec![],
        dp_min_px: 40.0 * (1.0 - share),
        dp_px: Some(40.0),
        h_twi_px: Some(40.0 * share),
        dp_noise_px: None,
        depth_mm: Some(1.6 / share),
        depth_paper_mm: Some(1.6 / share),
        camera_distance_mm: None,
        twi_flush: false,
        accepted: true,
        reason: None,
    }
}

#[test]
fn passes_that_saw_a_ramp_or_a_misread_are_rejected() {
    // Two passes agree on the TWI's top (0.27, 0.26 of dp); one caught a
    // ramp (0.2), one is a misread (0.6), one was rejected before.
    let mut passes: Vec<PassEstimate> = [0.27, 0.2, 0.6, 0.26]
        .into_iter()
        .map(pass_with_share)
        .collect();
    let mut cut = pass_with_share(0.9);
    cut.accepted = false;
    cut.reason = Some(SequenceReason::TwiCutOff);
    passes.push(cut);
    reject_disagreeing(&mut passes, 0.1);
    let reasons: Vec<Option<SequenceReason>> = passes.iter().map(|p| p.reason).collect();
    assert_eq!(
        reasons,
        vec![
            None,
            Some(SequenceReason::PartialView),
            Some(SequenceReason::Uncorroborated),
            None,
            Some(SequenceReason::TwiCutOff),
        ]
    );
    assert_eq!(
        passes.iter().map(|p| p.accepted).collect::<Vec<_>>(),
        vec![true, false, false, true, false]
    );
}

#[test]
fn passes_whose_floor_went_unseen_show_how_deep_the_twi_reaches() {
    // Accepted 0.27 and 0.2 disagree; a floor-unseen 0.26 seconds 0.27,
    // so 0.2 saw a ramp.
    let mut passes: Vec<PassEstimate> =
        [0.27, 0.2, 0.26].into_iter().map(pass_with_share).collect();
    passes[2].accepted = false;
    passes[2].reason = Some(SequenceReason::DipFloorUnseen);
    reject_disagreeing(&mut passes, 0.1);
    assert!(passes[0].accepted);
    assert_eq!(passes[1].reason, Some(SequenceReason::PartialView));
    assert_eq!(passes[2].reason, Some(SequenceReason::DipFloorUnseen));
    // Two agreeing unseen floors (0.32, 0.31) make the one accepted pass
    // (0.25) a ramp's view.
    let mut passes: Vec<PassEstimate> = [0.25, 0.32, 0.31]
        .into_iter()
        .map(pass_with_share)
        .collect();
    for p in &mut passes[1..] {
        p.accepted = false;
        p.reason = Some(SequenceReason::DipFloorUnseen);
    }
    reject_disagreeing(&mut passes, 0.1);
    assert_eq!(passes[0].reason, Some(SequenceReason::PartialView));
    // A ramp (0.25) and an unseen floor (0.24) that agree never make a
    // deeper accepted pass (0.3) uncorroborated.
    let mut passes: Vec<PassEstimate> =
        [0.3, 0.25, 0.24].into_iter().map(pass_with_share).collect();
    passes[2].accepted = false;
    passes[2].reason = Some(SequenceReason::DipFloorUnseen);
    let before = passes.clone();
    reject_disagreeing(&mut passes, 0.1);
    assert_eq!(passes, before);
}

#[test]
fn passes_that_nothing_corroborates_are_kept() {
    let shares = [0.27, 0.2, 0.6];
    for frac in [0.1, 0.0] {
        let mut passes: Vec<PassEstimate> = shares.into_iter().map(pass_with_share).collect();
        let before = passes.clone();
        reject_disagreeing(&mut passes, frac);
        assert_eq!(passes, before);
    }
    // Agreeing, but the check is off.
    let mut passes: Vec<PassEstimate> =
        [0.27, 0.26, 0.1].into_iter().map(pass_with_share).collect();
    let before = passes.clone();
    reject_disagreeing(&mut passes, 0.0);
    assert_eq!(passes, before);
}

proptest! {
    /// Against a direct reading of the rule: the height read is the
    /// largest accepted share with another accepted one within `frac`, the
    /// height reached the largest accepted or floor-unseen share with
    /// another such; an accepted pass stays accepted exactly when its share
    /// is not under `1 − frac` of the height reached nor over `1 + frac`
    /// of the height read; rejected passes keep their reasons.
    #[test]
    fn disagreeing_passes_match_the_rule(
        drawn in proptest::collection::vec((0.05f64..1.0, 0u8..3), 1..8),
        frac in 0.0f64..0.3,
    ) {
        // Kind 0: accepted; 1: rejected, floor unseen; 2: rejected, cut off.
        let mut passes: Vec<PassEstimate> = drawn
            .iter()
            .map(|&(q, kind)| {
                let mut p = pass_with_share(q);
                p.accepted = kind == 0;
                p.reason = match kind {
                    1 => Some(SequenceReason::DipFloorUnseen),
                    2 => Some(SequenceReason::TwiCutOff),
                    _ => None,
                };
                p
            })
            .collect();
        let before = passes.clone();
        reject_disagreeing(&mut passes, frac);
        let largest = |kinds: u8| {
            let mut best: Option<f64> = None;
            for (i, &(a, ka)) in drawn.iter().enumerate() {
                for (j, &(b, kb)) in drawn.iter().enumerate() {
                    let seconded = i != j
                        && ka <= kinds
                        && kb <= kinds
                        && (a - b).abs() <= frac * a.max(b);
                    if seconded && best.is_none_or(|f| a > f) {
                        best = Some(a);
                    }
                }
            }
            best
        };
        let (read, reached) = (largest(0), largest(1));
        for ((p, old), &(q, kind)) in passes.iter().zip(&before).zip(&drawn) {
            if kind != 0 {
                prop_assert_eq!(p, old);
                continue;
            }
            let keep = frac == 0.0
                || (reached.is_none_or(|f| q >= (1.0 - frac) * f)
                    && read.is_none_or(|f| q <= (1.0 + frac) * f));
            prop_assert_eq!(p.accepted, keep, "{} {:?} {:?} {:?}", q, read, reached, drawn);
        }
    }

    /// Against a naive reference: the frames read whose floor holds fewer
    /// than `frac` × the median floor points (by sorting) of the frames read.
    #[test]
    fn thin_floors_match_the_naive_rule(
        points in proptest::collection::vec((1usize..200, proptest::bool::ANY), 1..30),
        frac in 0.0f64..1.0,
    ) {
        let line = |n: usize| crate::fit::Line { a: 0.0, b: 0.0, x0: 0.0, x1: 10.0, points: n, rms_px: 0.1 };
        let frames: Vec<FrameMeasurement> = points
            .iter()
            .map(|&(n, _)| FrameMeasurement {
                floor_line: Some(line(n)),
                ..crate::frame::measure_frame(&crate::image::GrayImage::filled(3, 3, 0), &MeasureConfig::paper())
            })
            .collect();
        let dp: Vec<Option<f64>> = points.iter().map(|&(_, read)| read.then_some(10.0)).collect();
        let mut read: Vec<f64> = points.iter().filter(|p| p.1).map(|p| p.0 as f64).collect();
        read.sort_by(f64::total_cmp);
        let m = read.len();
        let want: Vec<usize> = if m == 0 {
            Vec::new()
        } else {
            let typical = if m % 2 == 1 { read[m / 2] } else { 0.5 * (read[m / 2 - 1] + read[m / 2]) };
            (0..points.len()).filter(|&i| points[i].1 && (points[i].0 as f64) < frac * typical).collect()
        };
        prop_assert_eq!(thin_floor(&frames, &dp, frac), want);
    }

    /// Against a naive reference: from the foot, over the measured frames
    /// in the walking direction in order, each next one counts while it
    /// lies at most `twi_merge_gap_frames + 1` frames on, above the last
    /// counted and below the shoulder's top.
    #[test]
    fn shoulders_match_the_naive_rule(
        values in proptest::collection::vec(proptest::option::weighted(0.7, 0.0f64..50.0), 1..30),
        at_frac in 0.0f64..1.0,
        forward in proptest::bool::ANY,
        gap in 0usize..3,
    ) {
        let config = MeasureConfig { twi_merge_gap_frames: gap, ..MeasureConfig::paper() };
        let at = ((values.len() - 1) as f64 * at_frac).round() as usize;
        let plateau = 50.0;
        let got = shoulder_frames(&values, at, forward, plateau, &config);
        let want = match values[at] {
            None => 0,
            Some(foot) => {
                let top = plateau - config.twi_plateau_tol_frac * (plateau - foot);
                let order: Vec<usize> = if forward {
                    (at + 1..values.len()).collect()
                } else {
                    (0..at).rev().collect()
                };
                let (mut count, mut here, mut level) = (1, at, foot);
                for j in order.into_iter().filter(|&j| values[j].is_some()) {
                    let d = values[j].unwrap_or_default();
                    if j.abs_diff(here) > gap + 1 || d <= level || d >= top {
                        break;
                    }
                    (count, here, level) = (count + 1, j, d);
                }
                count
            }
        };
        prop_assert_eq!(got, want, "{:?} at {} forward {}", values, at, forward);
    }
}

#[test]
fn a_train_takes_steps_of_one_or_two_spacings_near_a_period() {
    // A missed TWI doubles a step; 6 % speed drift moves one.
    assert!(steps_fit_period(&[9.0, 18.4, 8.6], 9.0));
    // Mud in the groove for one frame, 3 frames after a TWI: the TWI
    // 14.5 frames on is no one or two periods of 3.
    assert!(!steps_fit_period(&[3.0, 14.5], 3.0));
    // Three spacings: the phase of that pass is unknown.
    assert!(!steps_fit_period(&[9.0, 27.0], 9.0));
    // Half a period off.
    assert!(!steps_fit_period(&[9.0, 13.5], 9.0));
}

#[test]
fn a_train_holds_no_pass_that_dips_deeper_than_its_twis() {
    let config = MeasureConfig::default();
    let passes: Vec<PassEstimate> = [0.3, 0.33, 0.1].into_iter().map(pass_with_share).collect();
    let shown: Vec<&PassEstimate> = passes.iter().collect();
    // Within 10 % of the fitted share, or a ramp's shallower view.
    assert!(passes_within_train(&shown, 0.31, &config));
    // Mud midway between two TWIs: 0.79 of dp where the train fits 0.5.
    let mud: Vec<PassEstimate> = [0.3, 0.79, 0.3].into_iter().map(pass_with_share).collect();
    let shown: Vec<&PassEstimate> = mud.iter().collect();
    assert!(!passes_within_train(&shown, 0.5, &config));
}
