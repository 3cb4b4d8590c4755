//! The sequence stage on 48 frames' measurements: the TWI passes read
//! from their lowest frames (the default) beside the opt-in profile fits.
//!
//! `cargo bench -p tireeye-measure --bench sequence`. The frames are one
//! drawn frame's measurement with dp set along a wheel at about 5 km/h
//! (a TWI every 7.25 frames, each dip a frame or two wide) and along one
//! at 0.5 km/h (one dip over 25 frames), each frame ±0.3 px off. Compare
//! each fit with `lowest_frame` of the same sequence in the same run.

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tireeye_measure::{FrameMeasurement, MeasureConfig, measure_frame, measure_sequence};

#[path = "../tests/common/synth.rs"]
#[allow(unused_imports)]
mod synth;

/// 48 frames of a 40 px groove whose TWIs (10 px) pass every `period`
/// frames at `v` mm a frame, one centred at frame `at`.
fn frames(base: &FrameMeasurement, period: f64, v: f64, at: f64) -> Vec<FrameMeasurement> {
    (0..48)
        .map(|i| {
            let u = (f64::from(i) - at) / period;
            let noise = if i % 2 == 0 { 0.3 } else { -0.3 };
            FrameMeasurement {
                dp_px: Some(
                    40.0 - 10.0 * synth::twi_dip_share((u - u.round()) * period, v) + noise,
                ),
                ..base.clone()
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let base = measure_frame(&synth::Scene::basic().draw(), &MeasureConfig::paper());
    let fast = frames(&base, 7.25, std::f64::consts::TAU * 296.0 / 6.0 / 7.25, 2.6);
    let slow = frames(&base, 200.0, 0.5 / 3.6 * 1000.0 / 30.0, 24.3);
    let lowest = MeasureConfig::paper();
    let dip = MeasureConfig {
        twi_profile_min_frames: 4,
        ..MeasureConfig::paper()
    };
    let train = MeasureConfig {
        twi_profile_min_frames: 4,
        twi_train_min_passes: 3,
        ..MeasureConfig::paper()
    };
    for (name, seq) in [("5kmh", &fast), ("0.5kmh", &slow)] {
        for (cfg_name, cfg) in [
            ("lowest_frame", &lowest),
            ("profile_fits", &dip),
            ("train_fit", &train),
        ] {
            let est = measure_sequence(seq, cfg);
            println!(
                "{name} {cfg_name}: depth {:?} mm (drawn 6.4), period {:?} frames",
                est.depth_mm, est.twi_period_frames
            );
        }
        let mut group = c.benchmark_group(format!("sequence_{name}"));
        group.sample_size(30);
        group.bench_function("lowest_frame", |b| {
            b.iter(|| measure_sequence(black_box(seq), &lowest))
        });
        group.bench_function("profile_fits", |b| {
            b.iter(|| measure_sequence(black_box(seq), &dip))
        });
        group.bench_function("train_fit", |b| {
            b.iter(|| measure_sequence(black_box(seq), &train))
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
