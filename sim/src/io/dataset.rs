//! The dataset writer behind `tireeye render` (DESIGN.md, "Dataset written
//! by tireeye render").
//!
//! ```text
//! DIR/manifest.json                     tool version, scenario, seed, counts, camera model, adapter
//! DIR/shards/K-of-N.json                what the last run of shard K/N rendered, where and how fast
//! DIR/sequences/NNNN/truth.json         per-sequence geometry and truth
//! DIR/sequences/NNNN/frames.jsonl       one JSON line per frame
//! DIR/sequences/NNNN/frames/NNNNNN.png  camera images (.jpg where the sensor compresses)
//! DIR/sequences/NNNN/depth/NNNNNN.exr   optional f32 distance from the camera centre, mm
//! DIR/sequences/NNNN/mask/NNNNNN.png    optional material ids (scene::MaterialId)
//! ```
//!
//! Resumability: a sequence is built in `DIR/.partial/NNNN/` (outside
//! `sequences/`, so nobody reads it as a dataset) and renamed to
//! `DIR/sequences/NNNN` only when every file is in place. Every file is
//! written atomically and durably (`tireeye_fsio`). A rerun skips complete sequences
//! and, inside a partial one, frames whose image is already there; truth is
//! recomputed from geometry, so the result equals an uninterrupted run's.
//!
//! Shards ([`super::shard`]): processes rendering different shards of one
//! dataset may share its folder, at the same time or one after another.
//! Their sequences are disjoint; `manifest.json` is created once, by
//! whichever starts first, and every later run checks that it renders the
//! same scenario, seed and sequence count; each shard records its own run
//! in `shards/`.
//!
//! Pipelining: the renderer keeps frames in flight on the GPU while a
//! writer thread encodes and writes the previous ones; the channel between
//! them is bounded so memory stays flat over long runs.

use std::collections::VecDeque;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, mpsc};
use std::thread;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use tireeye_fsio::{
    AtomicFile, remove_stray_temps, rename_durable, write_atomic, write_atomic_with,
    write_new_atomic,
};

use super::shard::Shard;

use crate::assets::{self, ArchPlacement};
use crate::effects::dirt;
use crate::effects::sensor::Developed;
use crate::error::SimError;
use crate::model::SceneModel;
use crate::pipeline::{SensorPipeline, frame_seed};
use crate::render::{AdapterSummary, RenderOptions, RenderedFrame, Renderer};
use crate::road;
use crate::scenario::{Scenario, SequenceParams};
use crate::scene::SequenceScene;

/// Frames the renderer keeps in flight before the oldest is collected.
const FRAMES_IN_FLIGHT: usize = 2;
/// Rendered frames waiting for the writer thread; bounds memory.
const WRITE_QUEUE: usize = 3;
/// Version of the dataset layout, bumped on incompatible changes.
pub const DATASET_FORMAT: u32 = 1;

/// What `tireeye render` was asked to do.
#[derive(Debug, Clone)]
pub struct RenderRequest {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Number of sequences (default: the scenario's).
    pub sequences: Option<usize>,
    /// Render only this shard's sequences (default: all).
    pub shard: Option<Shard>,
    /// Seed override.
    pub seed: Option<u64>,
    /// Show a progress bar.
    pub progress: bool,
}

/// `manifest.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// Dataset layout version.
    pub format: u32,
    /// `tireeye` version that wrote it.
    pub tool_version: String,
    /// Scenario file as given.
    pub scenario_file: String,
    /// The resolved scenario.
    pub scenario: serde_json::Value,
    /// Scenario seed in force.
    pub seed: u64,
    /// Total sequences in the dataset (all shards).
    pub sequences: usize,
    /// Camera model and conventions.
    pub camera_model: String,
    /// The adapter that rendered (of the run that created the manifest;
    /// each shard's is in `shards/`).
    pub adapter: String,
}

/// `shards/K-of-N.json`: the last run of one shard.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ShardRecord {
    /// `K/N`.
    pub shard: String,
    /// The sequence indices this shard holds.
    pub sequences: Vec<usize>,
    /// Sequences this run rendered; the others were complete already.
    pub rendered_sequences: usize,
    /// Frames this run rendered.
    pub rendered_frames: usize,
    /// Wall time of the run, s.
    pub seconds: f64,
    /// The adapter that rendered.
    pub adapter: String,
    /// `tireeye` version.
    pub tool_version: String,
}

