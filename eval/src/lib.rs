#![doc = include_str!("../README.md")]
// Tests may unwrap: a panic there is a failed test, not a user-facing crash.
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]

pub mod atomic;
pub mod decompose;
pub mod error;
pub mod fonts;
#[cfg(test)]
mod fuzz;
pub mod gate;
pub mod join;
pub mod metrics;
pub mod outcome;
pub mod overlay;
pub mod plots;
pub mod report;
pub mod run;
pub mod split;
pub mod tune;

pub use error::EvalError;
pub use outcome::{ExactAngles, FrameOutcome, SequenceOutcome, TWI_NOMINAL_HEIGHT_MM, TwiPass};
