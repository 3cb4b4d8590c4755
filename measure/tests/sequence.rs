//! TWI calibration on drawn sequences.

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

mod common;
use common::synth::{Scene, twi_dip_share};
use tireeye_measure::{
    FrameMeasurement, MeasureConfig, SequenceReason, measure_frame, measure_sequence,
};

/// The drawn frames of a `dp` px groove; at `twi` positions the floor is
/// raised by `raise` px. Frame `i` is drawn with seed `seed + i`.
fn scenes(n: usize, dp: f64, twi: &[usize], raise: f64, seed: u64) -> Vec<Scene> {
    (0..n)
        .map(|i| Scene {
            depth_px: if twi.contains(&i) { dp - raise } else { dp },
            seed: seed + i as u64,
            ..Scene::basic()
        })
        .collect()
}

/// Frames of a 60 px groove; at `twi` positions the floor is raised by `raise` px.
fn sequence(n: usize, twi: &[usize], raise: f64) -> Vec<FrameMeasurement> {
    let cfg = MeasureConfig::paper();
    scenes(n, 60.0, twi, raise, 100)
        .iter()
        .map(|s| measure_frame(&s.draw(), &cfg))
        .collect()
}

#[test]
fn one_shallower_frame_gives_the_encoded_depth() {
    // dp = 60, dp_min = 60 − 20 → d = 1.6 · 60 / 20 = 4.8 mm.
    let frames = sequence(12, &[6], 20.0);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.twi_frames, vec![6]);
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 4.8).abs() < 0.1, "{d} {est:?}");
    assert!((est.h_twi_px.unwrap() - 20.0).abs() < 0.4);
}

#[test]
fn two_passes_are_combined_by_median() {
    // 1.6 · 60 / 15 = 6.4 mm for both passes.
    let frames = sequence(20, &[5, 14], 15.0);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.passes.len(), 2);
    assert!(est.passes.iter().all(|p| p.accepted), "{est:?}");
    assert!((est.depth_mm.unwrap() - 6.4).abs() < 0.1, "{est:?}");
}

#[test]
fn no_twi_means_no_estimate() {
    let frames = sequence(8, &[], 0.0);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.depth_mm, None);
    assert_eq!(est.reason, Some(SequenceReason::NoTwi));
}

#[test]
fn pass_at_the_sequence_start_is_cut_off() {
    let frames = sequence(8, &[0], 20.0);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.twi_frames, vec![0]);
    assert_eq!(est.depth_mm, None);
    assert_eq!(est.reason, Some(SequenceReason::TwiCutOff));
}

#[test]
fn one_adjacent_frame_on_a_side_is_enough_by_default() {
    // Frame 0 before the dip, three after: estimated with the default of
    // at least one a side, cut off when three are required.
    let frames = sequence(8, &[1], 20.0);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.twi_frames, vec![1]);
    assert_eq!(est.passes[0].adjacent_frames, vec![0, 2, 3, 4], "{est:?}");
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 4.8).abs() < 0.1, "{d} {est:?}");
    let strict = MeasureConfig {
        twi_min_adjacent_frames: 3,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&frames, &strict);
    assert_eq!(est.depth_mm, None);
    assert_eq!(est.reason, Some(SequenceReason::TwiCutOff));
}

/// Synthetic frame measurements, to test the sequence logic alone.
fn fake(dps: &[f64]) -> Vec<tireeye_measure::FrameMeasurement> {
    let base = measure_frame(&Scene::basic().draw(), &MeasureConfig::paper());
    dps.iter()
        .map(|&d| tireeye_measure::FrameMeasurement {
            dp_px: Some(d),
            ..base.clone()
        })
        .collect()
}

/// Marks frames unread: no valid reading, no dp (a frame whose groove
/// the search did not find, or read off the track).
fn unread(frames: &mut [FrameMeasurement]) {
    for f in frames {
        f.valid = false;
        f.dp_px = None;
    }
}

/// A valid frame's groove reading as an alternative.
fn reading_of(f: &FrameMeasurement) -> tireeye_measure::GrooveAlternative {
    tireeye_measure::GrooveAlternative {
        dp_px: f.dp_px.unwrap(),
        groove_center_x_px: f.groove_center_x_px.unwrap(),
        groove_width_px: f.groove_width_px.unwrap(),
        road_side: f.road_side.unwrap(),
        tread_line: f.tread_line.unwrap(),
        floor_line: f.floor_line.unwrap(),
    }
}

