//! Frames per second of the renderer at 1920×1080 with 4× MSAA, lens
//! distortion, the sun's shadow map, the wheel arch and a tire-like mesh of
//! ≈ 350 k vertices, including readback, pipelined as the dataset writer
//! uses it (up to `READBACK_SLOTS` frames in flight). The reference in the
//! same group is the unpipelined loop (submit, wait, collect).
//!
//! `cargo bench -p tireeye-sim --bench render`; each iteration is one frame,
//! so criterion's throughput (elements/s) is frames per second.
//!
//! On a shared machine wall time is noisy; CPU time is not. With
//! `RENDER_BENCH_FRAMES=N` (and optionally `RENDER_BENCH_SUN=0` for the
//! indoor case, `RENDER_BENCH_DIST=0` for a distortion-free lens) the bench
//! skips criterion, renders N frames of the pipelined RGB loop and exits, so
//! that `perf stat -e task-clock` of runs with N and with 0 frames gives the
//! CPU time per frame as the difference over N:
//!
//! ```text
//! cargo bench -p tireeye-sim --bench render --no-run
//! for n in 0 30; do RENDER_BENCH_FRAMES=$n perf stat -e task-clock \
//!     target/release/deps/render-<hash> --bench; done
//! ```
#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: benchmark

#[path = "../tests/render_support/mod.rs"]
mod render_support;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group};
use glam::DVec3;
use render_support::*;
use tireeye_sim::assets::{ARCH_FILE, ArchPlacement, assets_dir, wheel_arch};
use tireeye_sim::camera::Tilt;
use tireeye_sim::render::{READBACK_SLOTS, RenderOptions, Renderer};
use tireeye_sim::road::{DEFAULT_SIZE_TEXELS, DEFAULT_TEXEL_MM, RoadKind, road_texture};
use tireeye_sim::scene::{FrameScene, Light};

/// Around the circumference and across each rib: 2049 rings × 171
/// vertices ≈ 350 k vertices, 0.7 M triangles.
const SEGMENTS: usize = 2048;
const ACROSS: usize = 79;
/// Frames per wheel turn in the frame cycle (wheel angle varies per frame).
const CYCLE: usize = 30;

fn env_flag(name: &str) -> bool {
    std::env::var(name).map_or(true, |v| v != "0")
}

fn setup(write_mask: bool, write_depth: bool) -> (Renderer, Vec<FrameScene>) {
    let tire = TireLike::default();
    let dist = if env_flag("RENDER_BENCH_DIST") {
        [-0.08, 0.02, 0.0015, -0.001, 0.0]
    } else {
        [0.0; 5]
    };
    let cam = wheel_well_camera(&tire, 1920, 1080, 150.0, dist, Tilt::default());
    let centre = DVec3::new(0.0, 0.0, tire.radius_mm);
    let place = ArchPlacement::new(centre, tire.radius_mm, tire.width_mm)
        .enclosing_camera(cam.centre_world());
    let arch = wheel_arch(&assets_dir().join(ARCH_FILE), &place).unwrap();
    let mesh = tire.mesh(SEGMENTS, ACROSS);
    eprintln!(
        "tire-like mesh: {} vertices, {} triangles",
        mesh.positions.len(),
        mesh.indices.len() / 3
    );
    let road = road_texture(RoadKind::Asphalt, 7, DEFAULT_SIZE_TEXELS, DEFAULT_TEXEL_MM);
    let opts = RenderOptions {
        width: 1920,
        height: 1080,
        supersample: 1,
        write_mask,
        write_depth,
        shadow_map_size: 2048,
    };
    let mut r = Renderer::with_context(gpu().clone(), &opts).unwrap();
    r.load_sequence(&sequence(mesh, vec![arch], road)).unwrap();
    let light = Light {
        sun_dir: sun_dir(30.0, 150.0),
        sun_intensity: if env_flag("RENDER_BENCH_SUN") {
            1.0
        } else {
            0.0
        },
        ambient: 0.35,
        exposure: 2.5,
        illuminator: 0.0,
    };
    let frames = (0..CYCLE)
        .map(|i| {
            let mut f = frame(cam, &tire, light);
            f.wheel_angle = 0.01 * i as f64;
            f.road_offset.x = 0.3 * i as f64;
            f
        })
        .collect();
    (r, frames)
}

fn pipelined(r: &mut Renderer, frames: &[FrameScene], iters: u64) -> Duration {
    let start = Instant::now();
    for i in 0..iters as usize {
        r.submit(&frames[i % frames.len()]).unwrap();
        if r.in_flight() >= READBACK_SLOTS - 1 {
            black_box(r.collect().unwrap());
        }
    }
    while r.in_flight() > 0 {
        black_box(r.collect().unwrap());
    }
    start.elapsed()
}

fn unpipelined(r: &mut Renderer, frames: &[FrameScene], iters: u64) -> Duration {
    let start = Instant::now();
    for i in 0..iters as usize {
        black_box(r.render(&frames[i % frames.len()]).unwrap());
    }
    start.elapsed()
}

fn bench_render(c: &mut Criterion) {
    let mut group = c.benchmark_group("render_1080p_msaa4");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(3))
        .measurement_time(Duration::from_secs(20));
    group.throughput(Throughput::Elements(1));
    let (mut r, frames) = setup(false, false);
    eprintln!("adapter: {:?}", r.adapter_summary());
    group.bench_function("rgb_pipelined", |b| {
        b.iter_custom(|n| pipelined(&mut r, &frames, n))
    });
    group.bench_function("rgb_unpipelined", |b| {
        b.iter_custom(|n| unpipelined(&mut r, &frames, n))
    });
    drop(r);
    let (mut r, frames) = setup(true, true);
    group.bench_function("rgb_mask_depth_pipelined", |b| {
        b.iter_custom(|n| pipelined(&mut r, &frames, n))
    });
    group.finish();
}

criterion_group!(benches, bench_render);

fn main() {
    if let Ok(n) = std::env::var("RENDER_BENCH_FRAMES") {
        let n: u64 = n.parse().expect("RENDER_BENCH_FRAMES: a frame count");
        let (mut r, frames) = setup(false, false);
        let took = pipelined(&mut r, &frames, n);
        eprintln!("{n} frames in {took:?} (wall)");
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
