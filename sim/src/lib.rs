//! tireeye-sim: scene model, meshes, the headless wgpu renderer and the
//! dataset writer.

pub mod camera;
pub mod scene;
pub mod assets;
pub mod render;
pub mod road;