#[test]
fn dip_that_does_not_recover_is_rejected() {
    let est = measure_sequence(
        // After the dip dp settles 5 px lower: more than half the dip's
        // 9.5 px height.
        &fake(&[60., 60., 60., 60., 48., 55., 55., 55., 55.]),
        &MeasureConfig::paper(),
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
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(
        est.reason,
        Some(SequenceReason::ImplausibleDepth),
        "{est:?}"
    );
    // One frame whose groove lies off the track (another notch) is left out
    // and the good dip next to it still counts.
    frames[5].dp_px = Some(45.0);
    frames[7].groove_center_x_px = Some(300.0);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.off_track_frames, vec![7], "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
    // A groove that jumps to and fro (each frame near the track's median,
    // consecutive frames 70 px apart) next to the dip is rejected.
    let base = frames[0].groove_center_x_px.unwrap();
    frames[7].groove_center_x_px = Some(base - 35.0);
    frames[8].groove_center_x_px = Some(base + 35.0);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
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
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.off_track_frames, vec![2, 8], "{est:?}");
    assert_eq!(est.twi_frames, vec![5], "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
    // Without the width test the narrow notch is a second, wrong pass.
    let lax = MeasureConfig {
        max_groove_width_change_frac: 10.0,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&frames, &lax);
    assert_eq!(est.off_track_frames, vec![2], "{est:?}");
    assert_eq!(est.twi_frames, vec![5, 8], "{est:?}");
}

#[test]
fn a_frame_far_above_the_plateau_next_to_the_dip_is_erratic() {
    // Dirt over the groove: the "floor" edge is the dirt's, dp jumps up and down.
    let frames = fake(&[60., 60., 60., 60., 95., 45., 60., 60., 60., 60.]);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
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
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    let pass = &est.passes[0];
    assert_eq!(pass.adjacent_frames, vec![5, 4, 3, 16, 17, 18], "{est:?}");
    assert_eq!(pass.dp_px, Some(60.0), "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
}

#[test]
fn invalid_frames_only() {
    let mut frames = fake(&[60.0; 5]);
    unread(&mut frames);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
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
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    assert_eq!(est.passes.len(), 2, "{est:?}");
    assert!(est.passes.iter().all(|p| p.accepted), "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
    assert_eq!(est.h_twi_px, Some(15.0), "{est:?}");
}

/// A slow wheel's TWI on a 41.5 px groove (the rendered sun sweep's
/// sequence 18): ramps down to 31.7 over frames 15–19 and back by 26; two
/// frames before it (12, 13) misread another notch at 5.5 px, one frame
/// (14) apart from the dip, so the merge gap joins them to it.
fn misread_beside_a_slow_dip() -> Vec<f64> {
    let mut dps = vec![41.5; 48];
    dps[12] = 5.7;
    dps[13] = 5.5;
    let dip = [
        38.6, 35.5, 33.4, 32.6, 31.8, 31.7, 31.8, 31.7, 32.7, 34.1, 36.5, 38.6, 41.4,
    ];
    dps[14..14 + dip.len()].copy_from_slice(&dip);
    dps
}

#[test]
fn a_misread_beside_the_dip_is_split_off_and_does_not_set_dp_min() {
    let est = measure_sequence(&fake(&misread_beside_a_slow_dip()), &MeasureConfig::paper());
    // Two passes: the misread (2 frames) and the real dip (10 frames).
    let firsts: Vec<usize> = est.passes.iter().map(|p| p.frames[0]).collect();
    assert_eq!(firsts, vec![12, 15], "{est:?}");
    assert_eq!(est.passes[1].dp_min_px, 31.7, "{est:?}");
    // The real dip's depth, not the misread's 1.85 mm.
    let want = 1.6 * 41.5 / (41.5 - 31.7);
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - want).abs() < 1e-9, "{d} {est:?}");
    // Joined (the split off), the misread's floor is the pass's dp_min.
    let joined = MeasureConfig {
        twi_split_rise_frac: 100.0,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&fake(&misread_beside_a_slow_dip()), &joined);
    assert_eq!(est.passes.len(), 1, "{est:?}");
    assert!(est.depth_mm.unwrap() < 2.0, "{est:?}");
}

#[test]
fn noise_inside_a_real_dip_does_not_split_it() {
    // One frame in the dip reads 3 px high (just above the TWI threshold,
    // joined by the merge gap): 0.2 of the dip's height, one pass.
    let mut dps = misread_beside_a_slow_dip();
    dps[12] = 41.5;
    dps[13] = 41.5;
    dps[19] = 34.7;
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    assert_eq!(est.passes.len(), 1, "{est:?}");
    assert!(est.passes[0].accepted, "{est:?}");
    assert_eq!(est.passes[0].dp_min_px, 31.7, "{est:?}");
}

#[test]
fn a_dip_wider_than_the_baseline_window_is_one_pass() {
    // The rendered speed sweep's 0.3 km/h sequences: a TWI dips over 25
    // frames and the frames beside it are off the track (unread), so
    // inside the dip the neighbours' median is the dip's own level, and
    // 0.7 px of noise at its floor is most of the way back to it.
    let mut dps = vec![32.7; 60];
    let raise = [
        0.2, 1.8, 3.2, 4.4, 5.4, 6.3, 7.0, 7.6, 8.1, 8.4, 8.5, 8.5, 8.5, 8.5, 8.5, 8.4, 8.1, 7.7,
        7.2, 6.5, 5.8, 4.9, 4.0, 2.9, 1.8, 0.5,
    ];
    for (k, r) in raise.iter().enumerate() {
        dps[18 + k] -= r;
    }
    dps[31] += 0.7;
    let mut frames = fake(&dps);
    for i in (10..18).chain(44..52) {
        frames[i].dp_px = None;
    }
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.passes.len(), 1, "{est:?}");
    assert!(est.passes[0].accepted, "{est:?}");
    assert!(
        (est.passes[0].dp_min_px - (32.7 - 8.5)).abs() < 1e-9,
        "{est:?}"
    );
}

/// The rendered sun sweep's sequence 10: the frames at the dip's floor
/// (15–20) read another notch or none; the two ramp frames left (14, 21)
/// are each a one-frame "pass" 9–11 mm deep.
fn dip_floor_not_read() -> Vec<tireeye_measure::FrameMeasurement> {
    let mut dps = vec![63.6; 48];
    dps[13] = 58.0;
    dps[14] = 52.4;
    dps[21] = 54.1;
    dps[22] = 58.6;
    let mut frames = fake(&dps);
    unread(&mut frames[15..21]);
    frames
}

#[test]
fn ramp_frames_beside_unread_frames_are_not_the_dip() {
    let est = measure_sequence(&dip_floor_not_read(), &MeasureConfig::paper());
    assert_eq!(est.twi_frames, vec![14, 21], "{est:?}");
    assert_eq!(est.depth_mm, None, "{est:?}");
    assert_eq!(est.reason, Some(SequenceReason::DipFloorUnseen), "{est:?}");
    assert!(
        est.passes
            .iter()
            .all(|p| p.reason == Some(SequenceReason::DipFloorUnseen)),
        "{est:?}"
    );
    // The same with the floor frames off track (another notch measured).
    let mut frames = dip_floor_not_read();
    let good = frames[0].clone();
    for f in &mut frames[15..21] {
        *f = tireeye_measure::FrameMeasurement {
            dp_px: Some(8.0),
            groove_center_x_px: good.groove_center_x_px.map(|c| c - 300.0),
            ..good.clone()
        };
    }
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(
        est.off_track_frames,
        (15..21).collect::<Vec<_>>(),
        "{est:?}"
    );
    assert_eq!(est.reason, Some(SequenceReason::DipFloorUnseen), "{est:?}");
}

