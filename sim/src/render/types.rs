//! The renderer's public data: its constants, options, output frame,
//! adapter summary and error type, shared by every other module of
//! `render` (and re-exported there).

use serde::Serialize;

use crate::scene::{MATERIAL_COUNT, MaterialId};

/// Multisample count of the main pass (4× is what every WebGPU adapter,
/// lavapipe included, guarantees).
pub const MSAA_SAMPLES: u32 = 4;
/// Frames in flight between [`Renderer::submit`](super::Renderer::submit)
/// and [`Renderer::collect`](super::Renderer::collect).
pub const READBACK_SLOTS: usize = 3;
/// Near plane in mm: nearer than any part of the scene to a wheel-well
/// camera (the arch keeps 25 mm), far enough for depth precision.
pub const NEAR_MM: f64 = 10.0;

/// Errors of the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU adapter (hardware or software) could be opened.
    #[error(
        "no GPU adapter: {0} (install a Vulkan driver such as mesa-vulkan-drivers/lavapipe, or choose one with WGPU_BACKEND / WGPU_ADAPTER_NAME)"
    )]
    NoAdapter(String),
    /// The adapter refused to open a device.
    #[error("cannot open a GPU device on {adapter}: {reason}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// What wgpu reported.
        reason: String,
    },
    /// The render options are unusable.
    #[error("invalid render options: {0}")]
    InvalidOptions(String),
    /// A sequence's scene data is inconsistent.
    #[error("invalid scene: {0}")]
    InvalidScene(String),
    /// The frame's camera resolution differs from the renderer's.
    #[error(
        "camera resolution {camera_w}×{camera_h} differs from the renderer's {render_w}×{render_h}"
    )]
    ResolutionMismatch {
        /// Camera width.
        camera_w: u32,
        /// Camera height.
        camera_h: u32,
        /// Renderer width.
        render_w: u32,
        /// Renderer height.
        render_h: u32,
    },
    /// The lens distortion needs a larger undistorted field than supported.
    #[error("lens distortion too strong: the undistorted image needs {0} px of margin")]
    DistortionTooStrong(u32),
    /// `submit` was called before `load_sequence`.
    #[error("no sequence loaded: call load_sequence before submit")]
    NoSequence,
    /// `collect` was called with no frame in flight.
    #[error("no frame in flight: call submit before collect")]
    NothingInFlight,
    /// wgpu reported an error (validation, out of memory, device lost).
    #[error("GPU error: {0}")]
    Gpu(String),
}

/// Render settings fixed for a renderer's lifetime.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderOptions {
    /// Output width in pixels; must equal the cameras' `Intrinsics::width`.
    pub width: u32,
    /// Output height in pixels; must equal the cameras' `Intrinsics::height`.
    pub height: u32,
    /// Supersampling factor per axis on top of 4× MSAA (1 = none).
    pub supersample: u32,
    /// Produce the per-pixel [`MaterialId`] mask.
    pub write_mask: bool,
    /// Produce the per-pixel distance from the camera centre.
    pub write_depth: bool,
    /// Shadow map edge in texels.
    pub shadow_map_size: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 1920,
            height: 1080,
            supersample: 1,
            write_mask: false,
            write_depth: false,
            shadow_map_size: 2048,
        }
    }
}

/// One rendered frame, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedFrame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// sRGB 8-bit RGB, `width · height · 3` bytes.
    pub rgb: Vec<u8>,
    /// [`MaterialId`] per pixel (when `write_mask`).
    pub mask: Option<Vec<u8>>,
    /// Distance from the camera centre in mm per pixel, `+inf` where nothing
    /// was drawn (when `write_depth`).
    pub depth: Option<Vec<f32>>,
}

/// Which adapter renders, for the dataset manifest.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AdapterSummary {
    /// Adapter name, e.g. `llvmpipe (LLVM 15.0.7, 256 bits)`.
    pub name: String,
    /// Backend, e.g. `vulkan`, `gl`.
    pub backend: String,
    /// Driver name.
    pub driver: String,
    /// Driver version details.
    pub driver_info: String,
    /// `Cpu`, `DiscreteGpu`, …
    pub device_type: String,
}

/// Linear albedos per [`MaterialId`] that suit the default scenes: dark
/// rubber (≈ 0.04), a white road tint (the road texture carries the
/// surface's own albedo), grey arch liner, light stones.
pub fn default_albedo() -> [[f32; 3]; MATERIAL_COUNT] {
    let mut a = [[0.0; 3]; MATERIAL_COUNT];
    a[MaterialId::Background as usize] = [0.0, 0.0, 0.0];
    a[MaterialId::Tread as usize] = [0.045, 0.045, 0.048];
    a[MaterialId::Groove as usize] = [0.04, 0.04, 0.043];
    a[MaterialId::Twi as usize] = [0.045, 0.045, 0.048];
    a[MaterialId::Sidewall as usize] = [0.035, 0.035, 0.038];
    a[MaterialId::Road as usize] = [1.0, 1.0, 1.0];
    a[MaterialId::Arch as usize] = [0.08, 0.08, 0.085];
    a[MaterialId::Debris as usize] = [0.3, 0.28, 0.25];
    a[MaterialId::Fill as usize] = [0.12, 0.10, 0.08];
    a
}
