//! tireeye-sim: scene model, meshes, the headless wgpu renderer and the
//! dataset writer.

pub mod assets;
pub mod calibration;
pub mod camera;
pub mod dataset;
pub mod effects;
pub mod error;
pub mod export;
pub mod fsio;
#[cfg(test)]
mod fuzz;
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