/// What a render run did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RenderSummary {
    /// Sequences rendered in this run.
    pub rendered_sequences: usize,
    /// Sequences skipped because they were complete.
    pub skipped_sequences: usize,
    /// Frames rendered in this run.
    pub rendered_frames: usize,
    /// Wall time of the run, s.
    pub seconds: f64,
    /// Adapter used.
    pub adapter: String,
}

/// Folder name of sequence `index`.
pub fn sequence_dir_name(index: usize) -> String {
    format!("{index:04}")
}

/// File stem of frame `index`.
pub fn frame_stem(index: usize) -> String {
    format!("{index:06}")
}

/// Renders (or completes) a dataset.
pub fn render_dataset(req: &RenderRequest) -> Result<RenderSummary, SimError> {
    let start = Instant::now();
    let mut scenario = Scenario::load(&req.scenario)?;
    if let Some(seed) = req.seed {
        scenario.set_seed(seed)?;
    }
    let total = req.sequences.unwrap_or_else(|| scenario.sequence_count());
    let shard = req.shard.unwrap_or(Shard::ALL);
    let indices: Vec<usize> = (0..total).filter(|&i| shard.holds(i)).collect();

    let out_err = |path: &Path, e: std::io::Error| write_error(path, e);
    fs::create_dir_all(req.out.join("sequences")).map_err(|e| out_err(&req.out, e))?;
    fs::create_dir_all(req.out.join(".partial")).map_err(|e| out_err(&req.out, e))?;

    let params: Vec<SequenceParams> = indices
        .iter()
        .map(|&i| scenario.sequence(i))
        .collect::<Result<_, _>>()?;
    let todo: Vec<(usize, SequenceParams)> = indices
        .iter()
        .copied()
        .zip(params)
        .filter(|(i, _)| {
            !req.out
                .join("sequences")
                .join(sequence_dir_name(*i))
                .is_dir()
        })
        .collect();
    let mut summary = RenderSummary {
        skipped_sequences: indices.len() - todo.len(),
        ..RenderSummary::default()
    };

    let first = todo.first().map(|(_, p)| render_options(p));
    let mut renderer = match first {
        Some(opts) => Some(Renderer::new(&opts)?),
        None => None,
    };
    summary.adapter = renderer
        .as_ref()
        .map(|r| adapter_line(&r.adapter_summary()))
        .unwrap_or_default();

    write_manifest(req, &scenario, total, &summary.adapter)?;

    let total_frames: usize = todo.iter().map(|(_, p)| p.motion.frames).sum();
    let bar = progress_bar(req.progress, total_frames as u64);
    if let Some(renderer) = renderer.as_mut() {
        for (index, params) in &todo {
            summary.rendered_frames += render_sequence(renderer, &req.out, *index, params, &bar)?;
            summary.rendered_sequences += 1;
        }
    }
    bar.finish_and_clear();
    summary.seconds = start.elapsed().as_secs_f64();
    write_shard_record(&req.out, shard, &indices, &summary)?;
    Ok(summary)
}

/// Writes `shards/K-of-N.json` for this run.
fn write_shard_record(
    out: &Path,
    shard: Shard,
    indices: &[usize],
    summary: &RenderSummary,
) -> Result<(), SimError> {
    let dir = out.join("shards");
    fs::create_dir_all(&dir).map_err(|e| write_error(&dir, e))?;
    let path = dir.join(format!("{}-of-{}.json", shard.index, shard.count));
    let record = ShardRecord {
        shard: shard.to_string(),
        sequences: indices.to_vec(),
        rendered_sequences: summary.rendered_sequences,
        rendered_frames: summary.rendered_frames,
        seconds: summary.seconds,
        adapter: summary.adapter.clone(),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
    };
    let bytes = serde_json::to_vec_pretty(&record).map_err(|e| SimError::Dataset {
        path: path.clone(),
        message: e.to_string(),
    })?;
    write_atomic(&path, &bytes).map_err(|e| write_error(&path, e))
}

fn progress_bar(show: bool, len: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "render {bar:40} {pos}/{len} frames  {per_sec}  eta {eta}",
    ) {
        bar.set_style(style);
    }
    bar
}

