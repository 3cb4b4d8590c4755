//! CPU time per call of each pipeline stage on the benchmark's drawn 1080p
//! frame, single-threaded, robust to a shared machine's load: the time is
//! the thread's own CPU time (`/proc/thread-self/schedstat`, Linux), not
//! wall time, and each figure is the median of 7 batches.
//!
//! `cargo run --release -p tireeye-measure --example stage_cpu -- [STAGE|all] [N]`
//! prints `stage  ms/call` for STAGE (or every stage), batches of at least
//! N calls and 0.2 s CPU.
//! It first prints a fingerprint (FNV-1a hash) of the NMS output (keep map,
//! candidates and their strengths, histogram, weak count) and of the edges
//! of two hysteresis runs: a faster kernel must leave it unchanged.
//! It also writes the frame to `target/bench-frame-1080p.png` for
//! `benches/opencv_ref.py`. For `perf stat -e task-clock`, `STAGE N raw`
//! runs STAGE N times without timing (subtract the `none` stage's setup).

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

#[path = "common/cpu_time.rs"]
mod cpu_time;
use cpu_time::thread_cpu_ns;

use std::hint::black_box;
use tireeye_measure::adaptive::{SearchParams, search};
use tireeye_measure::band::SmoothedBand;
use tireeye_measure::blur::{gaussian_blur, gaussian_blur_into};
use tireeye_measure::canny::{
    Gradients, Hysteresis, KEEP_SURVIVOR, SEED_FLOOR, Suppressed, sobel_into, sobel_suppress_into,
    suppress_into,
};
use tireeye_measure::curves::link;
use tireeye_measure::groove::{SobelAt, locate_traced, plan_refinement};
use tireeye_measure::median::{median_filter_into, median3, median5};
use tireeye_measure::outline::{trace, trace_both};
use tireeye_measure::smooth::median_gaussian_into;
use tireeye_measure::{GrayImage, MeasureConfig, Measurer, OutlineMode};

#[path = "../tests/common/synth.rs"]
#[allow(unused_imports)]
mod synth;

/// Batches per stage; the median batch is reported.
const BATCHES: usize = 7;

/// Least CPU time of one batch: 2 % of a batch is one 4 ms tick.
const MIN_BATCH_NS: u64 = 200_000_000;

