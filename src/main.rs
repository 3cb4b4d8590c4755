//! `tireeye`: the command line. Parsing and exit codes only; the crates do
//! the work. Exit codes: 0 success, 1 failure of the run (e.g. a regression
//! gate), 2 bad input (with a message naming what was wrong).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "tireeye",
    version,
    about = "Camera-based tire tread depth: simulate, measure, evaluate"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Hide progress bars.
    #[arg(long, global = true)]
    quiet: bool,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a labelled dataset from a scenario.
    Render {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Number of sequences (default: the scenario's).
        #[arg(long)]
        sequences: Option<usize>,
        /// Render only shard K of N (sequences with index % N == K), e.g. 0/2;
        /// `auto/N` takes K from a Kubernetes Indexed Job (JOB_COMPLETION_INDEX)
        /// or a Slurm array (SLURM_ARRAY_TASK_ID), `auto` also N from Slurm.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<tireeye_sim::io::shard::Shard>,
        /// Override the scenario seed.
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Measure tread depth from a dataset's frames (reads images only).
    Measure {
        /// Dataset folder (reads DIR/sequences/*/frames/*).
        dir: PathBuf,
        /// Results file.
        #[arg(long)]
        out: PathBuf,
        /// Measurement configuration (measure.toml).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Render, measure and score scenarios; write the report (report.json/md/html, plots, samples.csv).
    ///
    /// Splits: a scenario's own seed is its development split (tuning and
    /// defaults are chosen on it); `--split test` renders the test split, a
    /// seed derived from the scenario's by a fixed rule (never the dev seed),
    /// and `--seed S` renders seed S. Figures to quote come from a test split.
    /// The report records each scenario's split and seed.
    Eval {
        /// Scenario TOML files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Output folder (datasets are rendered into OUT/datasets/<name>-<split>-<seed>).
        #[arg(long)]
        out: PathBuf,
        /// Split to render: dev (each scenario's own seed; the default) or
        /// test (the seed derived from it: splitmix64(seed ^ fnv1a64("test")) >> 1).
        #[arg(long, value_enum, conflicts_with = "seed")]
        split: Option<SplitArg>,
        /// Render every scenario with this seed instead (sequences derive
        /// theirs from it and their index); split "dev" where it is the
        /// scenario's own seed, else "test".
        #[arg(long)]
        seed: Option<u64>,
        /// Reuse this dataset instead of rendering (one scenario only); its
        /// seed is its manifest's (a --split or --seed beside it must name it).
        #[arg(long)]
        dataset: Option<PathBuf>,
        /// Measurement configuration (measure.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Sequences per scenario (default: the scenario's).
        #[arg(long)]
        sequences: Option<usize>,
        /// Baseline report.json for the regression gate (refused, exit 2,
        /// when its split or seed differs from the run's).
        #[arg(long, requires = "max_regression_mm")]
        baseline: Option<PathBuf>,
        /// Largest allowed rise of a scenario's MAE over the baseline, mm.
        #[arg(long, requires = "baseline")]
        max_regression_mm: Option<f64>,
        /// Largest allowed move of one sequence's estimate from the baseline's, mm.
        #[arg(long, requires = "baseline", default_value_t = tireeye_eval::gate::DEFAULT_MAX_CHANGE_MM)]
        max_change_mm: f64,
    },
    /// Tune the configured method's own parameters: pick on dev, report the winner beside the base configuration on test.
    ///
    /// With outline = "curves": median size x edge-intensity range; with
    /// outline = "path" (the default): the outline's noise floor, jump cost
    /// and least gain. Every cell is measured on the development dataset,
    /// the best picked there; the winner and the base configuration are
    /// then measured on the test dataset.
    Tune {
        /// Scenario TOML file (its dev and test splits are rendered into
        /// OUT/datasets/) or a dataset folder (the dev dataset; needs --test-dataset).
        input: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Test dataset: the same scenario rendered with another seed
        /// (default with a scenario input: its test split, rendered).
        #[arg(long)]
        test_dataset: Option<PathBuf>,
        /// Base measurement configuration (measure.toml); its outline mode picks the grid.
        #[arg(long)]
        config: Option<PathBuf>,
        /// outline = "curves": median filter sizes, comma-separated (0, 1, 3 or 5) [default: 3,5].
        #[arg(long, value_delimiter = ',')]
        median: Option<Vec<usize>>,
        /// outline = "curves": lower edge-intensity bounds [default: 0.002,0.005].
        #[arg(long, value_delimiter = ',')]
        intensity_lo: Option<Vec<f64>>,
        /// outline = "curves": upper edge-intensity bounds [default: 0.008,0.02].
        #[arg(long, value_delimiter = ',')]
        intensity_hi: Option<Vec<f64>>,
        /// outline = "path": outline_noise_floor values [default: 16].
        #[arg(long, value_delimiter = ',')]
        noise_floor: Option<Vec<f64>>,
        /// outline = "path": outline_jump_cost values [default: 6,10,16].
        #[arg(long, value_delimiter = ',')]
        jump_cost: Option<Vec<f64>>,
        /// outline = "path": outline_min_gain values [default: 0.3,0.5].
        #[arg(long, value_delimiter = ',')]
        min_gain: Option<Vec<f64>>,
        /// Sequences to render (scenario input only; default: the scenario's).
        #[arg(long)]
        sequences: Option<usize>,
    },
    /// Write the scenario's tire as a mesh (.obj or .glb).
    ExportMesh {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Output mesh file (.obj or .glb).
        #[arg(long)]
        out: PathBuf,
        /// Sequence whose tire to export.
        #[arg(long, default_value_t = 0)]
        sequence: usize,
    },
}

/// `--split` of `tireeye eval`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum SplitArg {
    /// Each scenario's own seed.
    Dev,
    /// The seed derived from each scenario's own.
    Test,
}

impl From<SplitArg> for tireeye_eval::split::Split {
    fn from(s: SplitArg) -> Self {
        match s {
            SplitArg::Dev => Self::Dev,
            SplitArg::Test => Self::Test,
        }
    }
}

fn parse_shard(s: &str) -> Result<tireeye_sim::io::shard::Shard, String> {
    tireeye_sim::io::shard::Shard::parse(s, |key| std::env::var(key).ok())
}

/// An error with the exit code it maps to.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Self {
            code: 1,
            error: e.into(),
        }
    }
}

