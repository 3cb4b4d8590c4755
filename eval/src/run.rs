//! The `tireeye eval` and `tireeye tune` pipelines: render (or reuse) a
//! dataset, measure it, join truth and results ([`crate::join`]), score and
//! write the report.
//!
//! Layout: `OUT/datasets/<scenario name>` holds each rendered dataset (a
//! rerun resumes it and skips complete sequences). `OUT/report.json` of an
//! earlier run is removed before anything else, so a failed run never leaves
//! a report that looks complete; the report files are written only after
//! every scenario has been joined without error.
//!
//! Timing: render seconds are the renderer's wall time of this run (0 for a
//! reused or already complete dataset), measure seconds the wall time of
//! `measure_dataset`; frames/s are computed by the report from them.

use std::path::{Path, PathBuf};
use std::time::Instant;

use tireeye_measure::{MeasureConfig, OutlineMode, Results, measure_dataset};
use tireeye_sim::io::dataset::{RenderRequest, frame_stem, render_dataset};
use tireeye_sim::scenario::Scenario;

use crate::join::{SequenceTruthFiles, join_dataset, read_dataset_truth};
use crate::overlay::{FittedLine, OverlayLines, overlay_png_bytes};
use crate::report::{
    OverlayImage, ScenarioRun, Timing, WrittenReport, summary_table, worst_sequences, write_report,
};
use crate::tune::{TuneCell, TuneReport, score_in, write_tune};
use crate::{EvalError, SequenceOutcome};

/// Worst sequences per scenario drawn as overlays.
pub const OVERLAYS_PER_SCENARIO: usize = 3;

/// What `tireeye eval` was asked to do.
#[derive(Debug, Clone)]
pub struct EvalRequest {
    /// Scenario files.
    pub scenarios: Vec<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// Reuse this dataset instead of rendering (one scenario only).
    pub dataset: Option<PathBuf>,
    /// Measurement configuration.
    pub config: MeasureConfig,
    /// Sequences per scenario (default: the scenario's).
    pub sequences: Option<usize>,
    /// Show progress bars.
    pub progress: bool,
}

/// One scenario rendered (or reused), measured and joined.
#[derive(Debug, Clone)]
pub struct MeasuredScenario {
    /// Dataset folder.
    pub dataset: PathBuf,
    /// The truth files read.
    pub truth: Vec<SequenceTruthFiles>,
    /// Measure's results.
    pub results: Results,
    /// The joined run.
    pub run: ScenarioRun,
}

/// What `tireeye eval` produced.
#[derive(Debug, Clone)]
pub struct EvalOutput {
    /// Every scenario.
    pub scenarios: Vec<MeasuredScenario>,
    /// The written report.
    pub written: WrittenReport,
    /// The terminal summary table.
    pub table: String,
}

/// Sweep keys (numeric assignments, sweep order) of a scenario.
fn sweep_keys(scenario: &Scenario) -> Vec<String> {
    scenario
        .cells()
        .first()
        .map(|c| {
            c.assignments
                .iter()
                .filter(|(_, v)| v.is_number())
                .map(|(k, _)| k.clone())
                .collect()
        })
        .unwrap_or_default()
}

/// Renders (unless `dataset` is given) and loads a scenario's dataset truth.
/// Returns the dataset folder, the truth of the first `count` sequences and
/// the render timing.
fn prepare_dataset(
    scenario_path: &Path,
    scenario: &Scenario,
    dataset: Option<&Path>,
    out: &Path,
    sequences: Option<usize>,
    progress: bool,
) -> Result<(PathBuf, Vec<SequenceTruthFiles>, f64, usize), EvalError> {
    let count = sequences.unwrap_or_else(|| scenario.sequence_count());
    let (dir, render_s, frames_rendered) = match dataset {
        Some(d) => (d.to_path_buf(), 0.0, 0),
        None => {
            let dir = out.join("datasets").join(scenario.name());
            let summary = render_dataset(&RenderRequest {
                scenario: scenario_path.to_path_buf(),
                out: dir.clone(),
                sequences: Some(count),
                shard: None,
                seed: None,
                progress,
            })?;
            eprintln!(
                "{}: rendered {} sequences ({} frames) in {:.1} s, {} complete ones reused; adapter: {}",
                scenario.name(),
                summary.rendered_sequences,
                summary.rendered_frames,
                summary.seconds,
                summary.skipped_sequences,
                summary.adapter
            );
            let render_s = if summary.rendered_frames > 0 {
                summary.seconds
            } else {
                0.0
            };
            (dir, render_s, summary.rendered_frames)
        }
    };
    let mut truth = read_dataset_truth(&dir)?;
    for t in &truth {
        if t.truth.params.scenario != scenario.name() {
            return Err(EvalError::Dataset {
                path: dir.join("sequences").join(&t.id),
                message: format!(
                    "sequence of scenario {:?}, expected {:?}: a dataset of another scenario",
                    t.truth.params.scenario,
                    scenario.name()
                ),
            });
        }
    }
    if sequences.is_some() || dataset.is_none() {
        truth.retain(|t| t.truth.sequence < count);
        if truth.len() != count {
            return Err(EvalError::Dataset {
                path: dir.join("sequences"),
                message: format!("{} of {count} sequences present", truth.len()),
            });
        }
    }
    Ok((dir, truth, render_s, frames_rendered))
}