fn write_manifest(
    req: &RenderRequest,
    scenario: &Scenario,
    total: usize,
    adapter: &str,
) -> Result<(), SimError> {
    let path = req.out.join("manifest.json");
    let manifest = Manifest {
        format: DATASET_FORMAT,
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        scenario_file: req.scenario.display().to_string(),
        scenario: scenario.resolved_json(),
        seed: scenario.seed(),
        sequences: total,
        camera_model: "pinhole + Brown-Conrady [k1,k2,p1,p2,k3], OpenCV conventions: \
                       K, world-to-camera R,t; camera x right, y down, z forward; \
                       pixel centres at integer coordinates; mm"
            .to_string(),
        adapter: adapter.to_string(),
    };
    let bytes = serde_json::to_vec_pretty(&manifest).map_err(|e| SimError::Dataset {
        path: path.clone(),
        message: e.to_string(),
    })?;
    if write_new_atomic(&path, &bytes).map_err(|e| write_error(&path, e))? {
        return Ok(());
    }
    let text = fs::read_to_string(&path).map_err(|e| write_error(&path, e))?;
    let old: Manifest = serde_json::from_str(&text).map_err(|e| SimError::Dataset {
        path: path.clone(),
        message: format!("cannot read the existing manifest: {e}"),
    })?;
    if old.scenario != manifest.scenario
        || old.seed != manifest.seed
        || old.sequences != manifest.sequences
    {
        return Err(SimError::Dataset {
            path,
            message: "holds a dataset of another scenario, seed or sequence count; \
                      choose another --out folder"
                .to_string(),
        });
    }
    Ok(())
}

/// A rendered frame on its way to the writer thread.
struct WriteJob {
    /// Sub-frame renders collected so far.
    frames: Vec<RenderedFrame>,
    /// Sub-frames this frame needs.
    need: usize,
    seed: u64,
    image: PathBuf,
    mask: Option<PathBuf>,
    depth: Option<PathBuf>,
}

fn render_sequence(
    renderer: &mut Renderer,
    out: &Path,
    index: usize,
    params: &SequenceParams,
    bar: &indicatif::ProgressBar,
) -> Result<usize, SimError> {
    let name = sequence_dir_name(index);
    let partial = out.join(".partial").join(&name);
    let io_err = |path: &Path| {
        let path = path.to_path_buf();
        move |e: std::io::Error| write_error(&path, e)
    };
    let opts = render_options(params);
    for sub in ["frames", "mask", "depth"] {
        let wanted = match sub {
            "mask" => opts.write_mask,
            "depth" => params.render.write_depth,
            _ => true,
        };
        if wanted {
            let d = partial.join(sub);
            fs::create_dir_all(&d).map_err(io_err(&d))?;
            remove_stray_temps(&d).map_err(io_err(&d))?;
        }
    }
    // What an interrupted run was writing when it stopped.
    remove_stray_temps(&partial).map_err(io_err(&partial))?;

    let model = SceneModel::new(params)?;
    renderer.load_sequence(&sequence_scene(&model)?)?;
    let pipeline = Arc::new(SensorPipeline::new(&model)?);
    let ext = if jpeg_quality(params).is_some() {
        "jpg"
    } else {
        "png"
    };

    let (tx, rx) = mpsc::sync_channel::<WriteJob>(WRITE_QUEUE);
    let writer_pipeline = Arc::clone(&pipeline);
    let writer = thread::spawn(move || -> Result<(), SimError> {
        for job in rx {
            write_frame_files(&job, &writer_pipeline)?;
        }
        Ok(())
    });

    // One line per frame, streamed to disk so memory stays flat over long
    // sequences; the file appears only when every line is in.
    let jsonl_path = partial.join("frames.jsonl");
    let mut lines = AtomicFile::create(&jsonl_path).map_err(io_err(&jsonl_path))?;
    let mut in_flight: VecDeque<WriteJob> = VecDeque::new();
    let mut outstanding = 0;
    let mut rendered = 0;
    let result = (|| -> Result<(), SimError> {
        for f in 0..model.frame_count() {
            let (scene, truth) = model.frame(f)?;
            let line = serde_json::to_string(&truth).map_err(|e| SimError::Dataset {
                path: partial.clone(),
                message: e.to_string(),
            })?;
            writeln!(lines, "{line}").map_err(io_err(&jsonl_path))?;
            let stem = frame_stem(f);
            let image = partial.join("frames").join(format!("{stem}.{ext}"));
            let mask = opts
                .write_mask
                .then(|| partial.join("mask").join(format!("{stem}.png")));
            let depth = params
                .render
                .write_depth
                .then(|| partial.join("depth").join(format!("{stem}.exr")));
            let done = image.is_file()
                && mask.as_ref().is_none_or(|p| p.is_file())
                && depth.as_ref().is_none_or(|p| p.is_file());
            bar.inc(1);
            if done {
                continue;
            }
            let renders = pipeline.subframe_renders(&model, f);
            in_flight.push_back(WriteJob {
                frames: Vec::with_capacity(renders.len()),
                need: renders.len(),
                seed: frame_seed(params.seed, f),
                image,
                mask,
                depth,
            });
            for &(t, jitter) in &renders {
                if renders.len() == 1 {
                    renderer.submit(&scene)?;
                } else {
                    renderer.submit_subframe(&model.subframe_scene(t), jitter)?;
                }
                outstanding += 1;
                if outstanding >= FRAMES_IN_FLIGHT {
                    rendered += collect_one(renderer, &mut in_flight, &tx)?;
                    outstanding -= 1;
                }
            }
        }
        while outstanding > 0 {
            rendered += collect_one(renderer, &mut in_flight, &tx)?;
            outstanding -= 1;
        }
        Ok(())
    })();
    drop(tx);
    let written = writer.join().map_err(|_| SimError::Dataset {
        path: partial.clone(),
        message: "the frame writer thread panicked".to_string(),
    })?;
    // The writer's own error first: when it stopped early, the render
    // loop's error is only "the frame writer stopped early".
    written?;
    result?;

    let truth =
        serde_json::to_vec_pretty(&model.sequence_truth()?).map_err(|e| SimError::Dataset {
            path: partial.clone(),
            message: e.to_string(),
        })?;
    let p = partial.join("truth.json");
    write_atomic(&p, &truth).map_err(io_err(&p))?;
    lines.commit().map_err(io_err(&jsonl_path))?;
    let calibration =
        serde_json::to_vec_pretty(&model.calibration().0).map_err(|e| SimError::Dataset {
            path: partial.clone(),
            message: e.to_string(),
        })?;
    let p = partial.join("calibration.json");
    write_atomic(&p, &calibration).map_err(io_err(&p))?;
    let dest = out.join("sequences").join(&name);
    rename_durable(&partial, &dest).map_err(io_err(&dest))?;
    Ok(rendered)
}