fn bad_input(error: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 2,
        error: error.into(),
    }
}

fn sim_failure(e: tireeye_sim::error::SimError) -> Failure {
    Failure {
        code: if e.is_bad_input() { 2 } else { 1 },
        error: e.into(),
    }
}

fn eval_failure(e: tireeye_eval::EvalError) -> Failure {
    Failure {
        code: if e.is_bad_input() { 2 } else { 1 },
        error: e.into(),
    }
}

/// Checks before any work that `out` can be the file a command writes:
/// its folder exists and it is not itself a folder.
fn check_output_file(out: &Path) -> Result<(), Failure> {
    let folder = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !folder.is_dir() {
        return Err(bad_input(anyhow::anyhow!(
            "--out {}: folder {} does not exist",
            out.display(),
            folder.display()
        )));
    }
    if out.is_dir() {
        return Err(bad_input(anyhow::anyhow!(
            "--out {}: is a folder, expected a file name",
            out.display()
        )));
    }
    Ok(())
}

/// Creates the output folder `out` before any work (exit 2 naming it when
/// it cannot be: a file in the way, no permission).
fn create_output_folder(out: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(out).map_err(|e| {
        bad_input(anyhow::anyhow!(
            "--out {}: cannot create the output folder: {e}",
            out.display()
        ))
    })
}