/// Measures `dir` and keeps the sequences of `truth` only.
fn measure_for(
    dir: &Path,
    truth: &[SequenceTruthFiles],
    config: &MeasureConfig,
    progress: bool,
) -> Result<(Results, f64), EvalError> {
    let start = Instant::now();
    let mut results = measure_dataset(dir, config, progress)?;
    let seconds = start.elapsed().as_secs_f64();
    let keep = |id: &str| truth.iter().any(|t| t.id == id);
    results.sequences.retain(|s| keep(&s.id));
    results.file_issues.retain(|i| keep(&i.sequence));
    Ok((results, seconds))
}

/// Renders, measures and joins one scenario.
pub fn measure_scenario(
    scenario_path: &Path,
    req: &EvalRequest,
) -> Result<MeasuredScenario, EvalError> {
    measure_loaded(scenario_path, &Scenario::load(scenario_path)?, req)
}

/// [`measure_scenario`] of a scenario already loaded from `scenario_path`.
fn measure_loaded(
    scenario_path: &Path,
    scenario: &Scenario,
    req: &EvalRequest,
) -> Result<MeasuredScenario, EvalError> {
    for w in scenario.warnings() {
        eprintln!("warning: {w}");
    }
    let (dataset, truth, render_s, frames_rendered) = prepare_dataset(
        scenario_path,
        scenario,
        req.dataset.as_deref(),
        &req.out,
        req.sequences,
        req.progress,
    )?;
    let (results, measure_s) = measure_for(&dataset, &truth, &req.config, req.progress)?;
    let outcomes = join_dataset(scenario.name(), &dataset, &truth, &results)?;
    let frames_measured = results.sequences.iter().map(|s| s.frames.len()).sum();
    Ok(MeasuredScenario {
        dataset,
        truth,
        results,
        run: ScenarioRun {
            name: scenario.name().to_owned(),
            sweep_keys: sweep_keys(scenario),
            outcomes,
            timing: Timing {
                render_s,
                measure_s,
                frames_rendered,
                frames_measured,
            },
        },
    })
}

/// Frame image path (`.png`, else `.jpg`/`.jpeg`).
fn frame_image(dataset: &Path, id: &str, frame: u32) -> Option<PathBuf> {
    let dir = dataset.join("sequences").join(id).join("frames");
    let stem = frame_stem(frame as usize);
    ["png", "jpg", "jpeg"]
        .iter()
        .map(|e| dir.join(format!("{stem}.{e}")))
        .find(|p| p.is_file())
}