#[test]
fn unread_frames_inside_a_dip_beside_its_floor_are_fine() {
    // The lowest frame lies inside the pass: its floor was read.
    let mut dps = vec![60.0; 30];
    let dip = [52.0, 48.0, 45.0, 45.0, 45.0, 48.0, 52.0];
    dps[10..17].copy_from_slice(&dip);
    let mut frames = fake(&dps);
    frames[13].valid = false;
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert!(est.passes.iter().all(|p| p.accepted), "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
}

/// Another notch read all along (the rendered sun sweep's sequence 4: a
/// shoulder notch at ~205 px whose floor edge scatters by ±12 px), with one
/// frame 30 px low: an 11 mm "pass".
fn erratic_notch() -> Vec<f64> {
    (0..48)
        .map(|i| {
            if i == 26 {
                175.0
            } else {
                205.0 + 12.0 * (2.3 * i as f64).sin()
            }
        })
        .collect()
}

#[test]
fn a_dip_within_the_scatter_of_dp_is_rejected() {
    let est = measure_sequence(&fake(&erratic_notch()), &MeasureConfig::paper());
    assert_eq!(est.twi_frames, vec![26], "{est:?}");
    assert_eq!(est.depth_mm, None, "{est:?}");
    assert_eq!(est.reason, Some(SequenceReason::DipWithinNoise), "{est:?}");
    let noise = est.passes[0].dp_noise_px.unwrap();
    assert!(noise > 6.0 && noise < 30.0, "{noise}");
    // Without the check, the scatter passes every other test.
    let lax = MeasureConfig {
        twi_min_dip_noise_ratio: 0.0,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&fake(&erratic_notch()), &lax);
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!(d > 9.0, "{d}");
}

#[test]
fn adjacent_frames_reading_another_notch_than_the_track_are_rejected() {
    // The groove reads 60 px; frames 36–47 read another notch at 90 px
    // (same centre and width), with a dip to 70 among them: 7.2 mm.
    let mut dps = vec![60.0; 48];
    for d in &mut dps[36..] {
        *d = 90.0;
    }
    dps[42] = 70.0;
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    let pass = est
        .passes
        .iter()
        .find(|p| p.frames == vec![42])
        .unwrap_or_else(|| panic!("{est:?}"));
    assert_eq!(pass.dp_px, Some(90.0), "{est:?}");
    assert_eq!(
        pass.reason,
        Some(SequenceReason::AdjacentDisagrees),
        "{est:?}"
    );
    assert_eq!(est.depth_mm, None, "{est:?}");
}

#[test]
fn new_sequence_keys_are_validated_by_name() {
    for (key, cfg) in [
        (
            "twi_split_rise_frac",
            MeasureConfig {
                twi_split_rise_frac: 0.0,
                ..MeasureConfig::paper()
            },
        ),
        (
            "twi_min_dip_noise_ratio",
            MeasureConfig {
                twi_min_dip_noise_ratio: f64::NAN,
                ..MeasureConfig::paper()
            },
        ),
        (
            "twi_adjacent_max_dev_frac",
            MeasureConfig {
                twi_adjacent_max_dev_frac: -1.0,
                ..MeasureConfig::paper()
            },
        ),
        (
            "min_floor_points_frac",
            MeasureConfig {
                min_floor_points_frac: 1.5,
                ..MeasureConfig::paper()
            },
        ),
        (
            "twi_agree_frac",
            MeasureConfig {
                twi_agree_frac: 1.0,
                ..MeasureConfig::paper()
            },
        ),
        (
            "twi_adjacent_min_plateau_frac",
            MeasureConfig {
                twi_adjacent_min_plateau_frac: -0.1,
                ..MeasureConfig::paper()
            },
        ),
        (
            "twi_plateau_mm",
            MeasureConfig {
                twi_plateau_mm: f64::INFINITY,
                ..MeasureConfig::paper()
            },
        ),
        (
            "twi_count",
            MeasureConfig {
                twi_count: 0,
                ..MeasureConfig::paper()
            },
        ),
        (
            "twi_profile_min_frames",
            MeasureConfig {
                twi_profile_min_frames: 1 << 20,
                ..MeasureConfig::paper()
            },
        ),
    ] {
        let err = cfg.validate().unwrap_err().to_string();
        assert!(err.contains(key), "{key}: {err}");
    }
}

#[test]
fn a_floor_reached_beside_unread_frames_counts() {
    // The rendered setup II sequence 6: the ramp down (11–14) was misread
    // or not read; frames 15–19 ramp up from a floor of 17.7 that the
    // descent has reached (its last step 0.7 px of a 17 px dip).
    let mut dps = vec![34.7; 40];
    let dip = [17.7, 18.4, 21.3, 23.8, 28.5];
    dps[15..20].copy_from_slice(&dip);
    let mut frames = fake(&dps);
    unread(&mut frames[11..15]);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.passes.len(), 1, "{est:?}");
    assert!(est.passes[0].accepted, "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 34.7 / (34.7 - 17.7)), "{est:?}");
    // A ramp still falling at full speed there is not its floor.
    let mut steep = frames.clone();
    // 6 px steps (0.26 of the 22.7 px dip) all the way down.
    steep[15].dp_px = Some(12.0);
    steep[16].dp_px = Some(18.0);
    steep[17].dp_px = Some(24.0);
    let est = measure_sequence(&steep, &MeasureConfig::paper());
    assert_eq!(est.reason, Some(SequenceReason::DipFloorUnseen), "{est:?}");
}

/// 40 frames of the groove (dp 60, a TWI dip to 45 over frames 18–22);
/// in two frames of three the frame measures another notch first (road
/// below, 20 px wide, dp 12, at one of five places 90 px apart: shadow
/// edges that move with the light, as on setup III) and holds the groove
/// as an alternative.
fn groove_mostly_an_alternative() -> Vec<tireeye_measure::FrameMeasurement> {
    use tireeye_measure::RoadSide;
    let mut dps = vec![60.0; 40];
    for d in &mut dps[18..23] {
        *d = 45.0;
    }
    let mut frames = fake(&dps);
    for (i, f) in frames.iter_mut().enumerate() {
        let groove = reading_of(f);
        if i % 3 != 0 {
            f.dp_px = Some(12.0);
            f.groove_center_x_px = Some(groove.groove_center_x_px + 200.0 + 90.0 * (i % 5) as f64);
            f.groove_width_px = Some(20.0);
            f.road_side = Some(RoadSide::Bottom);
            f.alternatives = vec![groove];
        }
    }
    frames
}

#[test]
fn the_track_is_found_among_the_alternatives() {
    use tireeye_measure::select_track;
    let frames = groove_mostly_an_alternative();
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    let want: Vec<usize> = (0..40).filter(|i| i % 3 != 0).collect();
    assert_eq!(est.switched_frames, want, "{est:?}");
    assert!(est.off_track_frames.is_empty(), "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
    // The selection is settled: once made, it switches nothing more, and
    // the groove measured first is kept among the alternatives.
    let (selected, switched) = select_track(&frames, &MeasureConfig::paper());
    assert_eq!(switched, want);
    assert!(selected[1].alternatives.iter().any(|a| a.dp_px == 12.0));
    let (again, none) = select_track(&selected, &MeasureConfig::paper());
    assert!(none.is_empty());
    assert_eq!(again, selected);
    // From the measured grooves alone the groove is the minority's road
    // side, the other notch has no dip: no estimate.
    let first_only = MeasureConfig {
        track_from_alternatives: false,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&frames, &first_only);
    assert_eq!(est.depth_mm, None, "{est:?}");
    assert_eq!(est.reason, Some(SequenceReason::NoTwi), "{est:?}");
}

/// A frame whose first outline held no groove (`no_groove`), holding
/// the groove only among its alternatives (the finer outline's groove,
/// too wide to be its reading), is read from it on the track: the TWI
/// dip's floor frames are such frames, and without them the dip's floor
/// goes unseen.
#[test]
fn frames_that_measured_no_groove_are_read_from_an_alternative_on_the_track() {
    use tireeye_measure::{FrameReason, select_track};
    let mut dps = vec![60.0; 40];
    for d in &mut dps[18..23] {
        *d = 45.0;
    }
    let mut frames = fake(&dps);
    let unread = [19, 20, 21];
    for &i in &unread {
        let f = &mut frames[i];
        let groove = reading_of(f);
        f.valid = false;
        f.reason = Some(FrameReason::NoGroove);
        f.dp_px = None;
        f.groove_center_x_px = None;
        f.groove_width_px = None;
        f.road_side = None;
        f.tread_line = None;
        f.floor_line = None;
        f.alternatives = vec![groove];
    }
    let (selected, switched) = select_track(&frames, &MeasureConfig::paper());
    assert_eq!(switched, unread);
    for &i in &unread {
        assert!(selected[i].valid && selected[i].reason.is_none());
        assert_eq!(selected[i].dp_px, Some(45.0));
        assert!(selected[i].alternatives.is_empty());
    }
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.switched_frames, unread, "{est:?}");
    assert_eq!(est.depth_mm, Some(1.6 * 60.0 / 15.0), "{est:?}");
    assert_eq!(est.passes[0].frames.len(), 5, "{est:?}");
    // Off the track, such an alternative stays unread.
    let mut off = frames.clone();
    for &i in &unread {
        off[i].alternatives[0].groove_center_x_px += 300.0;
    }
    let (selected, switched) = select_track(&off, &MeasureConfig::paper());
    assert!(switched.is_empty());
    assert!(unread.iter().all(|&i| !selected[i].valid));
    // On the track but with its tread 20 px (a third of dp) from where
    // the frames around read the tread (another boundary traced as the
    // rib), too.
    let mut stray = frames.clone();
    for &i in &unread {
        stray[i].alternatives[0].tread_line.a += 20.0;
    }
    let (selected, switched) = select_track(&stray, &MeasureConfig::paper());
    assert!(switched.is_empty(), "{switched:?}");
    assert!(unread.iter().all(|&i| !selected[i].valid));
}

#[test]
fn a_track_measured_first_keeps_its_frames() {
    // The groove is measured first in every frame but three, which hold
    // another notch as an alternative: nothing switches to that notch.
    use tireeye_measure::GrooveAlternative;
    let mut frames = fake(&[60.0; 20]);
    let f0 = frames[0].clone();
    for f in &mut frames[5..8] {
        f.alternatives = vec![GrooveAlternative {
            dp_px: 30.0,
            groove_center_x_px: f0.groove_center_x_px.unwrap() - 150.0,
            groove_width_px: 40.0,
            road_side: f0.road_side.unwrap(),
            tread_line: f0.tread_line.unwrap(),
            floor_line: f0.floor_line.unwrap(),
        }];
    }
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert!(est.switched_frames.is_empty(), "{est:?}");
    assert_eq!(est.reason, Some(SequenceReason::NoTwi), "{est:?}");
}

#[test]
fn a_static_notch_in_every_frame_does_not_outvote_the_groove() {
    // The rendered sun sweep's sequence 11: every frame holds a static
    // notch (road below, dp 71.7, the same in every frame) as an
    // alternative; the groove is measured first in every frame but three
    // on its TWI's top, where it is not found at all. The static notch is
    // held by more frames, the groove measured first by most: the groove
    // is the track.
    use tireeye_measure::{GrooveAlternative, RoadSide};
    let mut dps = vec![49.0; 48];
    let dip = [
        45.0, 40.0, 37.0, 36.0, 36.0, 36.0, 36.0, 36.0, 37.0, 40.0, 45.0,
    ];
    dps[20..31].copy_from_slice(&dip);
    let mut frames = fake(&dps);
    let f0 = frames[0].clone();
    let notch = GrooveAlternative {
        dp_px: 71.7,
        groove_center_x_px: f0.groove_center_x_px.unwrap() + 600.0,
        groove_width_px: 27.0,
        road_side: RoadSide::Bottom,
        tread_line: f0.tread_line.unwrap(),
        floor_line: f0.floor_line.unwrap(),
    };
    for f in &mut frames {
        f.alternatives = vec![notch];
    }
    for f in &mut frames[24..27] {
        // Only the static notch is found.
        f.dp_px = Some(notch.dp_px);
        f.groove_center_x_px = Some(notch.groove_center_x_px);
        f.groove_width_px = Some(notch.groove_width_px);
        f.road_side = Some(notch.road_side);
        f.alternatives.clear();
    }
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert!(est.switched_frames.is_empty(), "{est:?}");
    assert_eq!(est.off_track_frames, vec![24, 25, 26], "{est:?}");
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 1.6 * 49.0 / 13.0).abs() < 1e-9, "{d}");
}

