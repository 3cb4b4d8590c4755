//! Render frames/s at 1080p with every setup-III effect on: the
//! sub-frame renders of one frame (motion blur), then the sensor pipeline
//! (defocus, soiling, noise, tone, JPEG), as the dataset writer does them
//! (here in one thread: the writer overlaps develop with the next renders).
//! The scene is sequence 0 of `scenarios/setup-iii.toml` as the scenario
//! draws it (speed, exposure, camera height, light, every effect); a second
//! case switches defocus off to show its share, and the reference case
//! renders every sub-frame multisampled instead of jittering all but the
//! middle one at one sample per pixel
//! (`tireeye_sim::effects::motion_blur::subframe_jitter`): the ratio of the
//! two is the jittered sub-frames' speed-up, measured in the same run.
//!
//! `cargo bench -p tireeye-sim --bench effects_render`; frames/s = 1 / time.
//!
//! On a shared machine wall time is noisy; CPU time is not. With
//! `EFFECTS_BENCH_FRAMES=N` the bench skips criterion, renders and develops
//! N frames of the all-effects case and prints the process CPU time
//! (user + system, all threads, lavapipe's included) per frame and per
//! stage: the sub-frame renders, `develop`, and defocus alone (axial depth
//! from the distance map and the blur, as `develop` runs them, once more on
//! the same frame), for the jittered and the all-multisampled sub-frames,
//! and their ratio —
//!
//! ```text
//! EFFECTS_BENCH_FRAMES=4 NODEVICE_SELECT=1 \
//!     cargo bench -p tireeye-sim --bench effects_render
//! ```
#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: benchmark

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group};
use tireeye_sim::effects::{LinearImage, defocus};
use tireeye_sim::io::dataset::{render_options, sequence_scene};
use tireeye_sim::model::SceneModel;
use tireeye_sim::pipeline::{SensorPipeline, frame_seed};
use tireeye_sim::render::{RenderedFrame, Renderer};
use tireeye_sim::scenario::{Scenario, SequenceParams};

/// Clock ticks per second of `/proc/self/stat` (Linux's `USER_HZ`).
const USER_HZ: f64 = 100.0;

/// CPU time of the whole process so far (user + system, every thread), s.
fn process_cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("Linux /proc");
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = &stat[stat.rfind(')').expect("stat format") + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    ticks / USER_HZ
}

fn setup_iii() -> SequenceParams {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-iii.toml");
    Scenario::load(&path).unwrap().sequence(0).unwrap()
}

struct Case {
    model: SceneModel,
    renderer: Renderer,
    pipe: SensorPipeline,
    seed: u64,
    /// Jitter sub-frames as the dataset writer does (false: the reference,
    /// every sub-frame multisampled).
    jitter: bool,
}

fn case(p: &SequenceParams, name: &str, jitter: bool) -> Case {
    let model = SceneModel::new(p).unwrap();
    let mut renderer = Renderer::new(&render_options(p)).unwrap();
    renderer
        .load_sequence(&sequence_scene(&model).unwrap())
        .unwrap();
    let pipe = SensorPipeline::new(&model).unwrap();
    let per_frame: Vec<usize> = (0..model.frame_count())
        .map(|f| pipe.subframes_at(f))
        .collect();
    eprintln!(
        "{name}: {}x{}, {:.2} km/h ({:?}), tread blur {:.1} px, sub-frames per frame {per_frame:?} \
         (mean {:.1}), exposure {:.4} s, ISO {:.0}, adapter {:?}",
        p.camera.width,
        p.camera.height,
        p.motion.speed_kmh,
        p.motion.profile,
        pipe.blur_px(),
        per_frame.iter().sum::<usize>() as f64 / per_frame.len() as f64,
        pipe.exposure().exposure_s,
        pipe.exposure().iso,
        renderer.adapter_summary().name
    );
    Case {
        model,
        renderer,
        pipe,
        seed: p.seed,
        jitter,
    }
}

