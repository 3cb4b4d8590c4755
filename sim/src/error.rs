//! The error type of the simulator crate.
//!
//! Variants fall in two groups: bad input (a scenario file, a tire size, a
//! parameter or an output path the user gave is wrong; the CLI exits with
//! code 2, see [`SimError::is_bad_input`]) and failures of the run itself.
//! Messages name the file, the key (dotted path), the line where known, the
//! value and what was expected.

use std::path::PathBuf;

/// Errors of scenario loading, geometry, truth and export.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read or written.
    #[error("{action} {}: {source}", path.display())]
    Io {
        /// What was being done ("cannot read", "cannot write", …).
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// The scenario file is not valid TOML.
    #[error("{}: TOML syntax error{}: {message}", file.display(), line_suffix(*line))]
    TomlSyntax {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line of the error, when known.
        line: Option<usize>,
        /// The parser's message.
        message: String,
    },
    /// A key the scenario format does not know.
    #[error("{}{}: unknown key `{key}` (known keys here: {known})", file.display(), line_suffix(*line))]
    UnknownKey {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line of the key.
        line: Option<usize>,
        /// Dotted path of the key.
        key: String,
        /// The keys accepted in that table, comma-separated.
        known: String,
    },
    /// A value of the wrong type.
    #[error("{}{}: `{key}` must be {expected}, found {found}", file.display(), line_suffix(*line))]
    WrongType {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line of the value.
        line: Option<usize>,
        /// Dotted path of the key.
        key: String,
        /// The expected type, in words.
        expected: String,
        /// What the file holds there.
        found: String,
    },
    /// A value of the right type outside its valid range, or a combination of
    /// values that gives impossible geometry.
    #[error("{}{}: `{key}` {message}", file.display(), line_suffix(*line))]
    InvalidValue {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line of the value.
        line: Option<usize>,
        /// Dotted path of the key.
        key: String,
        /// What is wrong, including the value.
        message: String,
    },
    /// A tire size string that is not an ISO metric size like `205/50 R17`.
    #[error("malformed tire size {value:?}: {reason} (expected e.g. \"205/50 R17\")")]
    TireSize {
        /// The string as given.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Tire, camera or motion parameters that describe impossible geometry
    /// (outside a scenario file, e.g. built in code).
    #[error("impossible geometry: `{key}` {message}")]
    Geometry {
        /// Dotted path of the offending parameter.
        key: String,
        /// What is wrong, including the value.
        message: String,
    },
    /// An effect (`sim::effects`) rejected its parameters or inputs.
    #[error("effect: {0}")]
    Effect(#[from] crate::effects::EffectError),
    /// A sequence or frame index beyond the scenario's count.
    #[error("{what} index {index} out of range (count {count})")]
    IndexOutOfRange {
        /// "sequence" or "frame".
        what: &'static str,
        /// The index asked for.
        index: usize,
        /// How many there are.
        count: usize,
    },
    /// An export path whose extension names no supported format.
    #[error("cannot export to {}: unknown format (use .obj or .glb)", path.display())]
    UnknownFormat {
        /// The output path.
        path: PathBuf,
    },
    /// The analytic truth solver found no grazing ray (the camera does not
    /// see the tire's outline at the groove's column).
    #[error("no outline found: {0}")]
    NoOutline(String),
    /// The renderer failed (no adapter, device lost, …).
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// A scene asset (OBJ/glTF) is missing or malformed.
    #[error(transparent)]
    Asset(#[from] crate::assets::AssetError),
    /// An image or depth file could not be encoded.
    #[error("cannot encode {}: {message}", path.display())]
    Encode {
        /// The file being written.
        path: PathBuf,
        /// What the encoder reported.
        message: String,
    },
    /// An output folder that holds something else, or an inconsistent dataset.
    #[error("{}: {message}", path.display())]
    Dataset {
        /// The folder or file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A command-line argument outside its valid range.
    #[error("{0}")]
    BadArgument(String),
}

impl SimError {
    /// True for errors caused by the user's input (scenario, size string,
    /// parameters, paths); the CLI maps these to exit code 2.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Io { .. }
            | Self::TomlSyntax { .. }
            | Self::UnknownKey { .. }
            | Self::WrongType { .. }
            | Self::InvalidValue { .. }
            | Self::TireSize { .. }
            | Self::Geometry { .. }
            | Self::IndexOutOfRange { .. }
            | Self::UnknownFormat { .. } => true,
            Self::Render(e) => matches!(e, crate::render::RenderError::NoAdapter(_)),
            Self::Asset(_) | Self::Dataset { .. } | Self::BadArgument(_) => true,
            Self::NoOutline(_) | Self::Encode { .. } | Self::Effect(_) => false,
        }
    }
}

fn line_suffix(line: Option<usize>) -> String {
    line.map(|l| format!(":{l}")).unwrap_or_default()
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;

    #[test]
    fn messages_name_file_key_and_line() {
        let e = SimError::WrongType {
            file: PathBuf::from("s.toml"),
            line: Some(7),
            key: "tire.depth_mm".into(),
            expected: "a number".into(),
            found: "a string".into(),
        };
        let msg = e.to_string();
        assert!(msg.contains("s.toml:7"), "{msg}");
        assert!(msg.contains("tire.depth_mm"), "{msg}");
        assert!(e.is_bad_input());
        assert!(!SimError::NoOutline("x".into()).is_bad_input());
    }
}
