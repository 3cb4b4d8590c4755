//! The crate's error type.

use std::path::{Path, PathBuf};

/// Everything that can go wrong in `tireeye-measure`.
///
/// [`MeasureError::is_bad_input`] tells the CLI which errors are the user's
/// input (exit code 2 in DESIGN.md) and which are failures of the run (1).
#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    /// Pixel data whose length is not the image's `width * height`.
    #[error(
        "image data of {len} values for {width} × {height} pixels: expected width × height values"
    )]
    ImageSize {
        /// The width given, pixels.
        width: usize,
        /// The height given, pixels.
        height: usize,
        /// The data's length.
        len: usize,
    },
    /// The configuration file could not be read.
    #[error("cannot read config {path}: {source}")]
    ConfigIo {
        /// The config file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The configuration file is not valid TOML, has an unknown key or a bad value.
    #[error("bad config {path}: {message}")]
    Config {
        /// The config file.
        path: PathBuf,
        /// What is wrong, naming the key (from the TOML parser).
        message: String,
    },
    /// The configuration file sets in pixels a size that is a fraction
    /// (of the frame height or the groove width): the key to use is named.
    #[error("bad config {path}: unknown key `{key}`: use `{use_key}`, {unit}")]
    ConfigPixelKey {
        /// The config file.
        path: PathBuf,
        /// The key as written.
        key: &'static str,
        /// The fraction key to use.
        use_key: &'static str,
        /// The unit of the fraction key.
        unit: &'static str,
    },
    /// A configuration value is out of its allowed range.
    #[error("bad config value{} `{key}` = {value}: expected {expected}", in_file(.path.as_deref()))]
    ConfigValue {
        /// The config file, when the configuration was read from one.
        path: Option<PathBuf>,
        /// The key.
        key: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: String,
    },
    /// The dataset directory (or its `sequences/` folder) does not exist.
    #[error("dataset directory {path} not found (expected DIR/sequences/*/frames/*.png|jpg)")]
    MissingDir {
        /// The missing directory.
        path: PathBuf,
    },
    /// Two files of a sequence carry the same frame index.
    #[error("frame {index} is both {first} and {second}: remove one")]
    DuplicateFrame {
        /// The index both file names parse to.
        index: u64,
        /// The first file (by name).
        first: PathBuf,
        /// The other file.
        second: PathBuf,
    },
    /// An image could not be decoded (empty, truncated, not PNG/JPEG).
    #[error("cannot decode image {path}: {message}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A file or directory could not be read or written.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A sequence's `calibration.json` is missing, unreadable or has a bad
    /// value (needed by `method = "exact"`).
    #[error("bad calibration {path}: {message}")]
    Calibration {
        /// The calibration file.
        path: PathBuf,
        /// What is wrong, naming the key.
        message: String,
    },
    /// Results could not be serialised.
    #[error("cannot serialise results: {0}")]
    Json(#[from] serde_json::Error),
}

/// " in FILE" for a value read from a file, else nothing.
fn in_file(path: Option<&Path>) -> String {
    path.map(|p| format!(" in {}", p.display()))
        .unwrap_or_default()
}

impl MeasureError {
    /// A [`MeasureError::ConfigValue`] with the file it was read from; any
    /// other error unchanged.
    pub fn in_file(self, file: &Path) -> Self {
        match self {
            Self::ConfigValue {
                key,
                value,
                expected,
                ..
            } => Self::ConfigValue {
                path: Some(file.to_path_buf()),
                key,
                value,
                expected,
            },
            other => other,
        }
    }

    /// True for errors caused by the user's input (bad config, missing
    /// dataset directory): the CLI exits with code 2 for these, 1 otherwise.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Self::ConfigIo { .. }
                | Self::Config { .. }
                | Self::ConfigPixelKey { .. }
                | Self::ConfigValue { .. }
                | Self::MissingDir { .. }
                | Self::Calibration { .. }
                | Self::DuplicateFrame { .. }
        )
    }
}
