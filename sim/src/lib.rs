//! tireeye-sim: scene model, meshes, the headless wgpu renderer and the
//! dataset writer.

pub mod camera;
pub mod effects;
pub mod error;
pub mod export;
pub mod model;
pub mod scenario;
pub mod scene;
pub mod tire;
pub mod truth;

pub use error::SimError;