/// A frame whose outline rows are the exact grazing rays of circles about
/// the wheel axis seen by a pinhole camera (no image: the lines only).
mod grazing {
    use tireeye_measure::{
        Calibration, FrameMeasurement, Line, MeasureConfig, Method, RoadSide, SequenceReason,
        measure_sequence, measure_sequence_with,
    };

    pub const F_PX: f64 = 1500.0;
    pub const CY_PX: f64 = 539.5;
    pub const CX_PX: f64 = 959.5;

    pub fn calibration() -> Calibration {
        Calibration {
            image_width: 1920,
            image_height: 1080,
            k: [[F_PX, 0.0, CX_PX], [0.0, F_PX, CY_PX], [0.0, 0.0, 1.0]],
            dist: [0.0; 5],
            tire_size: "205/50 R17".into(),
        }
    }

    /// Image row of the ray grazing a circle of radius `rho` from a camera
    /// `height` mm above the front of a tread of radius `r`, pitched by
    /// `pitch` rad: the ray leaves `atan(r/h) − asin(ρ/C)` from the vertical.
    pub fn row(r: f64, height: f64, pitch: f64, rho: f64) -> f64 {
        let c = r.hypot(height);
        CY_PX + F_PX * ((r.atan2(height) - (rho / c).asin()) - pitch).tan()
    }