/// Overlay of one sequence: the TWI frame of its first pass (else its first
/// valid frame, else frame 0) with measure's fitted lines and the truth
/// outline points.
fn overlay_for(
    m: &MeasuredScenario,
    o: &SequenceOutcome,
) -> Result<Option<OverlayImage>, EvalError> {
    let Some(idx) = m
        .truth
        .iter()
        .position(|t| t.truth.sequence == o.sequence as usize)
    else {
        return Ok(None);
    };
    let truth = &m.truth[idx];
    let result = &m.results.sequences[idx];
    let frame = o
        .passes
        .first()
        .map(|p| p.twi_frame)
        .or_else(|| o.frames.iter().find(|f| f.valid).map(|f| f.index))
        .unwrap_or(0);
    let Some(path) = frame_image(&m.dataset, &truth.id, frame) else {
        return Ok(None);
    };
    let img = image::open(&path)
        .map_err(|source| EvalError::Image {
            path: path.clone(),
            source,
        })?
        .to_rgb8();
    let measured = result.frames.iter().find(|f| f.index == u64::from(frame));
    let fitted = |l: &Option<tireeye_measure::Line>| {
        l.as_ref().map(|l| FittedLine {
            a: l.a,
            b: l.b,
            x0: l.x0,
            x1: l.x1,
        })
    };
    let ft = truth.frames.get(frame as usize);
    let lines = OverlayLines {
        detected_tread: measured.and_then(|f| fitted(&f.measurement.tread_line)),
        detected_floor: measured.and_then(|f| fitted(&f.measurement.floor_line)),
        detected_outline_px: vec![],
        truth_tread_px: ft
            .map(|f| vec![(f.tread_line_px[0], f.tread_line_px[1])])
            .unwrap_or_default(),
        truth_floor_px: ft
            .map(|f| vec![(f.floor_line_px[0], f.floor_line_px[1])])
            .unwrap_or_default(),
    };
    let error = o
        .error_mm()
        .map_or_else(|| "no estimate".to_owned(), |e| format!("error {e:+.3} mm"));
    let caption = format!(
        "{} seq {} seed {} frame {frame}: {error}",
        o.scenario, o.sequence, o.seed
    );
    let (w, h) = img.dimensions();
    let png = overlay_png_bytes(w, h, img.as_raw(), &lines, &caption)?;
    Ok(Some(OverlayImage {
        file_name: format!("{}-{:04}.png", o.scenario, o.sequence),
        caption,
        png,
    }))
}

/// Runs `tireeye eval` (see the module doc).
pub fn run_eval(req: &EvalRequest) -> Result<EvalOutput, EvalError> {
    if req.scenarios.is_empty() {
        return Err(EvalError::BadArgument("no scenario given".into()));
    }
    if req.dataset.is_some() && req.scenarios.len() != 1 {
        return Err(EvalError::BadArgument(
            "--dataset goes with exactly one scenario".into(),
        ));
    }
    // Every input is checked before the first render: the configuration,
    // every scenario (and that their names differ), the dataset folder.
    req.config.validate()?;
    let mut loaded: Vec<Scenario> = Vec::new();
    for path in &req.scenarios {
        let scenario = Scenario::load(path)?;
        if loaded.iter().any(|s| s.name() == scenario.name()) {
            return Err(EvalError::Duplicate {
                what: "scenario",
                name: scenario.name().to_owned(),
            });
        }
        loaded.push(scenario);
    }
    if let Some(dataset) = &req.dataset {
        let sequences = dataset.join("sequences");
        if !sequences.is_dir() {
            return Err(EvalError::Dataset {
                path: sequences,
                message: "no such folder: --dataset expects a folder written by `tireeye render`"
                    .into(),
            });
        }
    }
    let stale = req.out.join("report.json");
    if stale.exists() {
        std::fs::remove_file(&stale).map_err(|source| EvalError::Io {
            path: stale.clone(),
            source,
        })?;
    }
    let mut scenarios = Vec::new();
    for (path, scenario) in req.scenarios.iter().zip(&loaded) {
        scenarios.push(measure_loaded(path, scenario, req)?);
    }
    let mut overlays = Vec::new();
    for m in &scenarios {
        for o in worst_sequences(&m.run.outcomes, OVERLAYS_PER_SCENARIO) {
            if let Some(img) = overlay_for(m, o)? {
                overlays.push(img);
            }
        }
    }
    let runs: Vec<ScenarioRun> = scenarios.iter().map(|m| m.run.clone()).collect();
    let written = write_report(&req.out, &runs, &overlays)?;
    let table = summary_table(&written.report);
    Ok(EvalOutput {
        scenarios,
        written,
        table,
    })
}

/// What `tireeye tune` was asked to do.
#[derive(Debug, Clone)]
pub struct TuneRequest {
    /// A scenario file (rendered into `OUT/dataset`) or a dataset folder.
    pub input: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Base configuration; the grid varies its intensity range and median size.
    pub config: MeasureConfig,
    /// Lower edge-intensity bounds.
    pub intensity_lo: Vec<f64>,
    /// Upper edge-intensity bounds.
    pub intensity_hi: Vec<f64>,
    /// Median filter sizes.
    pub median_sizes: Vec<usize>,
    /// Sequences to render (scenario input only).
    pub sequences: Option<usize>,
    /// Show progress bars.
    pub progress: bool,
}