/// Collects one render into the oldest unfinished frame; sends the frame
/// to the writer when it has all its sub-frames (returns 1 then).
fn collect_one(
    renderer: &mut Renderer,
    in_flight: &mut VecDeque<WriteJob>,
    tx: &mpsc::SyncSender<WriteJob>,
) -> Result<usize, SimError> {
    let frame = renderer.collect()?;
    let Some(job) = in_flight.front_mut() else {
        return Ok(0);
    };
    job.frames.push(frame);
    if job.frames.len() < job.need {
        return Ok(0);
    }
    if let Some(job) = in_flight.pop_front() {
        tx.send(job).map_err(|_| SimError::Dataset {
            path: PathBuf::new(),
            message: "the frame writer stopped early".to_string(),
        })?;
    }
    Ok(1)
}

fn write_frame_files(job: &WriteJob, pipeline: &SensorPipeline) -> Result<(), SimError> {
    let Some(f) = job.frames.get(job.frames.len() / 2) else {
        return Ok(());
    };
    let err = |path: &Path| {
        let path = path.to_path_buf();
        move |e: std::io::Error| write_error(&path, e)
    };
    if let (Some(path), Some(mask)) = (&job.mask, &f.mask) {
        let bytes = encode_png(f.width, f.height, mask, image::ExtendedColorType::L8)
            .map_err(|e| encode_error(path, e))?;
        write_atomic(path, &bytes).map_err(err(path))?;
    }
    if let (Some(path), Some(depth)) = (&job.depth, &f.depth) {
        write_depth_exr(path, f.width, f.height, depth)?;
    }
    // The camera image last: its presence marks the frame complete.
    let developed = pipeline.develop(&job.frames, job.seed)?;
    let bytes = match developed {
        Developed::Jpeg(bytes) => bytes,
        Developed::Image(img) => encode_png(
            f.width,
            f.height,
            img.as_raw(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| encode_error(&job.image, e))?,
    };
    write_atomic(&job.image, &bytes).map_err(err(&job.image))
}

/// PNG with fast deflate and the Sub filter: encoding must keep up with the
/// renderer, and size matters less than time here.
pub fn encode_png(
    width: u32,
    height: u32,
    data: &[u8],
    color: image::ExtendedColorType,
) -> Result<Vec<u8>, image::ImageError> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Sub)
        .write_image(data, width, height, color)?;
    Ok(bytes)
}

/// Baseline JPEG at `quality` (1–100).
pub fn encode_jpeg(
    width: u32,
    height: u32,
    rgb: &[u8],
    quality: u8,
) -> Result<Vec<u8>, image::ImageError> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality).write_image(
        rgb,
        width,
        height,
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(bytes)
}

