#![doc = include_str!("../README.md")]

pub mod assets;
pub mod calibration;
pub mod camera;
pub mod effects;
pub mod error;
#[cfg(test)]
mod fuzz;
pub mod io;
pub mod model;
pub mod pipeline;
pub mod render;
pub mod road;
pub mod scenario;
pub mod scene;
pub mod seed;
pub mod tire;
pub mod truth;

pub use error::SimError;
