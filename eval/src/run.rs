//! The `tireeye eval` and `tireeye tune` pipelines: render (or reuse) a
//! dataset, measure it, join truth and results ([`crate::join`]), score and
//! write the report.
//!
//! Seeds: each scenario renders with the seed its split gives
//! ([`crate::split`]: `--split dev`, the default, its own seed; `--split
//! test` the derived test seed; `--seed S` S), or, with `--dataset`, the
//! seed in the dataset's manifest (a `--split` or `--seed` given beside it
//! must name that seed). The report records the split and seed of every
//! scenario.
//!
//! Layout: `OUT/datasets/<scenario name>-<split>-<seed>` holds each rendered
//! dataset (a rerun resumes it and skips complete sequences; a dev and a
//! test run never share frames). `OUT/report.json` of an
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
use crate::split::{SeedChoice, Split, SplitSeed, dataset_seed};
use crate::tune::{TuneCell, TuneReport, TunedParams, mode_name, score, write_tune};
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
    /// The seeds (`--split`, `--seed`); `None`: the dev split, or the
    /// dataset's seed with `dataset`.
    pub seed: Option<SeedChoice>,
    /// Show progress bars.
    pub progress: bool,
}

/// One scenario rendered (or reused), measured and joined.
#[derive(Debug, Clone)]
pub struct MeasuredScenario {
    /// Dataset folder.
    pub dataset: PathBuf,
    /// The split and seed of its sequences.
    pub split: SplitSeed,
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

/// The split and seed of a scenario's run: the dataset manifest's seed
/// with `dataset` (which `choice`, when given, must name), else the seed of
/// `choice` (default the dev split). Reads nothing but the manifest.
pub fn resolve_split(
    scenario: &Scenario,
    dataset: Option<&Path>,
    choice: Option<SeedChoice>,
) -> Result<SplitSeed, EvalError> {
    let own = scenario.seed();
    let Some(dir) = dataset else {
        return Ok(SplitSeed::new(
            choice.unwrap_or_default().seed_for(own),
            own,
        ));
    };
    let seed = dataset_seed(dir)?;
    if let Some(choice) = choice {
        let wanted = choice.seed_for(own);
        if wanted != seed {
            return Err(EvalError::BadArgument(format!(
                "{} asks for seed {wanted} of scenario {:?} (own seed {own}), but --dataset {} \
                 was rendered with seed {seed}: leave {} out to score the dataset as it is, \
                 or leave --dataset out to render that split",
                choice.flag(),
                scenario.name(),
                dir.display(),
                choice.flag()
            )));
        }
    }
    Ok(SplitSeed::new(seed, own))
}

/// A rendered or reused dataset and its truth.
struct PreparedDataset {
    /// Dataset folder.
    dir: PathBuf,
    /// The truth of the first `count` sequences.
    truth: Vec<SequenceTruthFiles>,
    /// Render wall time, s (0 when nothing was rendered).
    render_s: f64,
    /// Frames rendered.
    frames_rendered: usize,
}

/// Renders (unless `dataset` is given) and loads a scenario's dataset truth:
/// a rendered dataset goes to `OUT/datasets/<name>-<split>-<seed>` and uses
/// `split`'s seed.
fn prepare_dataset(
    scenario_path: &Path,
    scenario: &Scenario,
    dataset: Option<&Path>,
    split: SplitSeed,
    out: &Path,
    sequences: Option<usize>,
    progress: bool,
) -> Result<PreparedDataset, EvalError> {
    let count = sequences.unwrap_or_else(|| scenario.sequence_count());
    let (dir, render_s, frames_rendered) = match dataset {
        Some(d) => (d.to_path_buf(), 0.0, 0),
        None => {
            let dir = out
                .join("datasets")
                .join(split.dataset_folder(scenario.name()));
            let summary = render_dataset(&RenderRequest {
                scenario: scenario_path.to_path_buf(),
                out: dir.clone(),
                sequences: Some(count),
                shard: None,
                seed: Some(split.seed),
                progress,
            })?;
            eprintln!(
                "{} ({} split, seed {}): rendered {} sequences ({} frames) in {:.1} s, {} complete ones reused; adapter: {}",
                scenario.name(),
                split.split,
                split.seed,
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
    Ok(PreparedDataset {
        dir,
        truth,
        render_s,
        frames_rendered,
    })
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
    let scenario = Scenario::load(scenario_path)?;
    let split = resolve_split(&scenario, req.dataset.as_deref(), req.seed)?;
    measure_loaded(scenario_path, &scenario, split, req)
}

/// [`measure_scenario`] of a scenario already loaded from `scenario_path`,
/// with its split and seed.
fn measure_loaded(
    scenario_path: &Path,
    scenario: &Scenario,
    split: SplitSeed,
    req: &EvalRequest,
) -> Result<MeasuredScenario, EvalError> {
    for w in scenario.warnings() {
        eprintln!("warning: {w}");
    }
    let PreparedDataset {
        dir: dataset,
        truth,
        render_s,
        frames_rendered,
    } = prepare_dataset(
        scenario_path,
        scenario,
        req.dataset.as_deref(),
        split,
        &req.out,
        req.sequences,
        req.progress,
    )?;
    let (results, measure_s) = measure_for(&dataset, &truth, &req.config, req.progress)?;
    let outcomes = join_dataset(scenario.name(), &dataset, &truth, &results)?;
    let frames_measured = results.sequences.iter().map(|s| s.frames.len()).sum();
    Ok(MeasuredScenario {
        dataset,
        split,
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
            split: Some(split),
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

/// Checks every input of `tireeye eval` before the first render: the
/// configuration, every scenario (and that their names differ), the
/// dataset folder, and each scenario's split and seed. Returns the loaded
/// scenarios with their split and seed, in request order.
pub fn plan_eval(req: &EvalRequest) -> Result<Vec<(Scenario, SplitSeed)>, EvalError> {
    if req.scenarios.is_empty() {
        return Err(EvalError::BadArgument("no scenario given".into()));
    }
    if req.dataset.is_some() && req.scenarios.len() != 1 {
        return Err(EvalError::BadArgument(
            "--dataset goes with exactly one scenario".into(),
        ));
    }
    req.config.validate()?;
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
    let mut loaded: Vec<(Scenario, SplitSeed)> = Vec::new();
    for path in &req.scenarios {
        let scenario = Scenario::load(path)?;
        if loaded.iter().any(|(s, _)| s.name() == scenario.name()) {
            return Err(EvalError::Duplicate {
                what: "scenario",
                name: scenario.name().to_owned(),
            });
        }
        let split = resolve_split(&scenario, req.dataset.as_deref(), req.seed)?;
        loaded.push((scenario, split));
    }
    Ok(loaded)
}

/// Runs `tireeye eval` (see the module doc).
pub fn run_eval(req: &EvalRequest) -> Result<EvalOutput, EvalError> {
    let loaded = plan_eval(req)?;
    let stale = req.out.join("report.json");
    if stale.exists() {
        std::fs::remove_file(&stale).map_err(|source| EvalError::Io {
            path: stale.clone(),
            source,
        })?;
    }
    let mut scenarios = Vec::new();
    for (path, (scenario, split)) in req.scenarios.iter().zip(&loaded) {
        scenarios.push(measure_loaded(path, scenario, *split, req)?);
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

/// Default grid of the paper's edge curves: median sizes.
pub const DEFAULT_MEDIAN_SIZES: [f64; 2] = [3.0, 5.0];
/// Default grid of the paper's edge curves: lower edge-intensity bounds.
pub const DEFAULT_INTENSITY_LO: [f64; 2] = [0.002, 0.005];
/// Default grid of the paper's edge curves: upper edge-intensity bounds.
pub const DEFAULT_INTENSITY_HI: [f64; 2] = [0.008, 0.02];
/// Default grid of the traced outline: the boundary map's variance floor.
pub const DEFAULT_NOISE_FLOOR: [f64; 1] = [16.0];
/// Default grid of the traced outline: the cost of a step.
pub const DEFAULT_JUMP_COST: [f64; 3] = [6.0, 10.0, 16.0];
/// Default grid of the traced outline: the least gain that earns.
pub const DEFAULT_MIN_GAIN: [f64; 2] = [0.3, 0.5];

/// The grid's values as given on the command line; `None` takes the
/// default. Only the values of the base configuration's outline mode may be
/// given ([`crate::tune::TunedParams`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TuneGrid {
    /// Median sizes (`outline = "curves"`).
    pub median_sizes: Option<Vec<f64>>,
    /// Lower edge-intensity bounds (`outline = "curves"`).
    pub intensity_lo: Option<Vec<f64>>,
    /// Upper edge-intensity bounds (`outline = "curves"`).
    pub intensity_hi: Option<Vec<f64>>,
    /// Variance floors (`outline = "path"`).
    pub noise_floor: Option<Vec<f64>>,
    /// Step costs (`outline = "path"`).
    pub jump_cost: Option<Vec<f64>>,
    /// Least gains (`outline = "path"`).
    pub min_gain: Option<Vec<f64>>,
}

/// What `tireeye tune` was asked to do.
#[derive(Debug, Clone)]
pub struct TuneRequest {
    /// A scenario file (its dev split is rendered into `OUT/datasets/`) or
    /// a dataset folder: the development dataset.
    pub input: PathBuf,
    /// The test dataset; `None`: the scenario's test split, rendered into
    /// `OUT/datasets/` (a dataset `input` then needs one).
    pub test_dataset: Option<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// Base configuration; the grid varies its outline mode's parameters.
    pub config: MeasureConfig,
    /// The grid.
    pub grid: TuneGrid,
    /// Sequences to render (scenario input only).
    pub sequences: Option<usize>,
    /// Show progress bars.
    pub progress: bool,
}

/// What `tireeye tune` produced.
#[derive(Debug, Clone)]
pub struct TuneOutput {
    /// The scored grid, with the test comparison.
    pub report: TuneReport,
    /// The best cell's full configuration, if any cell estimated anything.
    pub best_config: Option<MeasureConfig>,
    /// Files written (`measure.toml` among them when there is a best cell).
    pub files: Vec<PathBuf>,
}

/// A grid cell: the tuned parameters' values and the configuration with them.
pub type GridCell = ([f64; 3], MeasureConfig);

/// The grid's cells as (values, configuration), first parameter outermost;
/// cells [`TunedParams::admits`] leaves out are skipped. An error names the
/// first bad value, a grid without a cell, or a flag of the other outline
/// mode (after checking its values).
pub fn tune_grid(
    config: &MeasureConfig,
    grid: &TuneGrid,
) -> Result<(TunedParams, Vec<GridCell>), EvalError> {
    let flags = |mode: OutlineMode| match mode {
        OutlineMode::Curves => [
            ("--median", &grid.median_sizes, &DEFAULT_MEDIAN_SIZES[..]),
            (
                "--intensity-lo",
                &grid.intensity_lo,
                &DEFAULT_INTENSITY_LO[..],
            ),
            (
                "--intensity-hi",
                &grid.intensity_hi,
                &DEFAULT_INTENSITY_HI[..],
            ),
        ],
        OutlineMode::Path => [
            ("--noise-floor", &grid.noise_floor, &DEFAULT_NOISE_FLOOR[..]),
            ("--jump-cost", &grid.jump_cost, &DEFAULT_JUMP_COST[..]),
            ("--min-gain", &grid.min_gain, &DEFAULT_MIN_GAIN[..]),
        ],
    };
    let cells_for = |config: &MeasureConfig| -> Result<Vec<GridCell>, EvalError> {
        let params = TunedParams::of(config.outline);
        let axes = flags(config.outline).map(|(_, v, d)| v.clone().unwrap_or_else(|| d.to_vec()));
        let mut cells: Vec<GridCell> = Vec::new();
        for &a in &axes[0] {
            for &b in &axes[1] {
                for &c in &axes[2] {
                    let v = [a, b, c];
                    if !params.admits(v) || cells.iter().any(|(w, _)| *w == v) {
                        continue;
                    }
                    cells.push((v, params.apply(config, v)?));
                }
            }
        }
        if cells.is_empty() {
            return Err(EvalError::BadArgument(
                "the tuning grid has no cell (with the edge curves: none with intensity lo < hi)"
                    .into(),
            ));
        }
        Ok(cells)
    };
    let params = TunedParams::of(config.outline);
    for other in [OutlineMode::Curves, OutlineMode::Path] {
        if other == config.outline {
            continue;
        }
        if let Some((flag, ..)) = flags(other).iter().find(|(_, v, _)| v.is_some()) {
            cells_for(&MeasureConfig {
                outline: other,
                ..config.clone()
            })?;
            return Err(EvalError::BadArgument(format!(
                "{flag} tunes outline = \"{}\", but the configuration measures with outline = \"{}\" \
                 (tune varies the configured method's own parameters: {}; set outline in --config)",
                mode_name(other),
                mode_name(config.outline),
                params.keys.join(", ")
            )));
        }
    }
    Ok((params, cells_for(config)?))
}

/// A dataset ready to measure: folder, truth, scenario name and seed.
struct TuneDataset {
    dir: PathBuf,
    truth: Vec<SequenceTruthFiles>,
    name: String,
    seed: Option<u64>,
}

impl TuneDataset {
    /// A dataset folder as it is (its seed from the manifest, when it has one).
    fn existing(dir: &Path) -> Result<Self, EvalError> {
        let truth = read_dataset_truth(dir)?;
        let name = truth
            .first()
            .map(|t| t.truth.params.scenario.clone())
            .unwrap_or_else(|| "dataset".into());
        Ok(Self {
            dir: dir.to_path_buf(),
            truth,
            name,
            seed: dataset_seed(dir).ok(),
        })
    }

    /// The split `choice` of `scenario`, rendered under `out/datasets/`.
    fn rendered(
        path: &Path,
        scenario: &Scenario,
        choice: SeedChoice,
        req: &TuneRequest,
    ) -> Result<Self, EvalError> {
        let split = resolve_split(scenario, None, Some(choice))?;
        let p = prepare_dataset(
            path,
            scenario,
            None,
            split,
            &req.out,
            req.sequences,
            req.progress,
        )?;
        Ok(Self {
            dir: p.dir,
            truth: p.truth,
            name: scenario.name().to_owned(),
            seed: Some(split.seed),
        })
    }

    /// Outcomes of measuring it with `config`.
    fn measure(
        &self,
        config: &MeasureConfig,
        progress: bool,
    ) -> Result<Vec<SequenceOutcome>, EvalError> {
        let (results, _) = measure_for(&self.dir, &self.truth, config, progress)?;
        join_dataset(&self.name, &self.dir, &self.truth, &results)
    }
}

/// Runs `tireeye tune`: every grid cell and the base configuration on the
/// development dataset, the pick there, then the winner and the base
/// configuration on the test dataset. The grid, the base configuration and
/// the datasets' pairing (one scenario, different seeds) are checked before
/// anything is measured.
pub fn run_tune(req: &TuneRequest) -> Result<TuneOutput, EvalError> {
    req.config.validate()?;
    let (params, configs) = tune_grid(&req.config, &req.grid)?;
    let base_values = params.values(&req.config);
    // The test dataset must be of the dev dataset's scenario and of
    // another seed; checked before the dev split is rendered.
    let check_pair = |name: &str, seed: Option<u64>, dir: Option<&Path>, test: &TuneDataset| {
        if test.name != name {
            return Err(EvalError::BadArgument(format!(
                "the test dataset {} holds scenario {:?}, the development dataset scenario {name:?}",
                test.dir.display(),
                test.name,
            )));
        }
        let same_seed = match (seed, test.seed) {
            (Some(a), Some(b)) => a == b,
            _ => dir == Some(test.dir.as_path()),
        };
        if same_seed {
            return Err(EvalError::BadArgument(format!(
                "the test dataset {} has the development dataset's seed{}: the test figures must \
                 come from sequences the grid was not picked on",
                test.dir.display(),
                seed.map(|s| format!(" {s}")).unwrap_or_default()
            )));
        }
        Ok(())
    };
    let (dev, test) = if req.input.is_dir() {
        let Some(test) = &req.test_dataset else {
            return Err(EvalError::BadArgument(format!(
                "tune {}: a dataset folder needs --test-dataset DIR (the same scenario rendered \
                 with another seed, e.g. `tireeye render --seed S`), or give the scenario file to \
                 render both splits",
                req.input.display()
            )));
        };
        let (dev, test) = (
            TuneDataset::existing(&req.input)?,
            TuneDataset::existing(test)?,
        );
        check_pair(&dev.name, dev.seed, Some(&dev.dir), &test)?;
        (dev, test)
    } else {
        let scenario = Scenario::load(&req.input)?;
        let test = match &req.test_dataset {
            Some(t) => {
                let test = TuneDataset::existing(t)?;
                check_pair(scenario.name(), Some(scenario.seed()), None, &test)?;
                test
            }
            None => {
                TuneDataset::rendered(&req.input, &scenario, SeedChoice::Split(Split::Test), req)?
            }
        };
        let dev = TuneDataset::rendered(&req.input, &scenario, SeedChoice::Split(Split::Dev), req)?;
        (dev, test)
    };
    let mut cells = Vec::new();
    let mut base_dev = None;
    for (values, config) in &configs {
        eprintln!("tune (dev): {}", params.label(*values));
        let outcomes = dev.measure(config, req.progress)?;
        if *values == base_values {
            base_dev = Some(outcomes.clone());
        }
        cells.push(TuneCell {
            values: *values,
            outcomes,
        });
    }
    let base_dev = match base_dev {
        Some(o) => o,
        None => {
            eprintln!(
                "tune (dev): the base configuration, {}",
                params.label(base_values)
            );
            dev.measure(&req.config, req.progress)?
        }
    };
    let report = score(params, &cells, (base_values, &base_dev), dev.seed)?;
    let best_config = report.best.map(|i| configs[i].1.clone());
    let report = match &best_config {
        Some(winner) => {
            eprintln!(
                "tune (test): the base configuration, {}",
                params.label(base_values)
            );
            let base_test = test.measure(&req.config, req.progress)?;
            let winner_values = params.values(winner);
            let winner_test = if winner_values == base_values {
                base_test.clone()
            } else {
                eprintln!("tune (test): the winner, {}", params.label(winner_values));
                test.measure(winner, req.progress)?
            };
            report.with_test(test.seed, &base_test, &winner_test)?
        }
        None => report,
    };
    let mut files = write_tune(&req.out, &report)?;
    if let (Some(c), Some(w)) = (&best_config, report.winner()) {
        let test_line = report.test_comment().unwrap_or_default();
        let text = format!(
            "# Best setting of `tireeye tune` on {} (picked on dev, seed {}): {}.\n{test_line}\
             # A full measure.toml: `tireeye measure --config` reads it.\n{}",
            dev.name,
            dev.seed
                .map_or_else(|| "unknown".to_owned(), |s| s.to_string()),
            params.label(w.values),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_follows_the_configured_outline_and_refuses_the_other_modes_flags() {
        let path = MeasureConfig::default();
        assert_eq!(path.outline, OutlineMode::Path);
        let (params, cells) = tune_grid(&path, &TuneGrid::default()).unwrap();
        assert_eq!(params, TunedParams::of(OutlineMode::Path));
        assert_eq!(cells.len(), 6);
        // The default grid holds the base configuration's own values.
        assert!(cells.iter().any(|(v, _)| *v == params.values(&path)));
        assert!(cells.iter().all(|(v, c)| params.values(c) == *v));
        let e = tune_grid(
            &path,
            &TuneGrid {
                intensity_lo: Some(vec![0.003]),
                ..TuneGrid::default()
            },
        )
        .unwrap_err();
        assert!(e.is_bad_input(), "{e}");
        assert!(
            e.to_string()
                .contains("--intensity-lo tunes outline = \"curves\""),
            "{e}"
        );
        let curves = MeasureConfig {
            outline: OutlineMode::Curves,
            ..MeasureConfig::default()
        };
        let (params, cells) = tune_grid(&curves, &TuneGrid::default()).unwrap();
        assert_eq!(params.keys[0], "median_size");
        assert_eq!(cells.len(), 8);
        // lo >= hi cells are left out; none left is an error.
        let grid = TuneGrid {
            intensity_lo: Some(vec![0.01, 0.03]),
            intensity_hi: Some(vec![0.02]),
            median_sizes: Some(vec![5.0]),
            ..TuneGrid::default()
        };
        assert_eq!(tune_grid(&curves, &grid).unwrap().1.len(), 1);
        let none = TuneGrid {
            intensity_lo: Some(vec![0.03]),
            ..grid
        };
        assert!(
            tune_grid(&curves, &none)
                .unwrap_err()
                .to_string()
                .contains("no cell")
        );
        let e = tune_grid(
            &curves,
            &TuneGrid {
                jump_cost: Some(vec![-2.0]),
                ..TuneGrid::default()
            },
        )
        .unwrap_err();
        // The other mode's values are checked first, then the flag refused.
        assert!(e.to_string().contains("outline_jump_cost = -2"), "{e}");
    }

    #[test]
    fn a_dataset_split_must_name_the_manifest_seed() {
        let scenario = Scenario::load(&std::path::PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/fixtures/tiny.toml"
        )))
        .unwrap();
        assert_eq!(
            resolve_split(&scenario, None, None).unwrap(),
            SplitSeed::new(2022, 2022)
        );
        let t = crate::split::test_seed(2022);
        assert_eq!(
            resolve_split(&scenario, None, Some(SeedChoice::Split(Split::Test))).unwrap(),
            SplitSeed::new(t, 2022)
        );
        let dir = tempfile::tempdir().unwrap();
        crate::split::write_manifest(dir.path(), t);
        let d = Some(dir.path());
        let got = resolve_split(&scenario, d, None).unwrap();
        assert_eq!((got.split, got.seed), (Split::Test, t));
        assert!(resolve_split(&scenario, d, Some(SeedChoice::Split(Split::Test))).is_ok());
        assert!(resolve_split(&scenario, d, Some(SeedChoice::Fixed(t))).is_ok());
        let e = resolve_split(&scenario, d, Some(SeedChoice::Split(Split::Dev))).unwrap_err();
        assert!(e.is_bad_input(), "{e}");
        assert!(
            e.to_string()
                .contains("--split dev asks for seed 2022 of scenario \"tiny\"")
                && e.to_string().contains(&format!("rendered with seed {t}")),
            "{e}"
        );
    }
}