    fn line(y: f64) -> Line {
        Line {
            a: y,
            b: 0.0,
            x0: CX_PX - 100.0,
            x1: CX_PX + 100.0,
            points: 100,
            rms_px: 0.0,
        }
    }

    pub fn frame(tread: f64, floor: f64) -> FrameMeasurement {
        FrameMeasurement {
            valid: true,
            reason: None,
            dp_px: Some(floor - tread),
            tread_line: Some(line(tread)),
            floor_line: Some(line(floor)),
            groove_center_x_px: Some(CX_PX),
            groove_width_px: Some(60.0),
            road_side: Some(RoadSide::Top),
            low_threshold: None,
            high_threshold: None,
            tries: 0,
            edge_intensity: None,
            intensity_in_range: false,
            alternatives: Vec::new(),
            curves: None,
        }
    }

    /// 30 frames of a `d` mm groove with a TWI plateau at frame 15.
    pub fn sequence(r: f64, height: f64, pitch: f64, d: f64) -> Vec<FrameMeasurement> {
        frames(30, r, height, pitch, |i| {
            if i == 15 { r - d + 1.6 } else { r - d }
        })
    }

    /// `n` frames of a tread of radius `r` whose floor in frame `i` lies
    /// at radius `floor(i)`.
    fn frames(
        n: usize,
        r: f64,
        height: f64,
        pitch: f64,
        floor: impl Fn(usize) -> f64,
    ) -> Vec<FrameMeasurement> {
        let t = row(r, height, pitch, r);
        (0..n)
            .map(|i| frame(t, row(r, height, pitch, floor(i))))
            .collect()
    }

    #[test]
    fn exact_depth_from_perfect_rows_has_no_perspective_bias() {
        // 205/50 R17: ISO outer radius 318.4 mm; worn to 6 mm the tread is
        // 2 mm below it. Camera 95-300 mm above, pitched up to 1°.
        let exact = MeasureConfig {
            method: Method::Exact,
            ..MeasureConfig::paper()
        };
        let cal = calibration();
        let r = 318.4 - 2.0;
        for &(height, pitch) in &[(95.0, 0.0), (120.0, 0.01), (200.0, -0.017), (300.0, 0.0)] {
            let frames = sequence(r, height, pitch, 6.0);
            let est = measure_sequence_with(&frames, &exact, Some(&cal));
            let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
            assert!((d - 6.0).abs() < 1e-4, "height {height}: {d}");
            let paper = est.depth_paper_mm.unwrap();
            // The paper's Eq. (3) over-reads (DESIGN.md: +0.25 mm for 6 mm
            // at 120 mm); the same frames with the paper method agree.
            assert!(paper - 6.0 > 0.03, "height {height}: {paper}");
            let p = measure_sequence(&frames, &MeasureConfig::paper());
            assert_eq!(p.depth_mm, Some(paper));
            let c = est.passes[0].camera_distance_mm.unwrap();
            assert!((c - r.hypot(height)).abs() < 0.01, "{c}");
        }
    }

    #[test]
    fn a_calibration_error_costs_little() {
        // Focal length off by 1 % (over three times the calibration's sd)
        // and the principal point by 5 px: under 0.01 mm at 6 mm.
        let exact = MeasureConfig {
            method: Method::Exact,
            ..MeasureConfig::paper()
        };
        let r = 318.4 - 2.0;
        let frames = sequence(r, 120.0, 0.0, 6.0);
        let mut cal = calibration();
        cal.k[0][0] *= 1.01;
        cal.k[1][1] *= 1.01;
        cal.k[1][2] += 5.0;
        let d = measure_sequence_with(&frames, &exact, Some(&cal))
            .depth_mm
            .unwrap();
        assert!((d - 6.0).abs() < 0.01, "{d}");
    }

    #[test]
    fn exact_without_a_calibration_refuses() {
        let exact = MeasureConfig {
            method: Method::Exact,
            ..MeasureConfig::paper()
        };
        let est = measure_sequence(&sequence(316.4, 120.0, 0.0, 6.0), &exact);
        assert_eq!(est.depth_mm, None);
        assert_eq!(est.reason, Some(SequenceReason::NoCalibration));
    }

    /// 48 frames of a groove worn to the legal limit (1.6 mm) on a
    /// 205/50 R17 tire seen from 120 mm; at the `closed` frames the notch
    /// is closed (the floor reads at the tread).
    fn legal_limit(closed: &[usize]) -> Vec<FrameMeasurement> {
        let r = 318.4 - 6.4;
        frames(48, r, 120.0, 0.0, |i| {
            if closed.contains(&i) { r } else { r - 1.6 }
        })
    }

    #[test]
    fn a_notch_that_closes_more_often_than_a_twi_can_is_no_flush_twi() {
        let exact = MeasureConfig {
            method: Method::Exact,
            ..MeasureConfig::paper()
        };
        let cal = calibration();
        // The rendered sun sweep's dev sequence 23: a lateral groove at the
        // track closes the notch for two frames every five. Five frames
        // hold at most a TWI spacing (333 mm); a flush TWI closes the groove
        // over 27 mm of it, at most one frame of five.
        let closed: Vec<usize> = (5..48).step_by(5).flat_map(|i| [i, i + 1]).collect();
        let est = measure_sequence_with(&legal_limit(&closed), &exact, Some(&cal));
        assert_eq!(est.depth_mm, None, "{est:?}");
        assert!(!est.at_legal_limit, "{est:?}");
        assert!(
            est.passes
                .iter()
                .filter(|p| p.twi_flush)
                .all(|p| p.reason == Some(SequenceReason::FlushTooLong)),
            "{est:?}"
        );
        // A wheel at 5 km/h: a TWI every 7 frames, each closing the groove
        // in one: the legal limit.
        let closed: Vec<usize> = (4..48).step_by(7).collect();
        let est = measure_sequence_with(&legal_limit(&closed), &exact, Some(&cal));
        assert_eq!(est.depth_mm, Some(1.6), "{est:?}");
        assert!(est.at_legal_limit, "{est:?}");
        assert!(est.passes.iter().all(|p| p.reason.is_none()), "{est:?}");
    }
}

