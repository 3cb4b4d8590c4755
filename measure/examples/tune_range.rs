//! Measures how the edge-intensity target range affects coverage and dp
//! error on drawn frames (the measurement behind the defaults in measure.toml):
//! `cargo run --release -p tireeye-measure --example tune_range`.

#![allow(clippy::unwrap_used)] // reason: a measurement script, a panic is a failed run

use tireeye_measure::{MeasureConfig, measure_frame};

#[path = "../tests/common/synth.rs"]
mod synth;

fn main() {
    let mut scenes = Vec::new();
    for (k, (tire, road, tex, noise)) in [
        (40.0, 170.0, 0.0, 3.0),
        (40.0, 170.0, 30.0, 4.0),
        (35.0, 150.0, 45.0, 6.0),
        (8.0, 40.0, 8.0, 2.0),
        (190.0, 250.0, 4.0, 3.0),
        (120.0, 135.0, 5.0, 2.0),
        (60.0, 110.0, 25.0, 8.0),
    ]
    .into_iter()
    .enumerate()
    {
        for angle in [-2.0, 0.0, 2.5] {
            let depth = 25.0 + 7.0 * k as f64;
            scenes.push((
                depth,
                synth::Scene {
                    tire_luma: tire,
                    road_luma: road,
                    texture_amp: tex,
                    noise_sigma: noise,
                    angle_deg: angle,
                    depth_px: depth,
                    seed: 1000 + k as u64,
                    ..synth::Scene::basic()
                }
                .draw(),
            ));
        }
    }
    println!("range            valid  in_range  mean|err|px  max|err|px  mean tries");
    for (lo, hi) in [
        (0.001, 0.004),
        (0.002, 0.008),
        (0.005, 0.02),
        (0.01, 0.04),
        (0.02, 0.06),
        (0.05, 0.1),
    ] {
        let cfg = MeasureConfig {
            intensity_lo: lo,
            intensity_hi: hi,
            ..MeasureConfig::default()
        };
        let (mut valid, mut inr, mut sum, mut max, mut tries) = (0, 0, 0.0f64, 0.0f64, 0u32);
        for (depth, img) in &scenes {
            let m = measure_frame(img, &cfg);
            tries += m.tries;
            inr += usize::from(m.intensity_in_range);
            if let Some(dp) = m.dp_px {
                valid += 1;
                let e = (dp - depth).abs();
                sum += e;
                max = max.max(e);
            }
        }
        println!(
            "[{lo:.3}, {hi:.3}]   {valid:2}/{}  {inr:2}/{}     {:.3}        {:.3}       {:.1}",
            scenes.len(),
            scenes.len(),
            sum / valid.max(1) as f64,
            max,
            f64::from(tries) / scenes.len() as f64
        );
    }
}
