//! Errors of the evaluation crate.

use std::path::PathBuf;

/// Everything that can go wrong while scoring, reporting, gating or tuning.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// An outcome handed to eval holds a value that cannot be scored.
    #[error(
        "scenario {scenario:?}, sequence {sequence}: field {field} = {value} is invalid: {expected}"
    )]
    InvalidOutcome {
        /// Scenario of the offending sequence.
        scenario: String,
        /// Sequence index within the scenario.
        sequence: u32,
        /// Name of the field (e.g. `true_depth_mm`, `passes[0].h_twi_px_est`).
        field: String,
        /// The value as found.
        value: String,
        /// What was expected instead.
        expected: &'static str,
    },
    /// Two scenario runs (or tuning cells) share one name, so their figures would be mixed.
    #[error("duplicate {what} {name:?}")]
    Duplicate {
        /// What is duplicated ("scenario", "tuning cell").
        what: &'static str,
        /// The duplicated name.
        name: String,
    },
    /// A frame buffer does not match its stated size.
    #[error("frame buffer holds {actual} bytes, {width}×{height} RGB needs {expected}")]
    FrameSize {
        /// Frame width in px.
        width: u32,
        /// Frame height in px.
        height: u32,
        /// Bytes needed (width · height · 3).
        expected: usize,
        /// Bytes given.
        actual: usize,
    },
    /// Nothing to do: e.g. a tuning grid without cells.
    #[error("empty input: {0}")]
    Empty(&'static str),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A JSON file could not be read or written.
    #[error("{path}: JSON: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
    /// Serialising the TOML snippet failed.
    #[error("TOML: {0}")]
    Toml(#[from] toml::ser::Error),
    /// Drawing a plot failed (plotters' message).
    #[error("plot {plot}: {message}")]
    Plot {
        /// Which plot.
        plot: String,
        /// What plotters reported.
        message: String,
    },
    /// A dataset (truth, frames or results) is inconsistent or incomplete.
    #[error("{path}: {message}")]
    Dataset {
        /// The file or folder at fault.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Loading a scenario or rendering failed.
    #[error(transparent)]
    Sim(#[from] tireeye_sim::error::SimError),
    /// Measuring failed.
    #[error(transparent)]
    Measure(#[from] tireeye_measure::MeasureError),
    /// A command-line argument is unusable.
    #[error("{0}")]
    BadArgument(String),
    /// Encoding a PNG, or turning an overlay PNG into its JPEG thumbnail,
    /// failed.
    #[error("PNG {path}: {source}")]
    Image {
        /// The file that was being written.
        path: PathBuf,
        /// The underlying error.
        source: image::ImageError,
    },
}

impl EvalError {
    /// Whether the error is the user's input (exit code 2) rather than a
    /// failure of the run (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::InvalidOutcome { .. }
            | Self::Duplicate { .. }
            | Self::Empty(_)
            | Self::Dataset { .. }
            | Self::Json { .. }
            | Self::BadArgument(_) => true,
            Self::Sim(e) => e.is_bad_input(),
            Self::Measure(e) => e.is_bad_input(),
            // Reading a dataset file that is not there is bad input; a
            // failed write is the run's failure, but both surface as Io.
            Self::Io { source, .. } => source.kind() == std::io::ErrorKind::NotFound,
            Self::FrameSize { .. } | Self::Toml(_) | Self::Plot { .. } | Self::Image { .. } => {
                false
            }
        }
    }
}