#[test]
fn passes_of_a_revolution_report_their_spread() {
    // Three TWI passes of slightly different heights (raises 19, 20, 21 px
    // for dp 60): depths 5.05, 4.8, 4.57 mm; the spread is their sample sd.
    let mut frames = sequence(40, &[8], 19.0);
    frames.splice(18..19, sequence(1, &[0], 20.0));
    frames.splice(30..31, sequence(1, &[0], 21.0));
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    let depths: Vec<f64> = est
        .passes
        .iter()
        .filter(|p| p.accepted)
        .filter_map(|p| p.depth_mm)
        .collect();
    assert_eq!(depths.len(), 3, "{est:?}");
    let mean = depths.iter().sum::<f64>() / 3.0;
    let sd = (depths.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    assert!((est.depth_sd_mm.unwrap() - sd).abs() < 1e-12);
    assert!(sd > 0.1 && sd < 0.4, "{sd}");
}

/// Frames of a `dp` px groove drawn and measured as a dataset does: each
/// frame's outline kept, the frames read on the sequence's track
/// ([`tireeye_measure::read_on_track`]); at `twi` positions the floor is
/// raised by `raise` px. Returns the frames and the positions read from
/// their outline.
fn drawn_on_track(
    n: usize,
    dp: f64,
    twi: &[usize],
    raise: f64,
) -> (Vec<FrameMeasurement>, Vec<usize>) {
    let cfg = MeasureConfig::paper();
    let mut m = tireeye_measure::Measurer::new();
    let (frames, outlines): (Vec<_>, Vec<_>) = scenes(n, dp, twi, raise, 300)
        .iter()
        .map(|s| {
            let f = m.measure(&s.draw(), &cfg);
            (f, m.outline().clone())
        })
        .unzip();
    let (mut frames, _) = tireeye_measure::select_track(&frames, &cfg);
    let read = tireeye_measure::read_on_track(&mut frames, &outlines, &cfg);
    (frames, read)
}

#[test]
fn a_twi_flush_with_the_tread_is_a_reading_at_the_legal_limit() {
    // A 16 px groove (1.6 mm); over the TWI (frames 9–11) the groove is
    // closed: the frames hold no notch, and their outline at the track
    // reads it level with the tread.
    let (frames, read) = drawn_on_track(21, 16.0, &[9, 10, 11], 16.0);
    assert_eq!(read, vec![9, 10, 11]);
    for i in [9, 10, 11] {
        assert!(frames[i].dp_px.unwrap().abs() < 1.0, "{:?}", frames[i]);
    }
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.depth_mm, Some(1.6), "{est:?}");
    assert!(est.at_legal_limit, "{est:?}");
    assert!(
        est.passes.iter().any(|p| p.accepted && p.twi_flush),
        "{est:?}"
    );
    // Without the reading at the track the TWI frames are unread: no
    // estimate at the very depth a tread sensor exists for.
    let cfg = MeasureConfig::paper();
    let unread: Vec<FrameMeasurement> = scenes(21, 16.0, &[9, 10, 11], 16.0, 300)
        .iter()
        .map(|s| measure_frame(&s.draw(), &cfg))
        .collect();
    assert_eq!(
        measure_sequence(&unread, &MeasureConfig::paper()).depth_mm,
        None
    );
}

#[test]
fn a_twi_that_is_most_of_the_groove_gives_the_depth_above_the_limit() {
    // 2 mm: a 15 px groove and a TWI raising its floor by 12 px (80 % of
    // dp), leaving a 3 px notch (on this 300-row frame above the least
    // groove depth, 0.0037 × 300 = 1.1 px: the search reads it, and the
    // track reads what it does not): 1.6 · 15 / 12 = 2.0 mm.
    let (frames, read) = drawn_on_track(21, 15.0, &[9, 10, 11], 12.0);
    for i in [9, 10, 11] {
        let dp = frames[i]
            .dp_px
            .unwrap_or_else(|| panic!("{i}: {:?} {read:?}", frames[i]));
        assert!((dp - 3.0).abs() < 0.5, "{i}: {dp}");
    }
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 2.0).abs() < 0.15, "{d} {est:?}");
    assert!(!est.at_legal_limit, "{est:?}");
    assert!(est.passes.iter().all(|p| !p.twi_flush), "{est:?}");
}

#[test]
fn a_long_deep_dip_is_judged_against_the_plateau() {
    // A slow wheel near the limit: the dip (80 % of dp) spans 14 of 30
    // frames. The plateau still holds most frames, so the sequence's
    // median dp is the plateau's and the adjacent frames agree with it.
    // 1.6 · 50 / 40 = 2.0 mm.
    let mut dps = vec![50.0; 30];
    for d in &mut dps[8..22] {
        *d = 10.0;
    }
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 2.0).abs() < 1e-9, "{d} {est:?}");
}

#[test]
fn a_steadily_falling_edge_is_not_read_as_a_twi_pass() {
    // The track is another edge moving through the frames: dp falls
    // steadily from 500 to 140 px and jumps back, twice (a sawtooth),
    // while a minority of frames read the groove at 35 px. Its
    // non-falling frames agree with each other, but not with the
    // sequence's median dp: no estimate rather than a wrong one.
    let mut dps: Vec<f64> = Vec::new();
    for _ in 0..2 {
        dps.extend((0..12).map(|k| 500.0 - 30.0 * f64::from(k)));
    }
    dps.extend([35.0; 8]);
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    assert_eq!(est.depth_mm, None, "{est:?}");
}

#[test]
fn a_floor_within_the_flush_fraction_of_dp_reads_the_legal_limit() {
    // dp_min 1 px of 50 (within 0.1 · 50): flush, 1.6 mm, whatever Eq. (3)
    // gives (1.63); 10 px of 50 is a 2 mm tread (1.6 · 50 / 40).
    let mut dps = vec![50.0; 20];
    dps[9] = 1.0;
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    assert_eq!(est.depth_mm, Some(1.6), "{est:?}");
    assert_eq!(est.depth_paper_mm, Some(1.6), "{est:?}");
    assert!(est.at_legal_limit && est.passes[0].twi_flush, "{est:?}");
    dps[9] = 10.0;
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    assert!((est.depth_mm.unwrap() - 2.0).abs() < 1e-9, "{est:?}");
    assert!(!est.at_legal_limit && !est.passes[0].twi_flush, "{est:?}");
}