impl Case {
    fn render(&mut self, f: usize) -> Vec<RenderedFrame> {
        self.pipe
            .subframe_renders(&self.model, f)
            .iter()
            .map(|&(t, jitter)| {
                self.renderer
                    .render_subframe(
                        &self.model.subframe_scene(t),
                        jitter.filter(|_| self.jitter),
                    )
                    .unwrap()
            })
            .collect()
    }
}

fn bench(c: &mut Criterion) {
    let p = setup_iii();
    for (name, defocus, jitter) in [
        ("setup_iii_all", true, true),
        ("setup_iii_all_multisampled_subframes", true, false),
        ("setup_iii_no_defocus", false, true),
    ] {
        let mut q = p.clone();
        q.effects.defocus.enabled = defocus;
        let mut cs = case(&q, name, jitter);
        let mut f = 0;
        c.bench_function(&format!("frame_1080p_{name}"), |b| {
            b.iter(|| {
                let subs = cs.render(f);
                let d = cs.pipe.develop(&subs, frame_seed(cs.seed, f)).unwrap();
                f = (f + 1) % cs.model.frame_count();
                d
            });
        });
    }
}

/// `EFFECTS_BENCH_FRAMES=N`: CPU time per frame and stage, jittered
/// sub-frames against all multisampled, and their ratio.
fn cpu_times(n: usize) {
    let jittered = cpu_time_per_frame(n, "setup_iii_all", true);
    let reference = cpu_time_per_frame(n, "setup_iii_all_multisampled_subframes", false);
    eprintln!(
        "jittered sub-frames: {:.2}x the frames per CPU-second of all-multisampled ones \
         ({:.0} against {:.0} ms CPU per frame)",
        reference / jittered,
        1e3 * jittered,
        1e3 * reference
    );
}

/// CPU s per frame (sub-frame renders + develop) over `n` frames.
fn cpu_time_per_frame(n: usize, name: &str, jitter: bool) -> f64 {
    let p = setup_iii();
    let mut cs = case(&p, name, jitter);
    let intr = cs.model.camera().intrinsics;
    let t = process_cpu_s();
    let axial = defocus::AxialDepth::new(&intr);
    eprintln!(
        "axial-depth factors (once per sequence): {:.0} ms CPU",
        1e3 * (process_cpu_s() - t)
    );
    let (mut render_s, mut develop_s, mut defocus_s) = (0.0, 0.0, 0.0);
    let wall = Instant::now();
    for f in 0..n {
        let t0 = process_cpu_s();
        let subs = cs.render(f % cs.model.frame_count());
        let t1 = process_cpu_s();
        black_box(cs.pipe.develop(&subs, frame_seed(cs.seed, f)).unwrap());
        let t2 = process_cpu_s();
        // Defocus alone, on the middle sub-frame as develop uses it.
        let mid = &subs[subs.len() / 2];
        let img = LinearImage::from_srgb8_rgb(mid.width, mid.height, &mid.rgb).unwrap();
        let t3 = process_cpu_s();
        let z = axial.apply(mid.depth.as_ref().unwrap()).unwrap();
        black_box(defocus::defocus(&img, &z, intr.fx, &p.effects.defocus).unwrap());
        let t4 = process_cpu_s();
        render_s += t1 - t0;
        develop_s += t2 - t1;
        defocus_s += t4 - t3;
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let per = |s: f64| 1e3 * s / n as f64;
    eprintln!(
        "{name}: {n} frames, CPU ms per frame: sub-frame renders {:.0}, develop {:.0} (of which defocus {:.0}), \
         frame {:.0} => {:.3} frames/s per CPU-second; wall {:.0} ms per frame (defocus run twice)",
        per(render_s),
        per(develop_s),
        per(defocus_s),
        per(render_s + develop_s),
        n as f64 / (render_s + develop_s),
        per(wall_s),
    );
    (render_s + develop_s) / n as f64
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    targets = bench
}

fn main() {
    if let Ok(n) = std::env::var("EFFECTS_BENCH_FRAMES") {
        cpu_times(n.parse().expect("EFFECTS_BENCH_FRAMES: a frame count"));
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
