//! tireeye-eval: scoring of the tread-depth method against the simulator's
//! truth, error decomposition, reports (JSON, Markdown, HTML with inline SVG,
//! CSV), plots, overlays, the regression gate and the tuning report.
//!
//! The crate is format-agnostic: the CLI's adapter joins sim's truth with
//! measure's results into [`SequenceOutcome`]s ([`outcome`]) and hands them here.

// Tests may unwrap: a panic there is a failed test, not a user-facing crash.
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]

pub mod atomic;
pub mod decompose;
pub mod error;
pub mod fonts;
pub mod gate;
pub mod metrics;
pub mod outcome;
pub mod overlay;
pub mod plots;
pub mod report;
pub mod tune;

pub use error::EvalError;
pub use outcome::{FrameOutcome, SequenceOutcome, TWI_NOMINAL_HEIGHT_MM, TwiPass};
