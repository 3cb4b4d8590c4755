//! `tireeye`: the command line. Parsing and exit codes only; the crates do
//! the work. Exit codes: 0 success, 1 failure of the run (e.g. a regression
//! gate), 2 bad input (with a message naming what was wrong).

use std::path::PathBuf;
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
        /// Render only shard K of N (sequences with index % N == K), e.g. 0/2.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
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

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("expected K/N, got {s:?}"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("expected K/N with integers, got {s:?}"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("expected K/N with integers, got {s:?}"))?;
    if n == 0 || k >= n {
        return Err(format!("expected K/N with 0 <= K < N, got {s:?}"));
    }
    Ok((k, n))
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
            let req = tireeye_sim::dataset::RenderRequest {
                scenario,
                out,
                sequences,
                shard,
                seed,
                progress,
            };
            let s = tireeye_sim::dataset::render_dataset(&req).map_err(sim_failure)?;
            eprintln!(
                "rendered {} sequences ({} frames) in {:.1} s, skipped {} complete; adapter: {}",
                s.rendered_sequences, s.rendered_frames, s.seconds, s.skipped_sequences, s.adapter
            );
        }
        Command::Measure { dir, out, config } => {
            let config = match config {
                Some(p) => tireeye_measure::MeasureConfig::load(&p).map_err(bad_input)?,
                None => tireeye_measure::MeasureConfig::default(),
            };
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
        Command::ExportMesh {
            scenario,
            out,
            sequence,
        } => {
            let scenario = tireeye_sim::scenario::Scenario::load(&scenario).map_err(sim_failure)?;
            let params = scenario.sequence(sequence).map_err(sim_failure)?;
            let model = tireeye_sim::model::SceneModel::new(&params).map_err(sim_failure)?;
            tireeye_sim::export::export_mesh(&model.tire_mesh(), &out).map_err(sim_failure)?;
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
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}