#[test]
fn a_lone_flush_frame_in_a_wide_dip_is_a_misread() {
    // A 3.2 mm tread (dp 28 px): the TWI holds dp at 14 px over frames
    // 10–13 on its ramps and plateau, and frame 11 alone reads no notch.
    // A flush TWI's plateau would close the groove in more than half of
    // such a dip: the pass is read without frame 11, 1.6 · 28 / 14.
    let mut dps = vec![28.0; 26];
    for (i, d) in [(10, 20.0), (11, 0.0), (12, 14.0), (13, 14.0), (14, 19.0)] {
        dps[i] = d;
    }
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 3.2).abs() < 1e-9, "{d} {est:?}");
    assert!(!est.at_legal_limit && !est.passes[0].twi_flush, "{est:?}");
    assert!(!est.passes[0].frames.contains(&11), "{est:?}");
    // Two flush frames in the same dip are the plateau of a flush TWI.
    dps[12] = 0.0;
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    assert_eq!(est.depth_mm, Some(1.6), "{est:?}");
    assert!(est.at_legal_limit, "{est:?}");
}

#[test]
fn a_dip_frame_whose_floor_is_thin_is_left_out() {
    // The only dip (frame 10, 40 of 60 px) is a path across the open notch:
    // its floor fit holds a third of the points the others hold.
    let mut dps = vec![60.0; 24];
    dps[10] = 40.0;
    let mut frames = fake(&dps);
    let points = frames[0].floor_line.unwrap().points;
    if let Some(l) = frames[10].floor_line.as_mut() {
        l.points = points / 3;
    }
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.thin_floor_frames, vec![10], "{est:?}");
    assert_eq!(est.reason, Some(SequenceReason::NoTwi), "{est:?}");
    // With the check off, the frame is a pass.
    let off = MeasureConfig {
        min_floor_points_frac: 0.0,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&frames, &off);
    assert!(est.thin_floor_frames.is_empty(), "{est:?}");
    assert_eq!(est.twi_frames, vec![10], "{est:?}");
}

#[test]
fn a_fast_wheel_reads_the_deepest_corroborated_passes() {
    // One frame a pass, every 7 frames (5 km/h): two frames caught the
    // TWI's top (h 15 and 14.5 of dp 60), three its ramps (h 8, 10 and 9),
    // one is a misread (h 40).
    let mut dps = vec![60.0; 48];
    for (at, h) in [
        (5, 15.0),
        (12, 8.0),
        (19, 40.0),
        (26, 14.5),
        (33, 10.0),
        (40, 9.0),
    ] {
        dps[at] = 60.0 - h;
    }
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    let reasons: Vec<Option<SequenceReason>> = est.passes.iter().map(|p| p.reason).collect();
    assert_eq!(
        reasons,
        vec![
            None,
            Some(SequenceReason::PartialView),
            Some(SequenceReason::Uncorroborated),
            None,
            Some(SequenceReason::PartialView),
            Some(SequenceReason::PartialView),
        ],
        "{est:?}"
    );
    let want = 0.5 * (1.6 * 60.0 / 15.0 + 1.6 * 60.0 / 14.5);
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - want).abs() < 1e-9, "{d} {want} {est:?}");
    // Without the check the median of the six passes is 8.1 mm.
    let off = MeasureConfig {
        twi_agree_frac: 0.0,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&fake(&dps), &off);
    let median = 0.5 * (1.6 * 60.0 / 14.5 + 1.6 * 60.0 / 10.0);
    assert!((est.depth_mm.unwrap() - median).abs() < 1e-9, "{est:?}");
}

#[test]
fn a_pass_inside_a_longer_dip_is_rejected() {
    // A wheel so slow that the TWI fills the sequence: dp 60 for eight
    // frames, then a long shallower dip at 55 (less than the TWI search's
    // 10 % below the plateau) whose deepest part (47, frames 25–27) is the
    // only pass found: from 55 it reads 11 mm. Adjacent frames at 0.917 of
    // the plateau are refused from a plateau fraction of 0.95.
    let mut dps = vec![60.0; 8];
    dps.extend(std::iter::repeat_n(55.0, 32));
    for d in &mut dps[25..28] {
        *d = 47.0;
    }
    let strict = MeasureConfig {
        twi_adjacent_min_plateau_frac: 0.95,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&fake(&dps), &strict);
    assert_eq!(est.passes.len(), 1, "{est:?}");
    assert_eq!(
        est.passes[0].reason,
        Some(SequenceReason::AdjacentBelowPlateau),
        "{est:?}"
    );
    assert_eq!(est.depth_mm, None);
    let off = MeasureConfig {
        twi_adjacent_min_plateau_frac: 0.0,
        ..MeasureConfig::paper()
    };
    let est = measure_sequence(&fake(&dps), &off);
    assert_eq!(est.depth_mm, Some(1.6 * 55.0 / 8.0), "{est:?}");
    // A longer dip more than 10 % below the plateau is itself the pass,
    // here cut off by the sequence's end.
    let mut dps = vec![60.0; 8];
    dps.extend(std::iter::repeat_n(48.0, 32));
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    assert_eq!(est.reason, Some(SequenceReason::TwiCutOff), "{est:?}");
}

#[test]
fn a_dip_wider_than_the_window_is_found_against_the_plateau() {
    // A wheel at 0.3 km/h: dp 60, a 40-frame dip to 45 (6.4 mm) with
    // 5-frame ramps, wider than the window (15 frames a side), whose
    // middle frames' neighbours are all in the dip.
    let mut dps = vec![60.0; 70];
    for (k, d) in dps[15..55].iter_mut().enumerate() {
        let edge = k.min(39 - k) as f64;
        *d = 60.0 - 15.0 * (edge / 5.0).min(1.0);
    }
    let est = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 6.4).abs() < 1e-9, "{d} {est:?}");
    assert!(est.twi_frames.contains(&35), "{est:?}");
}

