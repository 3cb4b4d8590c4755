//! TWI calibration on drawn sequences.

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

mod common;
use common::synth::Scene;
use tireeye_measure::{MeasureConfig, SequenceReason, measure_frame, measure_sequence};

/// Frames of a 60 px groove; at `twi` positions the floor is raised by `raise` px.
fn sequence(n: usize, twi: &[usize], raise: f64) -> Vec<tireeye_measure::FrameMeasurement> {
    let cfg = MeasureConfig::default();
    (0..n)
        .map(|i| {
            let depth = if twi.contains(&i) { 60.0 - raise } else { 60.0 };
            let s = Scene {
                depth_px: depth,
                seed: 100 + i as u64,
                ..Scene::basic()
            };
            measure_frame(&s.draw(), &cfg)
        })
        .collect()
}

#[test]
fn one_shallower_frame_gives_the_encoded_depth() {
    // dp = 60, dp_min = 60 − 20 → d = 1.6 · 60 / 20 = 4.8 mm.
    let frames = sequence(12, &[6], 20.0);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.twi_frames, vec![6]);
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 4.8).abs() < 0.1, "{d} {est:?}");
    assert!((est.h_twi_px.unwrap() - 20.0).abs() < 0.4);
}

#[test]
fn two_passes_are_combined_by_median() {
    // 1.6 · 60 / 15 = 6.4 mm for both passes.
    let frames = sequence(20, &[5, 14], 15.0);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.passes.len(), 2);
    assert!(est.passes.iter().all(|p| p.accepted), "{est:?}");
    assert!((est.depth_mm.unwrap() - 6.4).abs() < 0.1, "{est:?}");
}

#[test]
fn no_twi_means_no_estimate() {
    let frames = sequence(8, &[], 0.0);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.depth_mm, None);
    assert_eq!(est.reason, Some(SequenceReason::NoTwi));
}

#[test]
fn pass_at_the_sequence_start_is_cut_off() {
    let frames = sequence(8, &[0], 20.0);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.twi_frames, vec![0]);
    assert_eq!(est.depth_mm, None);
    assert_eq!(est.reason, Some(SequenceReason::TwiCutOff));
}

#[test]
fn one_adjacent_frame_on_a_side_is_enough_by_default() {
    // Frame 0 before the dip, three after: estimated with the default of
    // at least one a side, cut off when three are required.
    let frames = sequence(8, &[1], 20.0);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.twi_frames, vec![1]);
    assert_eq!(est.passes[0].adjacent_frames, vec![0, 2, 3, 4], "{est:?}");
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 4.8).abs() < 0.1, "{d} {est:?}");
    let strict = MeasureConfig {
        twi_min_adjacent_frames: 3,
        ..MeasureConfig::default()
    };
    let est = measure_sequence(&frames, &strict);
    assert_eq!(est.depth_mm, None);
    assert_eq!(est.reason, Some(SequenceReason::TwiCutOff));
}

/// Synthetic frame measurements, to test the sequence logic alone.
fn fake(dps: &[f64]) -> Vec<tireeye_measure::FrameMeasurement> {
    let base = measure_frame(&Scene::basic().draw(), &MeasureConfig::default());
    dps.iter()
        .map(|&d| tireeye_measure::FrameMeasurement {
            dp_px: Some(d),
            ..base.clone()
        })
        .collect()
}

#[test]
fn dip_that_does_not_recover_is_rejected() {
    let est = measure_sequence(
        &fake(&[60., 60., 60., 60., 40., 50., 50., 50., 50.]),
        &MeasureConfig::default(),
    );
    assert_eq!(est.depth_mm, None, "{est:?}");
    assert_eq!(
        est.reason,
        Some(SequenceReason::DipDoesNotRecover),
        "{est:?}"
    );
}