/// What `tireeye tune` produced.
#[derive(Debug, Clone)]
pub struct TuneOutput {
    /// The scored grid.
    pub report: TuneReport,
    /// The best cell's full configuration, if any cell estimated anything.
    pub best_config: Option<MeasureConfig>,
    /// Files written (`measure.toml` among them when there is a best cell).
    pub files: Vec<PathBuf>,
}

/// The grid's cells (lo < hi) as configurations: median size, then lo,
/// then hi, each checked ([`MeasureConfig::validate`]). An error names the
/// first bad value; a grid without a cell is an error.
fn tune_grid(req: &TuneRequest) -> Result<Vec<MeasureConfig>, EvalError> {
    // The edge-intensity range steers only the paper's edge curves; the
    // traced outline does not use the Canny edges (see crate::tune).
    let grid_base = MeasureConfig {
        outline: OutlineMode::Curves,
        ..req.config.clone()
    };
    let mut configs = Vec::new();
    for &median in &req.median_sizes {
        for &lo in &req.intensity_lo {
            for &hi in &req.intensity_hi {
                if lo >= hi {
                    continue;
                }
                let mut config = grid_base.clone();
                config.intensity_lo = lo;
                config.intensity_hi = hi;
                config.median_size = median;
                config.validate().map_err(|e| {
                    EvalError::BadArgument(format!(
                        "tuning grid cell median {median}, intensity [{lo}, {hi}]: {e}"
                    ))
                })?;
                configs.push(config);
            }
        }
    }
    if configs.is_empty() {
        return Err(EvalError::BadArgument(
            "the tuning grid has no cell with intensity lo < hi".into(),
        ));
    }
    Ok(configs)
}

/// Runs `tireeye tune`: one dataset, measured once per grid cell (lo < hi).
/// The grid and the base configuration are checked before anything is
/// rendered or measured.
pub fn run_tune(req: &TuneRequest) -> Result<TuneOutput, EvalError> {
    req.config.validate()?;
    let configs = tune_grid(req)?;
    let (dataset, truth, name) = if req.input.is_dir() {
        let truth = read_dataset_truth(&req.input)?;
        let name = truth
            .first()
            .map(|t| t.truth.params.scenario.clone())
            .unwrap_or_else(|| "dataset".into());
        (req.input.clone(), truth, name)
    } else {
        let scenario = Scenario::load(&req.input)?;
        let out = req.out.join("dataset");
        let (dir, truth, ..) = prepare_dataset(
            &req.input,
            &scenario,
            None,
            &out,
            req.sequences,
            req.progress,
        )?;
        // prepare_dataset puts it under OUT/dataset/datasets/<name>.
        (dir, truth, scenario.name().to_owned())
    };
    let reference = if req.config.outline == OutlineMode::Curves {
        None
    } else {
        eprintln!(
            "tune: the base configuration's traced outline does not use the edge-intensity range; \
             the grid measures the paper's edge curves (outline = \"curves\"), the base configuration once for comparison"
        );
        let (results, _) = measure_for(&dataset, &truth, &req.config, req.progress)?;
        Some(join_dataset(&name, &dataset, &truth, &results)?)
    };
    let mut cells = Vec::new();
    for config in &configs {
        let (lo, hi, median) = (config.intensity_lo, config.intensity_hi, config.median_size);
        eprintln!("tune: median {median}, intensity [{lo}, {hi}]");
        let (results, _) = measure_for(&dataset, &truth, config, req.progress)?;
        let outcomes = join_dataset(&name, &dataset, &truth, &results)?;
        cells.push(TuneCell {
            lo,
            hi,
            median_size: median as u32,
            outcomes,
        });
    }
    let report = score_in(
        &cells,
        OutlineMode::Curves,
        reference
            .as_deref()
            .map(|outcomes| (req.config.outline, outcomes)),
    )?;
    let mut files = write_tune(&req.out, &report)?;
    let best_config = report.best.map(|i| configs[i].clone());
    if let Some(c) = &best_config {
        let text = format!(
            "# Best setting of `tireeye tune` on {name}: median {} px, edge intensity [{}, {}].\n\
             # A full measure.toml: `tireeye measure --config` reads it.\n{}",
            c.median_size,
            c.intensity_lo,
            c.intensity_hi,
            toml::to_string(c)?
        );
        let path = req.out.join("measure.toml");
        crate::atomic::write_atomic(&path, text.as_bytes())?;
        files.push(path);
    }
    Ok(TuneOutput {
        report,
        best_config,
        files,
    })
}