#[test]
fn a_slow_dip_is_read_from_its_profile_over_its_frames() {
    // 40 px of dp, a 10 px dip (1.6 · 40 / 10 = 6.4 mm) at 3 mm a frame,
    // every frame in the dip ±0.4 px off: the lowest frame reads the dip
    // 0.4 px too deep, the profile over the dip's frames not.
    let dps: Vec<f64> = (0..48)
        .map(|i| {
            let s = twi_dip_share(f64::from(i) - 24.3, 3.0);
            let noise = match (s > 0.0, i % 2) {
                (false, _) => 0.0,
                (true, 0) => 0.4,
                (true, _) => -0.4,
            };
            40.0 - 10.0 * s + noise
        })
        .collect();
    let lowest = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    let d0 = lowest.depth_mm.unwrap_or_else(|| panic!("{lowest:?}"));
    assert!((d0 - 6.4).abs() > 0.15, "{d0} {lowest:?}");
    let fitted = profile_fits();
    let est = measure_sequence(&fake(&dps), &fitted);
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 6.4).abs() < 0.06, "{d} {est:?}");
}

#[test]
fn passes_caught_at_other_phases_are_read_as_one_train() {
    // About 5 km/h: six TWIs about a 296 mm radius, one every 7.25 frames
    // (44 mm a frame), each dip a frame or two wide, no frame on a
    // plateau. One by one the passes that caught the dip nearest its top
    // read it; as one train every pass reads it, to 0.01 mm.
    let t = 7.25;
    let v = std::f64::consts::TAU * 296.0 / 6.0 / t;
    let dps: Vec<f64> = (0..48)
        .map(|i| {
            let u = (f64::from(i) - 2.6) / t;
            40.0 - 10.0 * twi_dip_share((u - u.round()) * t, v)
        })
        .collect();
    let train = MeasureConfig {
        twi_train_min_passes: 3,
        ..MeasureConfig::paper()
    };
    let one_by_one = measure_sequence(&fake(&dps), &MeasureConfig::paper());
    let est = measure_sequence(&fake(&dps), &train);
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 6.4).abs() < 0.05, "{d} {est:?}");
    let p = est.twi_period_frames.unwrap_or_else(|| panic!("{est:?}"));
    assert!((p - t).abs() < 0.05, "{p}");
    assert!((d - 6.4).abs() < 0.01, "{d}");
    assert!(
        one_by_one.depth_mm.is_none_or(|d0| (d0 - 6.4).abs() > 0.02),
        "{one_by_one:?}"
    );
}

#[test]
fn passes_of_a_camera_triggered_around_each_twi_are_no_train() {
    // A camera triggered in six windows of 24 frames, one around each
    // TWI, on a wheel at 0.7 km/h (6.5 mm a frame): each pass's dip spans
    // eight frames, and the passes follow one another every 24 frames,
    // one window, not the 48 frames between TWIs. As a train of period 24
    // the dips would be three times as curved as they are; the passes
    // are read one by one, each from its own profile.
    let v = 6.5;
    let dps: Vec<f64> = (0..144)
        .map(|i| 40.0 - 10.0 * twi_dip_share(f64::from(i % 24) - 11.3, v))
        .collect();
    let fits = MeasureConfig {
        twi_train_min_passes: 3,
        ..profile_fits()
    };
    let est = measure_sequence(&fake(&dps), &fits);
    assert_eq!(est.twi_period_frames, None, "{est:?}");
    assert_eq!(
        est.passes.iter().filter(|p| p.accepted).count(),
        6,
        "{est:?}"
    );
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 6.4).abs() < 0.02, "{d} {est:?}");
}

/// The paper's reading with each pass's TWI top from its dip's profile fit.
fn profile_fits() -> MeasureConfig {
    MeasureConfig {
        twi_profile_min_frames: 4,
        ..MeasureConfig::paper()
    }
}

/// dp of a wheel turning at 2 mm a frame past a TWI 10 px high on a 40 px
/// groove, its dip centred on frame 50 of 100 (plateau and shoulders span
/// 19 frames each side).
fn slow_dip() -> Vec<f64> {
    (0..100)
        .map(|i| 40.0 - 10.0 * twi_dip_share(f64::from(i) - 50.0, 2.0))
        .collect()
}

#[test]
fn a_slow_dip_whose_floor_frames_went_unread_is_one_pass() {
    // The frames over the TWI's top and the foot of its shoulders (43–57,
    // up to 17 % of the height above the floor) left unread, as a floor
    // fit narrower than the groove's leaves them (the TWI is narrower than
    // the groove): the two shoulders are one pass, and the profile fit
    // over both finds the floor.
    let mut frames = fake(&slow_dip());
    unread(&mut frames[43..58]);
    let fits = profile_fits();
    let est = measure_sequence(&frames, &fits);
    assert_eq!(est.passes.len(), 1, "{est:?}");
    assert!(est.passes[0].accepted, "{est:?}");
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 6.4).abs() < 0.05, "{d} {est:?}");
    // With most of one shoulder misread too (36–40), two of its frames
    // beside the gap and the whole other shoulder still make one dip.
    unread(&mut frames[36..41]);
    let est = measure_sequence(&frames, &fits);
    assert_eq!(est.passes.len(), 1, "{est:?}");
    let d = est.depth_mm.unwrap_or_else(|| panic!("{est:?}"));
    assert!((d - 6.4).abs() < 0.05, "{d} {est:?}");
}

#[test]
fn two_narrow_dips_beside_unread_frames_stay_apart() {
    // A TWI every ten frames, each dip two frames wide, the frames between
    // them misread: neither side is a shoulder, so they are two passes.
    let mut dps = vec![60.0; 40];
    dps[9] = 52.0;
    dps[10] = 45.0;
    dps[20] = 45.0;
    dps[21] = 52.0;
    let mut frames = fake(&dps);
    unread(&mut frames[11..20]);
    let fits = profile_fits();
    let est = measure_sequence(&frames, &fits);
    assert_eq!(est.passes.len(), 2, "{est:?}");
    assert_eq!(est.depth_mm, None, "{est:?}");
}

#[test]
fn a_slow_descent_into_unread_frames_is_no_floor() {
    // The rendered sun sweep's dev sequence 20: the floor frames (24–33)
    // read another notch; the pass after them falls 1.3–2 px a frame all
    // the way into them, a sixth of the 10 px it has fallen, yet nowhere
    // near its floor (38.6 px).
    let mut dps = vec![52.0; 48];
    let shoulder = [42.4, 43.9, 45.2, 47.2, 49.2, 51.2];
    dps[34..40].copy_from_slice(&shoulder);
    let mut frames = fake(&dps);
    unread(&mut frames[24..34]);
    let est = measure_sequence(&frames, &MeasureConfig::paper());
    assert_eq!(est.depth_mm, None, "{est:?}");
    assert_eq!(est.reason, Some(SequenceReason::DipFloorUnseen), "{est:?}");
}