fn load_config(path: Option<&std::path::Path>) -> Result<tireeye_measure::MeasureConfig, Failure> {
    match path {
        Some(p) => tireeye_measure::MeasureConfig::load(p).map_err(bad_input),
        None => Ok(tireeye_measure::MeasureConfig::default()),
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    let progress = !cli.quiet;
    match cli.command {
        Command::Render {
            scenario,
            out,
            sequences,
            shard,
            seed,
        } => {
            let req = tireeye_sim::io::dataset::RenderRequest {
                scenario,
                out,
                sequences,
                shard,
                seed,
                progress,
            };
            let s = tireeye_sim::io::dataset::render_dataset(&req).map_err(sim_failure)?;
            eprintln!(
                "rendered {} sequences ({} frames) in {:.1} s, skipped {} complete; adapter: {}",
                s.rendered_sequences, s.rendered_frames, s.seconds, s.skipped_sequences, s.adapter
            );
        }
        Command::Measure { dir, out, config } => {
            let config = load_config(config.as_deref())?;
            check_output_file(&out)?;
            let results =
                tireeye_measure::measure_dataset(&dir, &config, progress).map_err(|e| {
                    let code = if e.is_bad_input() { 2 } else { 1 };
                    Failure {
                        code,
                        error: e.into(),
                    }
                })?;
            results.write_atomic(&out)?;
            let estimated = results
                .sequences
                .iter()
                .filter(|s| s.depth_mm.is_some())
                .count();
            eprintln!(
                "measured {} sequences, {estimated} with an estimate -> {}",
                results.sequences.len(),
                out.display()
            );
        }
        Command::Eval {
            scenarios,
            out,
            split,
            seed,
            dataset,
            config,
            sequences,
            baseline,
            max_regression_mm,
            max_change_mm,
        } => {
            // Everything the gate needs is checked before rendering.
            let gate = match (baseline, max_regression_mm) {
                (Some(baseline), Some(max)) => {
                    let options = tireeye_eval::gate::GateOptions {
                        max_change_mm,
                        max_regression_mm: max,
                        fail_on_missing: false,
                    };
                    options.validate().map_err(eval_failure)?;
                    let report = tireeye_eval::gate::GateReport::load(&baseline)
                        .map_err(|e| bad_input(anyhow::Error::new(e).context("baseline")))?;
                    Some((baseline, report, options))
                }
                _ => None,
            };
            create_output_folder(&out)?;
            let seed = match (split, seed) {
                (_, Some(s)) => Some(tireeye_eval::split::SeedChoice::Fixed(s)),
                (Some(s), None) => Some(tireeye_eval::split::SeedChoice::Split(s.into())),
                (None, None) => None,
            };
            let req = tireeye_eval::run::EvalRequest {
                scenarios,
                out: out.clone(),
                dataset,
                config: load_config(config.as_deref())?,
                sequences,
                seed,
                progress,
            };
            let plan = tireeye_eval::run::plan_eval(&req).map_err(eval_failure)?;
            if let Some((_, baseline_report, _)) = &gate {
                let run: Vec<_> = plan
                    .iter()
                    .map(|(s, split)| (s.name().to_owned(), *split))
                    .collect();
                tireeye_eval::gate::check_split(baseline_report, &run).map_err(eval_failure)?;
            }
            let output = tireeye_eval::run::run_eval(&req).map_err(eval_failure)?;
            println!("{}", output.table);
            eprintln!("report: {}", out.join("report.html").display());
            if let Some((baseline, baseline_report, options)) = gate {
                let new = tireeye_eval::gate::GateReport::load(&out.join("report.json"))
                    .map_err(eval_failure)?;
                let result = tireeye_eval::gate::check(&baseline_report, &new, options);
                print!("{}", result.summary());
                if !result.passed() {
                    return Err(anyhow::anyhow!(
                        "regression gate failed against {}",
                        baseline.display()
                    )
                    .into());
                }
            }
        }
        Command::Tune {
            input,
            out,
            test_dataset,
            config,
            median,
            intensity_lo,
            intensity_hi,
            noise_floor,
            jump_cost,
            min_gain,
            sequences,
        } => {
            create_output_folder(&out)?;
            let req = tireeye_eval::run::TuneRequest {
                input,
                test_dataset,
                out: out.clone(),
                config: load_config(config.as_deref())?,
                grid: tireeye_eval::run::TuneGrid {
                    median_sizes: median.map(|v| v.into_iter().map(|m| m as f64).collect()),
                    intensity_lo,
                    intensity_hi,
                    noise_floor,
                    jump_cost,
                    min_gain,
                },
                sequences,
                progress,
            };
            let output = tireeye_eval::run::run_tune(&req).map_err(eval_failure)?;
            println!("{}", output.report.markdown());
            match output.best_config {
                Some(_) => eprintln!("best setting: {}", out.join("measure.toml").display()),
                None => eprintln!("no cell gave an estimate: no measure.toml written"),
            }
        }
        Command::ExportMesh {
            scenario,
            out,
            sequence,
        } => {
            let scenario = tireeye_sim::scenario::Scenario::load(&scenario).map_err(sim_failure)?;
            let params = scenario.sequence(sequence).map_err(sim_failure)?;
            let model = tireeye_sim::model::SceneModel::new(&params).map_err(sim_failure)?;
            tireeye_sim::io::export::export_mesh(&model.tire_mesh(), &out).map_err(sim_failure)?;
            eprintln!("wrote {}", out.display());
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", message(&f.error));
            ExitCode::from(f.code)
        }
    }
}

/// The error and its causes, each printed once: a cause whose text the
/// message already holds (our errors name their I/O cause) is not repeated.
fn message(error: &anyhow::Error) -> String {
    let mut text = error.to_string();
    for cause in error.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}