#[test]
fn implausible_depth_is_rejected() {
    // h = 7 px of 60 → 13.7 mm.
    let mut frames = fake(&[60., 60., 60., 60., 60., 53., 60., 60., 60., 60.]);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(
        est.reason,
        Some(SequenceReason::ImplausibleDepth),
        "{est:?}"
    );
    // One frame whose groove lies off the track (another notch) is left out
    // and the good dip next to it still counts.
    frames[5].dp_px = Some(45.0);
    frames[7].groove_center_x_px = Some(300.0);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.off_track_frames, vec![7], "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
    // A groove that jumps to and fro (each frame near the track's median,
    // consecutive frames 70 px apart) next to the dip is rejected.
    let base = frames[0].groove_center_x_px.unwrap();
    frames[7].groove_center_x_px = Some(base - 35.0);
    frames[8].groove_center_x_px = Some(base + 35.0);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert!(est.off_track_frames.is_empty(), "{est:?}");
    assert_eq!(est.reason, Some(SequenceReason::GrooveJump), "{est:?}");
}

#[test]
fn frames_of_the_minority_road_side_or_another_width_are_off_track() {
    use tireeye_measure::RoadSide;
    let mut frames = fake(&[60., 60., 60., 60., 60., 45., 60., 60., 60., 60.]);
    assert!(frames.iter().all(|f| f.road_side == Some(RoadSide::Top)));
    // A notch read with the road on the other side (a gap between two
    // bumps of the road), reading deep, and a narrow notch (a sipe, a
    // lateral groove) on the groove's track: both would be false dips.
    frames[2].road_side = Some(RoadSide::Bottom);
    frames[2].dp_px = Some(30.0);
    let width = frames[0].groove_width_px.unwrap();
    frames[8].groove_width_px = Some(0.3 * width);
    frames[8].dp_px = Some(20.0);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.off_track_frames, vec![2, 8], "{est:?}");
    assert_eq!(est.twi_frames, vec![5], "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
    // Without the width test the narrow notch is a second, wrong pass.
    let lax = MeasureConfig {
        max_groove_width_change_frac: 10.0,
        ..MeasureConfig::default()
    };
    let est = measure_sequence(&frames, &lax);
    assert_eq!(est.off_track_frames, vec![2], "{est:?}");
    assert_eq!(est.twi_frames, vec![5, 8], "{est:?}");
}

#[test]
fn a_frame_far_above_the_plateau_next_to_the_dip_is_erratic() {
    // Dirt over the groove: the "floor" edge is the dirt's, dp jumps up and down.
    let frames = fake(&[60., 60., 60., 60., 95., 45., 60., 60., 60., 60.]);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.depth_mm, None, "{est:?}");
    assert_eq!(est.reason, Some(SequenceReason::ErraticDp), "{est:?}");
}

#[test]
fn adjacent_frames_are_taken_past_the_ramps() {
    // A slow wheel: the TWI's ramps take several frames each way; the
    // plateau is 60, the dip 45. The frames just outside the detected
    // dip (< 54) are still on the ramps (55, 57).
    let frames = fake(&[
        60., 60., 60., 60., 60., 60., 57., 55., 52., 48., 45., 45., 48., 52., 55., 57., 60., 60.,
        60., 60., 60., 60.,
    ]);
    let est = measure_sequence(&frames, &MeasureConfig::default());
    let pass = &est.passes[0];
    assert_eq!(pass.adjacent_frames, vec![5, 4, 3, 16, 17, 18], "{est:?}");
    assert_eq!(pass.dp_px, Some(60.0), "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
}

#[test]
fn invalid_frames_only() {
    let mut frames = fake(&[60.0; 5]);
    for f in &mut frames {
        f.valid = false;
    }
    let est = measure_sequence(&frames, &MeasureConfig::default());
    assert_eq!(est.reason, Some(SequenceReason::NoValidFrames));
}

#[test]
fn a_one_frame_dip_weighs_less_than_a_long_real_pass() {
    // A slow wheel's real TWI dips over six frames to 45 (6.4 mm from 60);
    // one misread frame on the track reads 25 (2.7 mm). The plain median of
    // the two passes would be their mean, 4.6 mm.
    let mut dps = vec![60.0; 40];
    for d in &mut dps[10..16] {
        *d = 45.0;
    }
    dps[30] = 25.0;
    let est = measure_sequence(&fake(&dps), &MeasureConfig::default());
    assert_eq!(est.passes.len(), 2, "{est:?}");
    assert!(est.passes.iter().all(|p| p.accepted), "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
    assert_eq!(est.h_twi_px, Some(15.0), "{est:?}");
}