/// The stages, in pipeline order.
const STAGES: [&str; 23] = [
    "median3",
    "median3_into",
    "median5",
    "median5_into",
    "gauss",
    "gauss_into",
    "smooth_composed",
    "smooth_fused",
    "sobel",
    "nms",
    "sobel_nms",
    "hyst",
    "hyst_low",
    "canny",
    "adaptive",
    "curves",
    "outline_map",
    "trace",
    "outline",
    "outline_band",
    "whole_curves",
    "whole",
    "whole_path_canny",
];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let stage = args.get(1).map(String::as_str).unwrap_or("all");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let raw = args.get(3).is_some_and(|s| s == "raw");
    let img = synth::Scene::full_hd().draw();
    let png =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-frame-1080p.png");
    if !raw && !png.exists() {
        synth::save_png(&img, &png);
    }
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
    let r = search(&g, &s, p, &mut hy);
    println!(
        "1920x1080 frame: {} NMS candidates, adaptive {:?}",
        s.candidates.len(),
        r
    );
    let at_least = |t: usize| s.hist[t..].iter().map(|&c| c as usize).sum::<usize>();
    println!(
        "survivors weaker than {SEED_FLOOR} (counted only): {}; with strength >= 8, 16, 32: {} {} {}",
        s.weak,
        at_least(8),
        at_least(16),
        at_least(32)
    );
    // Fingerprint of every NMS output and of two hysteresis runs, to check
    // that a faster kernel gives bit-identical results.
    let fnv = |h: u64, v: u64| (h ^ v).wrapping_mul(0x0100_0000_01b3);
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    // (The survivor bit alone: the hash of the 0/1 map NMS wrote before
    // keep bytes carried the strong bit too.)
    for &k in &s.keep {
        h = fnv(h, u64::from(k & KEEP_SURVIVOR));
    }
    for (&c, &m) in s.candidates.iter().zip(&s.candidate_mag2) {
        h = fnv(fnv(h, u64::from(c)), u64::from(m));
    }
    for &c in &s.hist {
        h = fnv(h, u64::from(c));
    }
    h = fnv(h, s.weak as u64);
    let mut edge_sums = Vec::new();
    for (lo, hi) in [(50.0, 100.0), (3.0, 6.0)] {
        let mut hy2 = Hysteresis::default();
        hy2.run(&g, &s, lo, hi);
        let mut e = hy2.edges.clone();
        e.sort_unstable();
        for &i in &e {
            h = fnv(h, u64::from(i));
        }
        edge_sums.push(e.len());
    }
    println!("fingerprint {h:016x}, edges at 50/100 and 3/6: {edge_sums:?}");
    // The fused Sobel + NMS must give the separate passes' survivors, and
    // the curves of the searched edges a fixed fingerprint.
    let (mut g2, mut s2) = (Gradients::default(), Suppressed::default());
    sobel_suppress_into(&smooth, &mut g2, &mut s2);
    let fused_same = (
        &s2.keep,
        &s2.candidates,
        &s2.candidate_mag2,
        &s2.hist,
        s2.weak,
    ) == (&s.keep, &s.candidates, &s.candidate_mag2, &s.hist, s.weak)
        && g2.mag2 == g.mag2;
    let c = link(
        &hy.edges,
        img.width(),
        cfg.gap_px,
        cfg.min_curve_px(img.height()),
    );
    let mut hc = 0xcbf2_9ce4_8422_2325u64;
    for (&p, &l) in c.pixels.iter().zip(&c.labels) {
        hc = fnv(fnv(hc, u64::from(p)), u64::from(l));
    }
    println!(
        "fused Sobel + NMS same as the separate passes: {fused_same}; curves {} ({} px), fingerprint {hc:016x}",
        c.lengths.len(),
        c.pixels.len()
    );
    let op = cfg.outline_params(img.height());
    let gp = cfg.groove_params(img.height());
    let mut m = Measurer::new();
    let cfg_curves = MeasureConfig {
        outline: OutlineMode::Curves,
        ..cfg.clone()
    };
    let map = op.boundary_map(&smooth);
    let cfg_path_canny = MeasureConfig {
        path_canny: true,
        ..cfg.clone()
    };
    // How much of the frame the bands around the two traced paths smooth.
    let mut band_px = Vec::new();
    for pol in [
        tireeye_measure::outline::Polarity::BrighterAbove,
        tireeye_measure::outline::Polarity::BrighterBelow,
    ] {
        if let Some(path) = trace(&map, pol, op) {
            let reach = tireeye_measure::groove::refinement_reach(op);
            let band = SmoothedBand::around(&img, cfg.smoothing(), &path, reach);
            let mut out = Vec::new();
            for (x, y0, y1) in plan_refinement(&path, img.width(), img.height(), reach) {
                tireeye_measure::groove::GradientAt::column(&band, x, y0, y1, &mut out);
            }
            band_px.push(band.smoothed_pixels() as f64 / (img.width() * img.height()) as f64);
        }
    }
    println!("bands smooth {band_px:.3?} of the frame");
    let (mut reused, mut reused_med, mut reused_scratch) =
        (GrayImage::default(), GrayImage::default(), Vec::new());
    let mut call = |stage: &str| match stage {
        "median3" => drop(black_box(median3(&img))),
        "median5" => drop(black_box(median5(&img))),
        // Into buffers reused from call to call, as the pipeline does.
        "median3_into" => median_filter_into(black_box(&img), 3, &mut reused),
        "median5_into" => median_filter_into(black_box(&img), 5, &mut reused),
        "gauss" => drop(black_box(gaussian_blur(&med, cfg.gaussian_sigma))),
        "gauss_into" => gaussian_blur_into(
            black_box(&med),
            cfg.gaussian_sigma,
            &mut reused,
            &mut reused_scratch,
        ),
        // The frame's smoothing: median 5×5 then Gaussian, into reused
        // buffers, composed (the median image in memory) and fused.
        "smooth_composed" => {
            median_filter_into(black_box(&img), 5, &mut reused_med);
            gaussian_blur_into(
                &reused_med,
                cfg.gaussian_sigma,
                &mut reused,
                &mut reused_scratch,
            )
        }
        "smooth_fused" => median_gaussian_into(
            black_box(&img),
            5,
            cfg.gaussian_sigma,
            None,
            &mut reused,
            &mut reused_scratch,
        ),
        "sobel" => sobel_into(&smooth, &mut g),
        "nms" => suppress_into(&g, &mut s),
        "sobel_nms" => sobel_suppress_into(&smooth, &mut g, &mut s),
        "hyst" => {
            black_box(hy.run(&g, &s, 50.0, 100.0));
        }
        "canny" => {
            sobel_suppress_into(&smooth, &mut g, &mut s);
            black_box(hy.run(&g, &s, 50.0, 100.0));
        }
        "hyst_low" => {
            black_box(hy.run(&g, &s, 3.0, 6.0));
        }
        "adaptive" => {
            black_box(search(&g, &s, p, &mut hy));
        }
        "curves" => drop(black_box(link(
            &hy.edges,
            img.width(),
            cfg.gap_px,
            cfg.min_curve_px(img.height()),
        ))),
        "outline_map" => drop(black_box(op.boundary_map(&smooth))),
        "trace" => drop(black_box(trace_both(&map, op))),
        "outline" => drop(black_box(locate_traced(
            &smooth,
            &img,
            |_, _| SobelAt(&smooth),
            gp,
            op,
        ))),
        "outline_band" => drop(black_box(locate_traced(
            &img,
            &img,
            |path, reach| SmoothedBand::around(&img, cfg.smoothing(), path, reach),
            gp,
            op,
        ))),
        "whole" => drop(black_box(m.measure(&img, &cfg))),
        "whole_curves" => drop(black_box(m.measure(&img, &cfg_curves))),
        "whole_path_canny" => drop(black_box(m.measure(&img, &cfg_path_canny))),
        _ => {}
    };
    if raw {
        for _ in 0..n {
            call(stage);
        }
        return;
    }
    let stages: Vec<&str> = if stage == "all" {
        STAGES.to_vec()
    } else {
        vec![stage]
    };
    for st in stages {
        // Calibrate: batches of at least MIN_BATCH_NS of CPU time, since the
        // kernel may account CPU time in scheduler ticks (4 ms).
        let t0 = thread_cpu_ns();
        let mut warm = 0usize;
        while thread_cpu_ns() - t0 < MIN_BATCH_NS / 4 || warm < 2 {
            call(st);
            warm += 1;
        }
        let est_ns = (thread_cpu_ns() - t0) / warm as u64;
        let n = n.max((MIN_BATCH_NS / est_ns.max(1)) as usize + 1);
        let mut per_call: Vec<f64> = (0..BATCHES)
            .map(|_| {
                let t0 = thread_cpu_ns();
                for _ in 0..n {
                    call(st);
                }
                (thread_cpu_ns() - t0) as f64 / n as f64 / 1e6
            })
            .collect();
        per_call.sort_by(f64::total_cmp);
        println!(
            "{st:12} {:7.3} ms/call CPU (median of {BATCHES}×{n}; min {:.3})",
            per_call[BATCHES / 2],
            per_call[0]
        );
    }
}
