//! Render frames/s at 1080p with every setup-III effect on (issue 5): the
//! sub-frame renders of one frame (motion blur), then the sensor pipeline
//! (defocus, soiling, noise, tone, JPEG), as the dataset writer does them
//! (here in one thread: the writer overlaps develop with the next renders).
//! `cargo bench -p tireeye-sim --bench effects_render`; frames/s = 1 / time.
#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: benchmark

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use tireeye_sim::dataset::{render_options, sequence_scene};
use tireeye_sim::effects::EffectsParams;
use tireeye_sim::model::SceneModel;
use tireeye_sim::pipeline::{SensorPipeline, frame_seed};
use tireeye_sim::render::Renderer;
use tireeye_sim::scenario::{MotionMode, Scenario, Surface};

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-i.toml");
    let mut p = Scenario::load(&path).unwrap().sequence(0).unwrap();
    p.motion.mode = MotionMode::Roll;
    p.surface = Surface::Asphalt;
    p.arch = true;
    p.light.sun_intensity = 1.0;
    p.effects = EffectsParams::setup_iii();
    for (name, defocus) in [("setup_iii_all", true), ("setup_iii_no_defocus", false)] {
        let mut q = p.clone();
        q.effects.defocus.enabled = defocus;
        let model = SceneModel::new(&q).unwrap();
        let mut r = Renderer::new(&render_options(&q)).unwrap();
        r.load_sequence(&sequence_scene(&model).unwrap()).unwrap();
        let pipe = SensorPipeline::new(&model).unwrap();
        eprintln!(
            "{name}: {} sub-frames, exposure {:.4} s, ISO {:.0}",
            pipe.subframes(),
            pipe.exposure().exposure_s,
            pipe.exposure().iso
        );
        let mut f = 0;
        c.bench_function(&format!("frame_1080p_{name}"), |b| {
            b.iter(|| {
                let subs: Vec<_> = pipe
                    .subframe_times(&model, f)
                    .iter()
                    .map(|&t| r.render(&model.subframe_scene(t)).unwrap())
                    .collect();
                let d = pipe.develop(&subs, frame_seed(q.seed, f)).unwrap();
                f = (f + 1) % model.frame_count();
                d
            });
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
