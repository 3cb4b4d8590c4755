//! Stage timings of the measurement on a drawn 1920×1080 frame, single-threaded.
//!
//! `cargo bench -p tireeye-measure --bench pipeline`. The frame (dark tire
//! below a lighter textured road, a 140 px notch, 1° rotation, blur, noise)
//! is also written to `target/bench-frame-1080p.png` for
//! `benches/opencv_ref.py`, which times OpenCV on the same image. With
//! `--features kornia-bench` the group also times kornia-imgproc 0.2.

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tireeye_measure::adaptive::{SearchParams, search};
use tireeye_measure::band::SmoothedBand;
use tireeye_measure::blur::{gaussian_blur, gaussian_blur_into};
use tireeye_measure::canny::{
    Gradients, Hysteresis, Suppressed, sobel_into, sobel_suppress_into, suppress_into,
};
use tireeye_measure::curves::link;
use tireeye_measure::groove::{SobelAt, locate, locate_traced};
use tireeye_measure::median::{median_filter_into, median3, median5};
use tireeye_measure::outline::trace_both;
use tireeye_measure::smooth::median_gaussian_into;
use tireeye_measure::{GrayImage, MeasureConfig, Measurer, OutlineMode};

#[path = "../tests/common/synth.rs"]
#[allow(unused_imports)]
mod synth;

fn bench(c: &mut Criterion) {
    // Single-threaded, kornia included (it parallelises rows with rayon).
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global();
    let img = synth::Scene::full_hd().draw();
    let png =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-frame-1080p.png");
    synth::save_png(&img, &png);
    let cfg = MeasureConfig::default();

    let mut group = c.benchmark_group("1080p");
    group.sample_size(30);
    group.bench_function("median3", |b| b.iter(|| median3(black_box(&img))));
    group.bench_function("median5", |b| b.iter(|| median5(black_box(&img))));
    let med = median5(&img);
    group.bench_function("gaussian_sigma1.4", |b| {
        b.iter(|| gaussian_blur(black_box(&med), 1.4))
    });
    // The frame's smoothing into reused buffers: the two kernels one after
    // the other (the median image through memory), and fused.
    let (mut med_buf, mut out_buf, mut scratch) =
        (GrayImage::default(), GrayImage::default(), Vec::new());
    group.bench_function("median5_then_gaussian", |b| {
        b.iter(|| {
            median_filter_into(black_box(&img), 5, &mut med_buf);
            gaussian_blur_into(&med_buf, 1.4, &mut out_buf, &mut scratch);
        })
    });
    group.bench_function("median5_gaussian_fused", |b| {
        b.iter(|| median_gaussian_into(black_box(&img), 5, 1.4, None, &mut out_buf, &mut scratch))
    });
    let smooth = gaussian_blur(&med, 1.4);
    let (mut g, mut s, mut hy) = (
        Gradients::default(),
        Suppressed::default(),
        Hysteresis::default(),
    );
    group.bench_function("sobel", |b| {
        b.iter(|| sobel_into(black_box(&smooth), &mut g))
    });
    sobel_into(&smooth, &mut g);
    group.bench_function("nms", |b| b.iter(|| suppress_into(black_box(&g), &mut s)));
    suppress_into(&g, &mut s);
    group.bench_function("sobel_nms_fused", |b| {
        b.iter(|| sobel_suppress_into(black_box(&smooth), &mut g, &mut s))
    });
    group.bench_function("hysteresis_50_100", |b| {
        b.iter(|| hy.run(&g, &s, 50.0, 100.0))
    });
    group.bench_function("canny_once_50_100", |b| {
        b.iter(|| {
            sobel_suppress_into(black_box(&smooth), &mut g, &mut s);
            hy.run(&g, &s, 50.0, 100.0)
        })
    });
    let params = SearchParams {
        lo: cfg.intensity_lo,
        hi: cfg.intensity_hi,
        ratio: cfg.low_high_ratio,
        max_tries: cfg.max_tries,
    };
    group.bench_function("adaptive_search", |b| {
        b.iter(|| search(&g, &s, params, &mut hy))
    });
    let r = search(&g, &s, params, &mut hy);
    eprintln!("adaptive: {r:?}");
    group.bench_function("curves", |b| {
        b.iter(|| {
            link(
                black_box(&hy.edges),
                img.width(),
                cfg.gap_px,
                cfg.min_curve_px(img.height()),
            )
        })
    });
    let curves = link(
        &hy.edges,
        img.width(),
        cfg.gap_px,
        cfg.min_curve_px(img.height()),
    );
    let gp = cfg.groove_params(img.height());
    // `g` holds only strengths after the fused Sobel+NMS: the search reads
    // its gradients on demand.
    group.bench_function("groove", |b| {
        b.iter(|| locate(black_box(&curves), &SobelAt(&smooth), &img, gp))
    });
    // The traced outline (the default `outline = "path"`): its map (of
    // the smoothed frame, `outline_map_smoothing = "full"`), the trace of
    // both polarities, and the whole traced groove search; and with the
    // raw frame's map and only the bands around the paths smoothed
    // (`outline_map_smoothing = "none"`).
    let op = cfg.outline_params(img.height());
    let map = op.boundary_map(&smooth);
    group.bench_function("outline_map", |b| {
        b.iter(|| op.boundary_map(black_box(&smooth)))
    });
    group.bench_function("outline_trace", |b| {
        b.iter(|| trace_both(black_box(&map), op))
    });
    group.bench_function("groove_traced", |b| {
        b.iter(|| locate_traced(black_box(&smooth), &img, |_, _| SobelAt(&smooth), gp, op))
    });
    let smoothing = cfg.smoothing();
    group.bench_function("groove_traced_band", |b| {
        b.iter(|| {
            locate_traced(
                black_box(&img),
                &img,
                |path, reach| SmoothedBand::around(&img, smoothing, path, reach),
                gp,
                op,
            )
        })
    });
    let mut m = Measurer::new();
    let fm = m.measure(&img, &cfg);
    eprintln!(
        "whole pipeline result: dp_px {:?} (drawn 140), {} tries, intensity {:?}",
        fm.dp_px, fm.tries, fm.edge_intensity
    );
    group.bench_function("whole_pipeline", |b| {
        b.iter(|| m.measure(black_box(&img), &cfg))
    });
    // The paper's outline (edge curves), without the traced-outline stage.
    let cfg_curves = MeasureConfig {
        outline: OutlineMode::Curves,
        ..cfg.clone()
    };
    group.bench_function("whole_pipeline_curves", |b| {
        b.iter(|| m.measure(black_box(&img), &cfg_curves))
    });
    // The traced outline with the adaptive Canny it does not use (and the
    // whole frame smoothed for it): `path_canny = true`.
    let cfg_path_canny = MeasureConfig {
        path_canny: true,
        ..cfg.clone()
    };
    group.bench_function("whole_pipeline_path_canny", |b| {
        b.iter(|| m.measure(black_box(&img), &cfg_path_canny))
    });

    #[cfg(feature = "kornia-bench")]
    kornia(&mut group, &img, &med, &smooth);
    group.finish();
}

