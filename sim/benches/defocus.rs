//! CPU cost of the thin-lens defocus on one 1080p frame whose
//! depth map is shaped like setup III's (a sharp band of tread at the focus
//! distance, the tire curving away above it, the road behind from 110 mm to
//! far away below): `cargo bench -p tireeye-sim --bench defocus`.
//!
//! With `DEFOCUS_BENCH_FRAMES=N` the bench skips criterion, runs N frames
//! and prints the process CPU time (user + system, all threads) per frame,
//! which on a shared machine is steadier than wall time.
#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: benchmark

use std::hint::black_box;

use criterion::{Criterion, criterion_group};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tireeye_sim::effects::LinearImage;
use tireeye_sim::effects::defocus::{DefocusConfig, defocus};

/// Clock ticks per second of `/proc/self/stat` (Linux's `USER_HZ`).
const USER_HZ: f64 = 100.0;
const WIDTH: u32 = 1920;
const HEIGHT: u32 = 1080;
/// Focal length of a 65° horizontal field of view at 1920 px.
const FX_PX: f64 = 1507.0;

/// CPU time of the whole process so far (user + system, every thread), s.
fn process_cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("Linux /proc");
    let rest = &stat[stat.rfind(')').expect("stat format") + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / USER_HZ
}

/// A noisy image and a setup-III-like axial depth map, mm.
fn frame() -> (LinearImage, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n = (WIDTH * HEIGHT) as usize;
    let data = (0..n * 3).map(|_| rng.random::<f32>()).collect();
    let img = LinearImage::from_raw(WIDTH, HEIGHT, data).unwrap();
    let depth = (0..n)
        .map(|i| {
            let v = (i / WIDTH as usize) as f32 / HEIGHT as f32;
            if v < 0.45 {
                // The tire above the grazing line curves away: 100 → 130 mm.
                100.0 + 30.0 * (0.45 - v) / 0.45
            } else if v < 0.55 {
                100.0
            } else {
                // The road behind: 110 mm at the grazing line to infinity.
                let t = (v - 0.55) / 0.45;
                if t > 0.95 {
                    f32::INFINITY
                } else {
                    110.0 / (1.0 - t)
                }
            }
        })
        .collect();
    (img, depth)
}

fn cfg() -> DefocusConfig {
    DefocusConfig {
        enabled: true,
        ..DefocusConfig::default()
    }
}

fn bench(c: &mut Criterion) {
    let (img, depth) = frame();
    c.bench_function("defocus_1080p_setup_iii_like", |b| {
        b.iter(|| defocus(black_box(&img), &depth, FX_PX, &cfg()).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}

fn main() {
    if let Ok(n) = std::env::var("DEFOCUS_BENCH_FRAMES") {
        let n: usize = n.parse().expect("DEFOCUS_BENCH_FRAMES: a frame count");
        let (img, depth) = frame();
        let t0 = process_cpu_s();
        for _ in 0..n {
            black_box(defocus(&img, &depth, FX_PX, &cfg()).unwrap());
        }
        let cpu_ms = 1e3 * (process_cpu_s() - t0) / n as f64;
        eprintln!("defocus 1080p: {cpu_ms:.0} ms CPU per frame ({n} frames)");
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
