//! tireeye-measure: the TireEye method (PHM Society 2022, Section 3) on
//! images only — it never sees labels or truth.
//!
//! Per frame ([`measure_frame`]): median filter ([`median`]) → Gaussian
//! ([`blur`]) → Sobel, non-maximum suppression, hysteresis ([`canny`]) with
//! thresholds searched to reach an edge-intensity range ([`adaptive`]) →
//! edge curves with gap tolerance and short-curve removal ([`curves`]) →
//! U-groove localisation and robust line fits giving a sub-pixel `dp_px`
//! ([`groove`], [`fit`]). Per sequence ([`measure_sequence`]): TWI frames,
//! `h_twi_px = dp − dp_min`, `depth_mm = 1.6 · dp / h_twi_px` ([`sequence`]).
//! Per dataset ([`measure_dataset`]): what `tireeye measure` writes to
//! `results.json` ([`dataset`]). Every tunable is in [`MeasureConfig`]
//! (`measure.toml`).
//!
//! Image conventions: row-major 8-bit luma, pixel centres at integer
//! coordinates, x right, y down.

#[macro_use]
mod simd;

pub mod adaptive;
pub mod band;
pub mod blur;
pub mod calibration;
pub mod canny;
pub mod config;
pub mod curves;
pub mod dataset;
pub mod error;
pub mod exact;
pub mod fit;
pub mod frame;
#[cfg(test)]
mod fuzz;
pub mod groove;
pub mod image;
pub mod median;
pub mod outline;
pub mod sequence;
pub mod smooth;

pub use calibration::{Calibration, TireSize};
pub use config::{MapSmoothing, MeasureConfig, Method, OutlineMode, TreadModel};
pub use dataset::{FileIssue, FrameResult, Results, SequenceResult, measure_dataset};
pub use error::MeasureError;
pub use fit::Line;
pub use frame::{FrameMeasurement, FrameReason, GrooveAlternative, Measurer, measure_frame};
pub use groove::RoadSide;
pub use image::{FrameLoader, GrayImage};
pub use sequence::{
    PassEstimate, SequenceEstimate, SequenceReason, measure_sequence, measure_sequence_with,
    reading_angle, select_track,
};