fn write_depth_exr(path: &Path, width: u32, height: u32, depth: &[f32]) -> Result<(), SimError> {
    use exr::prelude::*;
    let (w, h) = (width as usize, height as usize);
    let channel = AnyChannel::new("Z", FlatSamples::F32(depth.to_vec()));
    let image = Image::from_layer(Layer::new(
        (w, h),
        LayerAttributes::named("depth_mm"),
        // Tiles in increasing order: with the default unspecified order the
        // parallel compressor writes tiles as they finish, so the same depth
        // map gave different bytes from run to run.
        Encoding {
            line_order: LineOrder::Increasing,
            ..Encoding::FAST_LOSSLESS
        },
        AnyChannels::sort(SmallVec::from_vec(vec![channel])),
    ));
    write_atomic_with(path, |w| image.write().to_buffered(w)).map_err(|e| match e {
        exr::error::Error::Io(source) => write_error(path, source),
        e => SimError::Encode {
            path: path.to_path_buf(),
            message: e.to_string(),
        },
    })
}

fn write_error(path: &Path, source: std::io::Error) -> SimError {
    SimError::Io {
        action: "cannot write",
        path: path.to_path_buf(),
        source,
    }
}

fn encode_error(path: &Path, e: image::ImageError) -> SimError {
    SimError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn adapter_line(a: &AdapterSummary) -> String {
    format!("{} ({}, {} {})", a.name, a.backend, a.driver, a.driver_info)
}

/// The renderer settings a sequence asks for.
pub fn render_options(params: &SequenceParams) -> RenderOptions {
    RenderOptions {
        width: params.camera.width,
        height: params.camera.height,
        supersample: params.render.supersample,
        write_mask: params.render.write_mask,
        // Defocus needs the depth map even when it is not written.
        write_depth: params.render.write_depth || params.effects.defocus.enabled,
        ..RenderOptions::default()
    }
}

/// JPEG quality where the scenario's sensor compresses, else `None` (PNG).
pub fn jpeg_quality(params: &SequenceParams) -> Option<u8> {
    let j = params.effects.develop.jpeg;
    j.enabled.then_some(j.quality)
}

/// Everything fixed over a sequence: the model's tire, the road texture of
/// its surface (seeded by the sequence) and the wheel arch where asked for.
pub fn sequence_scene(model: &SceneModel) -> Result<SequenceScene, SimError> {
    let params = model.params();
    let mut road = road::road_texture(
        params.surface,
        params.seed,
        road::DEFAULT_SIZE_TEXELS,
        road::DEFAULT_TEXEL_MM,
    );
    let wet = &params.effects.wet;
    if wet.patches > 0 {
        // Wet patches darken the texture and carry their specular strength
        // in its alpha (the renderer's sun highlight).
        let mask = dirt::wet_mask(
            wet,
            road.width,
            road.height,
            road::DEFAULT_TEXEL_MM,
            params.seed,
        )?;
        dirt::wet_road(&mut road, &mask, wet)?;
    }
    let mut statics = Vec::new();
    if params.arch {
        let geom = model.geometry();
        let placement = ArchPlacement::new(
            model.frame_scene(0)?.wheel_centre,
            geom.max_radius_mm(),
            geom.spec.section_width_mm,
        )
        .enclosing_camera(model.camera().centre_world());
        statics.push(assets::wheel_arch(
            &assets::assets_dir().join(assets::ARCH_FILE),
            &placement,
        )?);
    }
    model.sequence_scene(road, statics)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;

    #[test]
    fn depth_exr_bytes_are_the_same_every_time_and_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (640u32, 360u32);
        let depth: Vec<f32> = (0..w * h)
            .map(|i| 100.0 + (i % 977) as f32 * 0.37)
            .collect();
        let first = dir.path().join("first.exr");
        write_depth_exr(&first, w, h, &depth).unwrap();
        let bytes = fs::read(&first).unwrap();
        for k in 0..8 {
            let again = dir.path().join(format!("{k}.exr"));
            write_depth_exr(&again, w, h, &depth).unwrap();
            assert!(fs::read(&again).unwrap() == bytes, "write {k} differs");
        }
        let image = exr::prelude::read_first_flat_layer_from_file(&first).unwrap();
        let samples = &image.layer_data.channel_data.list[0].sample_data;
        assert_eq!(samples.len(), depth.len());
        assert_eq!(samples.value_by_flat_index(1234).to_f32(), depth[1234]);
    }
}
