//! Stage timings of the measurement on a drawn 1920×1080 frame, single-threaded.
//!
//! `cargo bench -p tireeye-measure --bench pipeline`. The frame (dark tire
//! below a lighter textured road, a 140 px notch, 1° rotation, blur, noise)
//! is also written to `target/bench-frame-1080p.png` for
//! `benches/opencv_ref.py`, which times OpenCV on the same image.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tireeye_measure::adaptive::{SearchParams, search};
use tireeye_measure::blur::gaussian_blur;
use tireeye_measure::canny::{Gradients, Hysteresis, Suppressed, sobel_into, suppress_into};
use tireeye_measure::curves::link;
use tireeye_measure::groove::{GrooveParams, locate};
use tireeye_measure::median::{median3, median5};
use tireeye_measure::{MeasureConfig, Measurer};

#[path = "../tests/common/synth.rs"]
#[allow(dead_code, unused_imports)]
mod synth;

fn bench(c: &mut Criterion) {
    let img = synth::Scene::full_hd().draw();
    let png = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-frame-1080p.png");
    synth::save_png(&img, &png);
    let cfg = MeasureConfig::default();

    let mut group = c.benchmark_group("1080p");
    group.sample_size(30);
    group.bench_function("median3", |b| b.iter(|| median3(black_box(&img))));
    group.bench_function("median5", |b| b.iter(|| median5(black_box(&img))));
    let med = median5(&img);
    group.bench_function("gaussian_sigma1.4", |b| b.iter(|| gaussian_blur(black_box(&med), 1.4)));
    let smooth = gaussian_blur(&med, 1.4);
    let (mut g, mut s, mut hy) = (Gradients::default(), Suppressed::default(), Hysteresis::default());
    group.bench_function("sobel", |b| b.iter(|| sobel_into(black_box(&smooth), &mut g)));
    sobel_into(&smooth, &mut g);
    group.bench_function("nms", |b| b.iter(|| suppress_into(black_box(&g), &mut s)));
    suppress_into(&g, &mut s);
    group.bench_function("hysteresis_50_100", |b| b.iter(|| hy.run(&g, &s, 50.0, 100.0)));
    group.bench_function("canny_once_50_100", |b| {
        b.iter(|| {
            sobel_into(black_box(&smooth), &mut g);
            suppress_into(&g, &mut s);
            hy.run(&g, &s, 50.0, 100.0)
        })
    });
    let params = SearchParams {
        lo: cfg.intensity_lo,
        hi: cfg.intensity_hi,
        ratio: cfg.low_high_ratio,
        max_tries: cfg.max_tries,
    };
    group.bench_function("adaptive_search", |b| b.iter(|| search(&g, &s, params, &mut hy)));
    let r = search(&g, &s, params, &mut hy);
    eprintln!("adaptive: {r:?}");
    group.bench_function("curves", |b| {
        b.iter(|| link(black_box(&hy.edges), img.width, cfg.gap_px, cfg.min_curve_px))
    });
    let curves = link(&hy.edges, img.width, cfg.gap_px, cfg.min_curve_px);
    let gp = GrooveParams {
        min_depth_px: cfg.min_groove_depth_px,
        min_width_px: cfg.min_groove_width_px,
        wall_margin_frac: cfg.wall_margin_frac,
        outlier_px: cfg.fit_outlier_px,
    };
    group.bench_function("groove", |b| b.iter(|| locate(black_box(&curves), &g, gp)));
    let mut m = Measurer::new();
    let fm = m.measure(&img, &cfg);
    eprintln!("whole pipeline result: dp_px {:?} (drawn 140), {} tries, intensity {:.4}", fm.dp_px, fm.tries, fm.edge_intensity);
    group.bench_function("whole_pipeline", |b| b.iter(|| m.measure(black_box(&img), &cfg)));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
