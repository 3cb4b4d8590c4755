//! Runs one pipeline stage N times on the benchmark's drawn 1080p frame, for
//! load-independent CPU-time measurement on a shared machine:
//! `perf stat -e task-clock target/release/examples/stage_cpu STAGE N`
//! (task-clock / N = CPU ms per call; subtract the `none` stage's setup).

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

use std::hint::black_box;
use tireeye_measure::adaptive::{SearchParams, search};
use tireeye_measure::blur::gaussian_blur;
use tireeye_measure::canny::{Gradients, Hysteresis, Suppressed, sobel_into, suppress_into};
use tireeye_measure::curves::link;
use tireeye_measure::median::{median3, median5};
use tireeye_measure::{MeasureConfig, Measurer};

#[path = "../tests/common/synth.rs"]
#[allow(unused_imports)]
mod synth;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let stage = args.get(1).map(String::as_str).unwrap_or("whole");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(50);
    let img = synth::Scene::full_hd().draw();
    let cfg = MeasureConfig::default();
    let med = median5(&img);
    let smooth = gaussian_blur(&med, cfg.gaussian_sigma);
    let (mut g, mut s, mut hy) = (
        Gradients::default(),
        Suppressed::default(),
        Hysteresis::default(),
    );
    sobel_into(&smooth, &mut g);
    suppress_into(&g, &mut s);
    let p = SearchParams {
        lo: cfg.intensity_lo,
        hi: cfg.intensity_hi,
        ratio: cfg.low_high_ratio,
        max_tries: cfg.max_tries,
    };
    search(&g, &s, p, &mut hy);
    let mut m = Measurer::new();
    for _ in 0..n {
        match stage {
            "median3" => drop(black_box(median3(&img))),
            "median5" => drop(black_box(median5(&img))),
            "gauss" => drop(black_box(gaussian_blur(&med, cfg.gaussian_sigma))),
            "sobel" => sobel_into(&smooth, &mut g),
            "nms" => suppress_into(&g, &mut s),
            "hyst" => drop(black_box(hy.run(&g, &s, 50.0, 100.0))),
            "adaptive" => drop(black_box(search(&g, &s, p, &mut hy))),
            "curves" => drop(black_box(link(
                &hy.edges,
                img.width,
                cfg.gap_px,
                cfg.min_curve_px,
            ))),
            "whole" => drop(black_box(m.measure(&img, &cfg))),
            "info" => println!(
                "candidates {}, edges {}",
                s.candidates.len(),
                hy.edges.len()
            ),
            _ => {}
        }
    }
}