/// kornia-imgproc 0.2 (the pure-Rust peer) on the same frame, in the same group.
#[cfg(feature = "kornia-bench")]
fn kornia(
    group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    img: &tireeye_measure::GrayImage,
    med: &tireeye_measure::GrayImage,
    smooth: &tireeye_measure::GrayImage,
) {
    use kornia_image::{Image, ImageSize};
    let size = ImageSize {
        width: img.width(),
        height: img.height(),
    };
    if let (Ok(k_src), Ok(mut k_dst)) = (
        Image::<u8, 1>::new(size, img.data().to_vec()),
        Image::<u8, 1>::new(size, vec![0; img.data().len()]),
    ) {
        group.bench_function("kornia_median5", |b| {
            b.iter(|| kornia_imgproc::filter::median_blur(black_box(&k_src), &mut k_dst, 5))
        });
        let smooth_k = Image::<u8, 1>::new(size, smooth.data().to_vec());
        if let Ok(smooth_k) = smooth_k {
            group.bench_function("kornia_canny_50_100_l2", |b| {
                b.iter(|| {
                    kornia_imgproc::canny::canny(
                        black_box(&smooth_k),
                        &mut k_dst,
                        50.0,
                        100.0,
                        true,
                    )
                })
            });
        }
        let f: Vec<f32> = med.data().iter().map(|&v| f32::from(v)).collect();
        if let (Ok(k_f), Ok(mut k_fd)) = (
            Image::<f32, 1>::new(size, f),
            Image::<f32, 1>::new(size, vec![0.0; img.data().len()]),
        ) {
            group.bench_function("kornia_gaussian_f32_9x9", |b| {
                b.iter(|| {
                    kornia_imgproc::filter::gaussian_blur(
                        black_box(&k_f),
                        &mut k_fd,
                        (9, 9),
                        (1.4, 1.4),
                    )
                })
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
