#![doc = include_str!("../README.md")]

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
pub mod edge;
pub mod error;
pub mod exact;
pub mod fit;
pub mod frame;
#[cfg(test)]
mod fuzz;
pub mod gradient;
pub mod groove;
pub mod image;
#[cfg(test)]
mod layers;
pub mod median;
pub mod outline;
pub mod sequence;
pub mod smooth;

pub use calibration::{Calibration, TireSize};
pub use config::{
    Encoding, MapSmoothing, MeasureConfig, Method, OutlineMode, Subpixel, TreadModel,
};
pub use dataset::{FileIssue, FrameResult, Results, SequenceResult, measure_dataset};
pub use error::MeasureError;
pub use fit::Line;
pub use frame::{FrameMeasurement, FrameReason, GrooveAlternative, Measurer, measure_frame};
pub use groove::{FrameOutline, RoadSide};
pub use image::{FrameLoader, GrayImage};
pub use sequence::{
    PassEstimate, SequenceEstimate, SequenceReason, measure_sequence, measure_sequence_with,
    read_on_track, reading_angle, select_track,
};
