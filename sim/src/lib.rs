//! tireeye-sim: scene model, meshes, the headless wgpu renderer and the
//! dataset writer.

pub mod camera;
pub mod effects;
pub mod scene;
