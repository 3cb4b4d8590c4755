//! Errors raised while serde reads the scenario tree, and their mapping to
//! [`SimError`]: the tree's deserializer ([`super::de`]) attaches the dotted
//! key and the origin (file, line) of the value being read, so each error
//! names the file, the line, the key and what was expected.

use std::fmt;
use std::path::Path;

use serde::de::{Expected, Unexpected};

use super::tree::Origin;
use crate::error::SimError;

/// What went wrong, in serde's terms.
#[derive(Debug, Clone)]
pub(super) enum Kind {
    /// A range or consistency check failed.
    Invalid(String),
    /// A value of the wrong type.
    WrongType { expected: String, found: String },
    /// A key the table does not know; the known keys.
    UnknownKey(String),
}

/// An error with the key and origin of the value it concerns.
#[derive(Debug, Clone)]
pub(super) struct DeError {
    pub kind: Kind,
    /// Dotted key (set by the innermost value's deserializer).
    pub key: Option<String>,
    pub origin: Option<Origin>,
}

impl DeError {
    fn new(kind: Kind) -> Self {
        Self {
            kind,
            key: None,
            origin: None,
        }
    }

    /// Places the error at `key`/`origin` unless a deeper value already did.
    pub fn at(mut self, key: &str, origin: Option<&Origin>) -> Self {
        if self.key.is_none() {
            self.key = Some(key.to_string());
            self.origin = origin.cloned();
        }
        self
    }

    /// The error as the crate's, naming `file` when the value has no origin.
    pub fn into_sim(self, file: &Path) -> SimError {
        let file = self.origin.as_ref().map_or(file, |o| &o.file).to_path_buf();
        let line = self.origin.as_ref().map(|o| o.line);
        let key = self.key.unwrap_or_default();
        match self.kind {
            Kind::Invalid(message) => SimError::InvalidValue {
                file,
                line,
                key,
                message,
            },
            Kind::WrongType { expected, found } => SimError::WrongType {
                file,
                line,
                key,
                expected,
                found,
            },
            Kind::UnknownKey(known) => SimError::UnknownKey {
                file,
                line,
                key,
                known,
            },
        }
    }
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            Kind::Invalid(m) => f.write_str(m),
            Kind::WrongType { expected, found } => write!(f, "must be {expected}, found {found}"),
            Kind::UnknownKey(known) => write!(f, "unknown key (known keys here: {known})"),
        }
    }
}

impl std::error::Error for DeError {}

/// serde's type names in the scenario format's words.
fn expected_in_words(exp: &dyn Expected) -> String {
    let s = exp.to_string();
    match s.as_str() {
        "f32" | "f64" => "a number".into(),
        "u8" | "u16" | "u32" | "u64" | "usize" | "i8" | "i16" | "i32" | "i64" | "isize" => {
            "an integer".into()
        }
        "a sequence" => "an array".into(),
        "a map" => "a table".into(),
        _ if s.starts_with("struct ") => "a table".into(),
        _ => s,
    }
}

fn found_in_words(unexp: &Unexpected<'_>) -> String {
    match unexp {
        Unexpected::Bool(_) => "a boolean".into(),
        Unexpected::Unsigned(_) | Unexpected::Signed(_) => "an integer".into(),
        Unexpected::Float(_) => "a float".into(),
        Unexpected::Char(_) | Unexpected::Str(_) => "a string".into(),
        Unexpected::Seq => "an array".into(),
        Unexpected::Map => "a table".into(),
        Unexpected::Other(s) => (*s).into(),
        other => other.to_string(),
    }
}

impl serde::de::Error for DeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Self::new(Kind::Invalid(msg.to_string()))
    }

    fn invalid_type(unexp: Unexpected<'_>, exp: &dyn Expected) -> Self {
        Self::new(Kind::WrongType {
            expected: expected_in_words(exp),
            found: found_in_words(&unexp),
        })
    }

    fn invalid_value(unexp: Unexpected<'_>, exp: &dyn Expected) -> Self {
        Self::new(Kind::Invalid(format!("{unexp} is not {exp}")))
    }

    fn invalid_length(len: usize, exp: &dyn Expected) -> Self {
        Self::new(Kind::Invalid(format!("needs {exp}, got {len} values")))
    }

    fn unknown_variant(variant: &str, expected: &'static [&'static str]) -> Self {
        Self::new(Kind::Invalid(format!(
            "{variant:?} is not one of {expected:?}"
        )))
    }

    fn unknown_field(_field: &str, expected: &'static [&'static str]) -> Self {
        Self::new(Kind::UnknownKey(expected.join(", ")))
    }
}
