//! Headless wgpu renderer of the wheel-well view.
//!
//! What is drawn: the road plane z = 0 textured with the sequence's
//! [`RoadTexture`] (repeat; texture point = world (x, y) − road offset; row
//! index along world x), the tire mesh rotated by the wheel angle about world
//! +y (`DMat4::from_rotation_y`), steered about world +z
//! (`DMat4::from_rotation_z`) and translated to the wheel centre, and the
//! static meshes in the world frame. Lighting is Lambertian: per-pixel linear
//! value = exposure · albedo · (ambient + sun · max(0, n·l) · visibility),
//! plus, on road texels with a specular strength (the texture's alpha is
//! `1 − strength`; wet patches), a water film's sun highlight
//! (Schlick Fresnel, normalised Blinn–Phong, see `scene.wgsl`),
//! with the sun's visibility from an orthographic shadow map fitted to the
//! visible region (3×3 PCF of 2×2 comparisons); then a tone curve (linear
//! up to 0.8, exponential shoulder) and sRGB encoding.
//!
//! Projection matches [`Camera`] exactly: the clip transform is built from K,
//! R, t (not from a GL-style perspective), OpenCV pixel centres at integer
//! coordinates map to framebuffer pixel centres (+0.5), and depth is
//! reversed and infinite (`z_ndc = near / z_cam`, cleared to 0, compare
//! greater) for uniform precision from 10 mm outwards.
//!
//! Pipeline per frame: (1) shadow pass (skipped without sun); (2) main pass into a 4× multisampled
//! target of `supersample ×` the output resolution plus a margin, rendered
//! *undistorted* (the margin covers the undistorted corners of a barrel
//! lens); hardware resolve (in linear light: the target is sRGB); (3) post
//! pass: each output pixel looks up the undistorted position of its centre in
//! a distortion map (computed on the GPU once per intrinsics by iterating
//! like [`crate::camera::Intrinsics::undistort`]), integrates the resolved
//! image over an `s × s` grid across its footprint (bilinear, linear light)
//! and, on request, takes the material id and the camera distance from the
//! multisample nearest to its centre. With `supersample = s` the outline is
//! integrated with `4 s²` samples per pixel.
//! Shortcut: with no lens distortion, `s = 1` and neither mask nor distance
//! requested, the post pass would be a texel-for-texel copy, so the main
//! pass renders at the output size (no margins) and resolves straight into
//! the output target (same pixel-centre convention; the colour may differ
//! from the post-pass path by one sRGB level from rounding).
//!
//! GL backend: not supported (the distance target, R32Float, is not
//! renderable there and frames came out black); [`Renderer::with_context`]
//! refuses GL adapters with [`RenderError::NoAdapter`]. [`GpuContext::new`]
//! opens Vulkan only, and the other backends only if Vulkan has no adapter,
//! unless `WGPU_BACKEND` chooses.
//!
//! Frames are pipelined: [`Renderer::submit`] queues a frame, and
//! [`Renderer::collect`] returns the oldest one (FIFO) once its readback
//! buffer is mapped; [`READBACK_SLOTS`] frames can be in flight, so the
//! caller's CPU work on one frame overlaps the GPU work on the next.
//!
//! Adapter choice follows wgpu's environment variables: `WGPU_BACKEND`
//! (e.g. `vulkan`, `gl`), `WGPU_ADAPTER_NAME` (substring, case-insensitive,
//! e.g. `llvmpipe`), `WGPU_POWER_PREF` (`low`, `high`).

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use glam::{DMat4, DVec2, DVec3};
use serde::Serialize;

use crate::camera::{Camera, Intrinsics};
use crate::scene::{FrameScene, MATERIAL_COUNT, MaterialId, Mesh, RoadTexture, SequenceScene};

/// Multisample count of the main pass (4× is what every WebGPU adapter,
/// lavapipe included, guarantees).
pub const MSAA_SAMPLES: u32 = 4;
/// Frames in flight between [`Renderer::submit`] and [`Renderer::collect`].
pub const READBACK_SLOTS: usize = 3;
/// Near plane in mm: nearer than any part of the scene to a wheel-well
/// camera (the arch keeps 25 mm), far enough for depth precision.
pub const NEAR_MM: f64 = 10.0;
/// Half the side of the road quad around the origin, mm: beyond any visible
/// road for cameras up to a few metres high.
const ROAD_HALF_EXTENT_MM: f32 = 20_000.0;
/// Fixed-point iterations of the distortion inverse in the shader, as in
/// `camera.rs` (`UNDISTORT_ITERATIONS`).
const UNDISTORT_ITERATIONS: u32 = 20;
/// Largest internal margin, as a fraction of the internal size, that a
/// strong barrel lens may demand before the distortion is refused.
const MAX_MARGIN_FRACTION: f64 = 0.5;
/// Distance along rays that miss the road, mm, when fitting the shadow map.
const SHADOW_FIT_MAX_RAY_MM: f64 = 3_000.0;
/// Margin around the shadow map's fitted extent (fraction of the extent).
const SHADOW_FIT_MARGIN: f64 = 0.02;
/// Margin of the shadow map's depth range, mm.
const SHADOW_DEPTH_MARGIN_MM: f64 = 10.0;
/// Receiver normal offset against shadow acne, in shadow texels.
const SHADOW_NORMAL_OFFSET_TEXELS: f64 = 1.5;
/// Constant and slope-scaled depth bias of the shadow pass (acne on the
/// tread at grazing sun).
const SHADOW_DEPTH_BIAS: i32 = 2;
const SHADOW_SLOPE_BIAS: f32 = 2.0;

/// Angular sectors of the tire mesh (about its y axis) for view and shadow
/// culling: a wheel-well camera sees only a quarter of the tire or less, and
/// llvmpipe's vertex stage is its least parallel part.
const TIRE_SECTORS: usize = 64;

/// Colour formats of the main and output targets.
const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const MASK_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Uint;
const DISTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SHADOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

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

/// An opened adapter and device; cheap to clone, so several renderers (e.g.
/// tests) can share one device.
#[derive(Clone)]
pub struct GpuContext {
    adapter: wgpu::Adapter,
    device: wgpu::Device,
    queue: wgpu::Queue,
    errors: Arc<Mutex<Vec<String>>>,
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.adapter.get_info().name)
            .finish()
    }
}

impl GpuContext {
    /// Opens the adapter chosen by wgpu's environment variables (see the
    /// module doc) and a device on it.
    pub fn new() -> Result<Self, RenderError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, RenderError> {
        let from_env = wgpu::InstanceDescriptor::new_without_display_handle_from_env;
        // Vulkan first: creating the GL backend initialises EGL, which is slow
        // and noisy ("XDG_RUNTIME_DIR is invalid") on headless machines. The
        // other backends are tried only when Vulkan offers no adapter, unless
        // WGPU_BACKEND chooses.
        let adapter = if wgpu::Backends::from_env().is_some() {
            Self::open_adapter(from_env()).await?
        } else {
            let mut vulkan = from_env();
            vulkan.backends = wgpu::Backends::VULKAN;
            match Self::open_adapter(vulkan).await {
                Ok(a) => a,
                Err(_) => Self::open_adapter(from_env()).await?,
            }
        };
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("tireeye"),
                required_features: wgpu::Features::empty(),
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::Device {
                adapter: info.name.clone(),
                reason: e.to_string(),
            })?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&errors);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        Ok(Self {
            adapter,
            device,
            queue,
            errors,
        })
    }

    /// The adapter named by `WGPU_ADAPTER_NAME`, or wgpu's choice by
    /// `WGPU_POWER_PREF`, among `desc.backends`.
    async fn open_adapter(desc: wgpu::InstanceDescriptor) -> Result<wgpu::Adapter, RenderError> {
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        match std::env::var("WGPU_ADAPTER_NAME") {
            Ok(wanted) if !wanted.is_empty() => {
                let adapters = instance.enumerate_adapters(backends).await;
                let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                let wanted_lc = wanted.to_lowercase();
                adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&wanted_lc))
                    .ok_or_else(|| {
                        RenderError::NoAdapter(format!(
                            "no adapter name contains WGPU_ADAPTER_NAME={wanted:?}; available: {names:?}"
                        ))
                    })
            }
            _ => instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
                    force_fallback_adapter: false,
                    compatible_surface: None,
                    ..Default::default()
                })
                .await
                .map_err(|e| RenderError::NoAdapter(e.to_string())),
        }
    }

    /// Name, backend and driver of the adapter.
    pub fn adapter_summary(&self) -> AdapterSummary {
        let info = self.adapter.get_info();
        AdapterSummary {
            name: info.name,
            backend: info.backend.to_string(),
            driver: info.driver,
            driver_info: info.driver_info,
            device_type: format!("{:?}", info.device_type),
        }
    }

    fn take_error(&self) -> Result<(), RenderError> {
        let mut v = self
            .errors
            .lock()
            .map_err(|_| RenderError::Gpu("error log poisoned".into()))?;
        if v.is_empty() {
            Ok(())
        } else {
            Err(RenderError::Gpu(v.drain(..).collect::<Vec<_>>().join("; ")))
        }
    }
}

/// Interleaved vertex: position (mm), unit normal, material id.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    material: u32,
}

const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32];

fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<Vertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &VERTEX_ATTRIBUTES,
    }
}

/// Per-frame uniforms of `scene.wgsl` (`Frame`).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    view_proj: [[f32; 4]; 4],
    light_view_proj: [[f32; 4]; 4],
    tire_model: [[f32; 4]; 4],
    sun: [f32; 4],
    params: [f32; 4],
    road: [f32; 4],
    camera: [f32; 4],
    albedo: [[f32; 4]; MATERIAL_COUNT],
}

/// `post.wgsl`'s `MapParams`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MapUniform {
    size: [u32; 2],
    iterations: u32,
    _pad: u32,
    k: [f32; 4],
    dist: [f32; 4],
    dist_k3: [f32; 4],
    internal_k: [f32; 4],
}

/// `post.wgsl`'s `Post`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PostUniform {
    size: [u32; 2],
    supersample: u32,
    _pad0: u32,
    internal_size: [f32; 2],
    near_mm: f32,
    _pad1: f32,
    internal_k: [f32; 4],
}

/// The undistorted, supersampled, padded image the main pass renders: its
/// pinhole intrinsics in OpenCV pixel units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalLayout {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Focal lengths and principal point.
    pub fx: f64,
    /// See `fx`.
    pub fy: f64,
    /// See `fx`.
    pub cx: f64,
    /// See `fx`.
    pub cy: f64,
}

impl InternalLayout {
    /// The layout for an output camera: focal length times `s`, principal
    /// point chosen so that, without distortion, the `s × s` sub-pixel
    /// centres of an output pixel fall on internal texel centres, plus
    /// integer margins covering the undistorted output border (and the
    /// sub-pixel and bilinear reach).
    pub fn for_camera(k: &Intrinsics, s: u32) -> Result<Self, RenderError> {
        let sf = f64::from(s);
        let (w, h) = (f64::from(k.width), f64::from(k.height));
        // Internal pixel coordinate of an output pixel without margins.
        let to_internal = |px: DVec2| {
            let n = k.undistort(k.from_pixel(px));
            DVec2::new(
                sf * k.fx * n.x + sf * k.cx + 0.5 * (sf - 1.0),
                sf * k.fy * n.y + sf * k.cy + 0.5 * (sf - 1.0),
            )
        };
        let (mut lo, mut hi) = (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN));
        let mut visit = |px: DVec2| {
            let q = to_internal(px);
            lo = lo.min(q);
            hi = hi.max(q);
        };
        for x in 0..k.width {
            visit(DVec2::new(f64::from(x), 0.0));
            visit(DVec2::new(f64::from(x), h - 1.0));
        }
        for y in 0..k.height {
            visit(DVec2::new(0.0, f64::from(y)));
            visit(DVec2::new(w - 1.0, f64::from(y)));
        }
        // Sub-pixel grid reach (s/2) plus one texel for the bilinear footprint.
        let reach = 0.5 * sf + 1.0;
        let (iw, ih) = (sf * w, sf * h);
        let margin = |v: f64| -> f64 {
            if v.is_finite() {
                v.max(0.0).ceil()
            } else {
                f64::INFINITY
            }
        };
        let left = margin(reach - lo.x);
        let right = margin(hi.x + reach - (iw - 1.0));
        let top = margin(reach - lo.y);
        let bottom = margin(hi.y + reach - (ih - 1.0));
        let max_margin = MAX_MARGIN_FRACTION * iw.max(ih);
        let worst = left.max(right).max(top).max(bottom);
        if worst > max_margin {
            return Err(RenderError::DistortionTooStrong(if worst.is_finite() {
                worst as u32
            } else {
                u32::MAX
            }));
        }
        Ok(Self {
            width: (iw + left + right) as u32,
            height: (ih + top + bottom) as u32,
            fx: sf * k.fx,
            fy: sf * k.fy,
            cx: sf * k.cx + 0.5 * (sf - 1.0) + left,
            cy: sf * k.cy + 0.5 * (sf - 1.0) + top,
        })
    }

    /// World → clip transform for a world-to-camera pose (r, t): OpenCV
    /// pixel u maps to framebuffer x = u + 0.5, y down; reversed infinite depth.
    pub fn clip_from_world(&self, camera: &Camera) -> DMat4 {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let proj = DMat4::from_cols_array_2d(&[
            [2.0 * self.fx / w, 0.0, 2.0 * (self.cx + 0.5) / w - 1.0, 0.0],
            [
                0.0,
                -2.0 * self.fy / h,
                1.0 - 2.0 * (self.cy + 0.5) / h,
                0.0,
            ],
            [0.0, 0.0, 0.0, NEAR_MM],
            [0.0, 0.0, 1.0, 0.0],
        ])
        .transpose();
        let r = camera.r;
        let view = DMat4::from_cols(
            r.x_axis.extend(0.0),
            r.y_axis.extend(0.0),
            r.z_axis.extend(0.0),
            camera.t.extend(1.0),
        );
        proj * view
    }
}

fn mat_f32(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

/// Orthographic sun transform fitted to what the camera can see (the
/// frustum pyramid from the camera centre to the road) and, in depth, to
/// every caster's bounds.
fn light_view_proj(
    sun_dir: DVec3,
    camera: &Camera,
    layout: &InternalLayout,
    caster_bounds: &[(DVec3, DVec3)],
) -> (DMat4, f64) {
    let l = sun_dir.normalize_or_zero();
    let up = if l.z.abs() < 0.99 { DVec3::Z } else { DVec3::X };
    let e1 = up.cross(l).normalize_or_zero();
    let e2 = l.cross(e1);
    let centre = camera.centre_world();
    let mut receivers = vec![centre];
    let (w, h) = (f64::from(layout.width), f64::from(layout.height));
    for (px, py) in [
        (-0.5, -0.5),
        (w - 0.5, -0.5),
        (-0.5, h - 0.5),
        (w - 0.5, h - 0.5),
    ] {
        let n = DVec2::new((px - layout.cx) / layout.fx, (py - layout.cy) / layout.fy);
        let d = camera.ray_world_normalised(n);
        let t = if d.z < 0.0 {
            (-centre.z / d.z).min(SHADOW_FIT_MAX_RAY_MM)
        } else {
            SHADOW_FIT_MAX_RAY_MM
        };
        receivers.push(centre + d * t.max(0.0));
    }
    let (mut a0, mut a1, mut b0, mut b1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let (mut c0, mut c1) = (f64::MAX, f64::MIN);
    for p in &receivers {
        let (a, b, c) = (e1.dot(*p), e2.dot(*p), l.dot(*p));
        a0 = a0.min(a);
        a1 = a1.max(a);
        b0 = b0.min(b);
        b1 = b1.max(b);
        c0 = c0.min(c);
        c1 = c1.max(c);
    }
    for (lo, hi) in caster_bounds {
        for i in 0..8 {
            let p = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let c = l.dot(p);
            c0 = c0.min(c);
            c1 = c1.max(c);
        }
    }
    // Square texels: one extent for both axes.
    let half = 0.5 * (a1 - a0).max(b1 - b0) * (1.0 + SHADOW_FIT_MARGIN) + 1.0;
    let (am, bm) = (0.5 * (a0 + a1), 0.5 * (b0 + b1));
    c0 -= SHADOW_DEPTH_MARGIN_MM;
    c1 += SHADOW_DEPTH_MARGIN_MM;
    let dc = c1 - c0;
    let m = DMat4::from_cols_array_2d(&[
        [e1.x / half, e1.y / half, e1.z / half, -am / half],
        [e2.x / half, e2.y / half, e2.z / half, -bm / half],
        [-l.x / dc, -l.y / dc, -l.z / dc, c1 / dc],
        [0.0, 0.0, 0.0, 1.0],
    ])
    .transpose();
    (m, 2.0 * half)
}

fn mesh_bounds(positions: impl Iterator<Item = DVec3>) -> Option<(DVec3, DVec3)> {
    let mut b: Option<(DVec3, DVec3)> = None;
    for p in positions {
        b = Some(match b {
            None => (p, p),
            Some((lo, hi)) => (lo.min(p), hi.max(p)),
        });
    }
    b
}

fn validate_mesh(name: &str, mesh: &Mesh) -> Result<(), RenderError> {
    let n = mesh.positions.len();
    if mesh.normals.len() != n || mesh.materials.len() != n {
        return Err(RenderError::InvalidScene(format!(
            "{name}: {n} positions but {} normals and {} materials",
            mesh.normals.len(),
            mesh.materials.len()
        )));
    }
    if !mesh.indices.len().is_multiple_of(3) {
        return Err(RenderError::InvalidScene(format!(
            "{name}: index count {} is not a multiple of 3",
            mesh.indices.len()
        )));
    }
    if let Some(&bad) = mesh.indices.iter().find(|&&i| i as usize >= n) {
        return Err(RenderError::InvalidScene(format!(
            "{name}: index {bad} beyond {n} vertices"
        )));
    }
    if mesh.positions.iter().flatten().any(|v| !v.is_finite()) {
        return Err(RenderError::InvalidScene(format!(
            "{name}: a vertex position is not finite"
        )));
    }
    Ok(())
}

fn append_vertices(out: &mut Vec<Vertex>, indices: &mut Vec<u32>, mesh: &Mesh) {
    let base = out.len() as u32;
    out.extend(
        mesh.positions
            .iter()
            .zip(&mesh.normals)
            .zip(&mesh.materials)
            .map(|((p, n), m)| Vertex {
                position: *p,
                normal: *n,
                material: u32::from(*m),
            }),
    );
    indices.extend(mesh.indices.iter().map(|i| base + i));
}

/// Box-filtered mip chain of an RGBA8 texture (linear values), level 0 first.
fn mip_chain(tex: &RoadTexture) -> Vec<(u32, u32, Vec<u8>)> {
    let mut levels = vec![(tex.width, tex.height, tex.rgba.clone())];
    while let Some((w, h, data)) = levels.last() {
        if *w == 1 && *h == 1 {
            break;
        }
        let (nw, nh) = ((*w / 2).max(1), (*h / 2).max(1));
        let mut next = vec![0u8; (nw * nh * 4) as usize];
        for y in 0..nh {
            for x in 0..nw {
                for c in 0..4 {
                    let mut sum = 0u32;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let sx = (2 * x + dx).min(*w - 1);
                        let sy = (2 * y + dy).min(*h - 1);
                        sum += u32::from(data[((sy * *w + sx) * 4 + c) as usize]);
                    }
                    next[((y * nw + x) * 4 + c) as usize] = ((sum + 2) / 4) as u8;
                }
            }
        }
        levels.push((nw, nh, next));
    }
    levels
}

/// GPU data of one sequence.
struct SequenceGpu {
    tire_vertices: wgpu::Buffer,
    tire_indices: wgpu::Buffer,
    /// Contiguous index ranges per angular sector with their tire-frame bounds.
    tire_sectors: Vec<Sector>,
    static_vertices: Option<(wgpu::Buffer, wgpu::Buffer, u32)>,
    scene_bind_group: wgpu::BindGroup,
    road_size: (u32, u32),
    road_texel_mm: f64,
    albedo: [[f32; 4]; MATERIAL_COUNT],
    /// Tire-frame radius bound (bodies of revolution about y: the world
    /// bounds do not depend on the wheel angle).
    tire_extent: (f64, f64, f64),
    static_bounds: Option<(DVec3, DVec3)>,
}

/// A run of the tire's index buffer and the tire-frame bounds of its triangles.
#[derive(Debug, Clone, Copy)]
struct Sector {
    first: u32,
    count: u32,
    lo: DVec3,
    hi: DVec3,
}

/// Reorders the tire's triangles by the angle of their centroid about the
/// y axis into [`TIRE_SECTORS`] runs, with each run's bounding box.
fn sector_indices(mesh: &Mesh) -> (Vec<u32>, Vec<Sector>) {
    let p = |i: u32| {
        let q = mesh.positions[i as usize];
        DVec3::new(f64::from(q[0]), f64::from(q[1]), f64::from(q[2]))
    };
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); TIRE_SECTORS];
    for tri in mesh.indices.chunks_exact(3) {
        let c = p(tri[0]) + p(tri[1]) + p(tri[2]);
        let turn = (c.z.atan2(c.x) + std::f64::consts::PI) / std::f64::consts::TAU;
        let bin = ((turn * TIRE_SECTORS as f64) as usize).min(TIRE_SECTORS - 1);
        bins[bin].extend_from_slice(tri);
    }
    let mut indices = Vec::with_capacity(mesh.indices.len());
    let mut sectors = Vec::new();
    for bin in bins {
        if let Some((lo, hi)) = mesh_bounds(bin.iter().map(|&i| p(i))) {
            sectors.push(Sector {
                first: indices.len() as u32,
                count: bin.len() as u32,
                lo,
                hi,
            });
            indices.extend_from_slice(&bin);
        }
    }
    (indices, sectors)
}

/// True when the box `lo..hi` (mapped by `m` to homogeneous clip space)
/// lies entirely outside one of the planes |x| ≤ w, |y| ≤ w, and, for
/// `check_near`, w ≥ NEAR_MM.
fn box_outside(m: &DMat4, lo: DVec3, hi: DVec3, check_near: bool) -> bool {
    let corners: Vec<glam::DVec4> = (0..8)
        .map(|i| {
            let p = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            *m * p.extend(1.0)
        })
        .collect();
    let all = |f: &dyn Fn(&glam::DVec4) -> bool| corners.iter().all(f);
    all(&|c| c.x > c.w)
        || all(&|c| c.x < -c.w)
        || all(&|c| c.y > c.w)
        || all(&|c| c.y < -c.w)
        || (check_near && all(&|c| c.w < NEAR_MM))
}

/// Index ranges of the sectors not culled, consecutive ones merged.
fn visible_ranges(sectors: &[Sector], m: &DMat4, check_near: bool) -> Vec<std::ops::Range<u32>> {
    let mut out: Vec<std::ops::Range<u32>> = Vec::new();
    for s in sectors {
        if box_outside(m, s.lo, s.hi, check_near) {
            continue;
        }
        match out.last_mut() {
            Some(r) if r.end == s.first => r.end = s.first + s.count,
            _ => out.push(s.first..s.first + s.count),
        }
    }
    out
}

/// Render targets that depend on the camera intrinsics.
struct Targets {
    intrinsics: Intrinsics,
    layout: InternalLayout,
    msaa_colour: wgpu::TextureView,
    resolved: wgpu::TextureView,
    msaa_mask: Option<wgpu::TextureView>,
    msaa_depth: wgpu::TextureView,
    post_bind_group: wgpu::BindGroup,
    map_bind_group: wgpu::BindGroup,
    map_pending: bool,
    /// The main pass resolves straight into the output colour target and the
    /// post pass is skipped (see [`Renderer::direct_output`]).
    direct: bool,
}

/// A readback buffer and the frame whose results it will hold.
struct Slot {
    buffer: wgpu::Buffer,
    submission: Option<wgpu::SubmissionIndex>,
    mapped: Arc<Mutex<Option<Result<(), String>>>>,
}

/// Byte layout of a slot's readback buffer.
#[derive(Debug, Clone, Copy)]
struct ReadbackLayout {
    colour_row: u32,
    mask_offset: u64,
    mask_row: u32,
    depth_offset: u64,
    depth_row: u32,
    total: u64,
}

fn padded_row(bytes: u32) -> u32 {
    let a = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    bytes.div_ceil(a) * a
}

impl ReadbackLayout {
    fn new(o: &RenderOptions) -> Self {
        let align = |v: u64| v.div_ceil(256) * 256;
        let h = u64::from(o.height);
        let colour_row = padded_row(o.width * 4);
        let mask_row = padded_row(o.width);
        let depth_row = padded_row(o.width * 4);
        let mask_offset = align(u64::from(colour_row) * h);
        let mask_size = if o.write_mask {
            u64::from(mask_row) * h
        } else {
            0
        };
        let depth_offset = align(mask_offset + mask_size);
        let depth_size = if o.write_depth {
            u64::from(depth_row) * h
        } else {
            0
        };
        Self {
            colour_row,
            mask_offset,
            mask_row,
            depth_offset,
            depth_row,
            total: depth_offset + depth_size,
        }
    }
}

/// Pipelines and layouts, fixed per renderer.
struct Pipelines {
    shadow_tire: wgpu::RenderPipeline,
    shadow_world: wgpu::RenderPipeline,
    main_tire: wgpu::RenderPipeline,
    main_world: wgpu::RenderPipeline,
    main_road: wgpu::RenderPipeline,
    post: wgpu::RenderPipeline,
    build_map: wgpu::ComputePipeline,
    scene_layout: wgpu::BindGroupLayout,
    post_layout: wgpu::BindGroupLayout,
    map_layout: wgpu::BindGroupLayout,
}

/// The headless renderer. See the module doc.
pub struct Renderer {
    ctx: GpuContext,
    opts: RenderOptions,
    pipelines: Pipelines,
    frame_uniform: wgpu::Buffer,
    shadow_bind_group: wgpu::BindGroup,
    shadow_view: wgpu::TextureView,
    shadow_sampler: wgpu::Sampler,
    road_sampler: wgpu::Sampler,
    linear_sampler: wgpu::Sampler,
    road_quad: (wgpu::Buffer, wgpu::Buffer),
    map_uniform: wgpu::Buffer,
    map_buffer: wgpu::Buffer,
    post_uniform: wgpu::Buffer,
    out_colour: wgpu::Texture,
    out_mask: Option<wgpu::Texture>,
    out_depth: Option<wgpu::Texture>,
    dummy_mask: Option<wgpu::TextureView>,
    readback: ReadbackLayout,
    slots: Vec<Slot>,
    in_flight: VecDeque<usize>,
    ready: VecDeque<RenderedFrame>,
    sequence: Option<SequenceGpu>,
    targets: Option<Targets>,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("ctx", &self.ctx)
            .field("opts", &self.opts)
            .finish()
    }
}

fn texture(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    samples: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

fn bgl_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BindingType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty,
        count: None,
    }
}

fn uniform_ty() -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Uniform,
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}

impl Pipelines {
    fn new(device: &wgpu::Device, opts: &RenderOptions) -> Self {
        use wgpu::ShaderStages as S;
        let scene_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()),
        });
        let post_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("post.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("post.wgsl").into()),
        });
        let vf = S::VERTEX | S::FRAGMENT;
        let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow"),
            entries: &[bgl_entry(0, vf, uniform_ty())],
        });
        let scene_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene"),
            entries: &[
                bgl_entry(0, vf, uniform_ty()),
                bgl_entry(
                    1,
                    S::FRAGMENT,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                bgl_entry(
                    2,
                    S::FRAGMENT,
                    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                ),
                bgl_entry(
                    3,
                    S::FRAGMENT,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                bgl_entry(
                    4,
                    S::FRAGMENT,
                    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                ),
            ],
        });
        let post_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("post"),
            entries: &[
                bgl_entry(0, S::FRAGMENT, uniform_ty()),
                bgl_entry(
                    1,
                    S::FRAGMENT,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                bgl_entry(
                    2,
                    S::FRAGMENT,
                    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                ),
                bgl_entry(
                    3,
                    S::FRAGMENT,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                bgl_entry(
                    4,
                    S::FRAGMENT,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Uint,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: true,
                    },
                ),
                bgl_entry(
                    5,
                    S::FRAGMENT,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: true,
                    },
                ),
            ],
        });
        let map_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("map"),
            entries: &[
                bgl_entry(0, S::COMPUTE, uniform_ty()),
                bgl_entry(
                    1,
                    S::COMPUTE,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: false },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
            ],
        });
        let layout = |bgl: &wgpu::BindGroupLayout, label: &str| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(bgl)],
                immediate_size: 0,
            })
        };
        let shadow_pl = layout(&shadow_layout, "shadow");
        let scene_pl = layout(&scene_layout, "scene");
        let post_pl = layout(&post_layout, "post");
        let map_pl = layout(&map_layout, "map");

        let shadow = |entry: &str, cull: Option<wgpu::Face>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(entry),
                layout: Some(&shadow_pl),
                vertex: wgpu::VertexState {
                    module: &scene_module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout())],
                },
                primitive: wgpu::PrimitiveState {
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: cull,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: SHADOW_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: wgpu::DepthBiasState {
                        constant: SHADOW_DEPTH_BIAS,
                        slope_scale: SHADOW_SLOPE_BIAS,
                        clamp: 0.0,
                    },
                }),
                multisample: Default::default(),
                fragment: None,
                multiview_mask: None,
                cache: None,
            })
        };
        // No face culling: the tire mesh is an open sheet from rim to rim
        // (no wheel), so sun rays entering the bore would leak through
        // culled inner faces; the arch liner is an open shell too.
        let shadow_tire = shadow("vs_shadow_tire", None);
        let shadow_world = shadow("vs_shadow_world", None);

        let colour_target = Some(wgpu::ColorTargetState {
            format: COLOUR_FORMAT,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        });
        let mask_target = Some(wgpu::ColorTargetState {
            format: MASK_FORMAT,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        });
        let main_targets: Vec<Option<wgpu::ColorTargetState>> = if opts.write_mask {
            vec![colour_target.clone(), mask_target.clone()]
        } else {
            vec![colour_target.clone()]
        };
        let main = |vs: &str, fs: &str, cull: Option<wgpu::Face>| {
            let fs_entry = if opts.write_mask {
                format!("{fs}_mask")
            } else {
                fs.to_owned()
            };
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(vs),
                layout: Some(&scene_pl),
                vertex: wgpu::VertexState {
                    module: &scene_module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout())],
                },
                primitive: wgpu::PrimitiveState {
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: cull,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: MSAA_SAMPLES,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &scene_module,
                    entry_point: Some(&fs_entry),
                    compilation_options: Default::default(),
                    targets: &main_targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let main_tire = main("vs_tire", "fs_mesh", Some(wgpu::Face::Back));
        let main_world = main("vs_world", "fs_mesh", Some(wgpu::Face::Back));
        let main_road = main("vs_world", "fs_road", None);

        let mut post_targets = vec![colour_target];
        if opts.write_mask {
            post_targets.push(mask_target);
        }
        if opts.write_depth {
            post_targets.push(Some(wgpu::ColorTargetState {
                format: DISTANCE_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            }));
        }
        let post_entry = match (opts.write_mask, opts.write_depth) {
            (false, false) => "fs_post",
            (true, false) => "fs_post_mask",
            (false, true) => "fs_post_depth",
            (true, true) => "fs_post_all",
        };
        let post = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(post_entry),
            layout: Some(&post_pl),
            vertex: wgpu::VertexState {
                module: &post_module,
                entry_point: Some("vs_fullscreen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &post_module,
                entry_point: Some(post_entry),
                compilation_options: Default::default(),
                targets: &post_targets,
            }),
            multiview_mask: None,
            cache: None,
        });
        let build_map = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("build_map"),
            layout: Some(&map_pl),
            module: &post_module,
            entry_point: Some("build_map"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self {
            shadow_tire,
            shadow_world,
            main_tire,
            main_world,
            main_road,
            post,
            build_map,
            scene_layout,
            post_layout,
            map_layout,
        }
    }
}

impl Renderer {
    /// Opens the adapter chosen by wgpu's environment variables and builds
    /// the pipelines.
    pub fn new(opts: &RenderOptions) -> Result<Self, RenderError> {
        Self::with_context(GpuContext::new()?, opts)
    }

    /// A renderer on an already opened device.
    pub fn with_context(ctx: GpuContext, opts: &RenderOptions) -> Result<Self, RenderError> {
        let opts = *opts;
        let info = ctx.adapter.get_info();
        if info.backend == wgpu::Backend::Gl {
            return Err(RenderError::NoAdapter(format!(
                "adapter {:?} is on the GL backend, which this renderer does not support (its R32Float distance target is not renderable there and frames come out black); use Vulkan, e.g. lavapipe, and unset WGPU_BACKEND=gl",
                info.name
            )));
        }
        let limits = ctx.device.limits();
        let max_dim = limits.max_texture_dimension_2d;
        if opts.width < 1 || opts.height < 1 || opts.width > max_dim || opts.height > max_dim {
            return Err(RenderError::InvalidOptions(format!(
                "resolution {}×{} outside 1..={max_dim}",
                opts.width, opts.height
            )));
        }
        if opts.supersample < 1
            || u64::from(opts.supersample) * u64::from(opts.width.max(opts.height))
                > u64::from(max_dim)
        {
            return Err(RenderError::InvalidOptions(format!(
                "supersample {} at {}×{} exceeds the adapter's {max_dim} px texture limit (or is 0)",
                opts.supersample, opts.width, opts.height
            )));
        }
        if opts.shadow_map_size < 16 || opts.shadow_map_size > max_dim {
            return Err(RenderError::InvalidOptions(format!(
                "shadow_map_size {} outside 16..={max_dim}",
                opts.shadow_map_size
            )));
        }
        let device = &ctx.device;
        let pipelines = Pipelines::new(device, &opts);
        let frame_uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let shadow_bgl = pipelines.shadow_tire.get_bind_group_layout(0);
        let shadow_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow"),
            layout: &shadow_bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_uniform.as_entire_binding(),
            }],
        });
        let shadow_tex = texture(
            device,
            "shadow map",
            (opts.shadow_map_size, opts.shadow_map_size),
            1,
            SHADOW_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let shadow_view = shadow_tex.create_view(&Default::default());
        let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let road_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("road"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let linear_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("resolved"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let e = ROAD_HALF_EXTENT_MM;
        let road_vertices: Vec<Vertex> = [[-e, -e], [e, -e], [e, e], [-e, e]]
            .iter()
            .map(|[x, y]| Vertex {
                position: [*x, *y, 0.0],
                normal: [0.0, 0.0, 1.0],
                material: MaterialId::Road as u32,
            })
            .collect();
        let road_quad = (
            buffer_init(
                device,
                "road vertices",
                bytemuck::cast_slice(&road_vertices),
                wgpu::BufferUsages::VERTEX,
            ),
            buffer_init(
                device,
                "road indices",
                bytemuck::cast_slice(&[0u32, 1, 2, 0, 2, 3]),
                wgpu::BufferUsages::INDEX,
            ),
        );
        let map_uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("map params"),
            size: std::mem::size_of::<MapUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let map_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("distortion map"),
            size: u64::from(opts.width) * u64::from(opts.height) * 8,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let post_uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("post params"),
            size: std::mem::size_of::<PostUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let out_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let size = (opts.width, opts.height);
        let out_colour = texture(device, "out colour", size, 1, COLOUR_FORMAT, out_usage);
        let out_mask = opts
            .write_mask
            .then(|| texture(device, "out mask", size, 1, MASK_FORMAT, out_usage));
        let out_depth = opts
            .write_depth
            .then(|| texture(device, "out distance", size, 1, DISTANCE_FORMAT, out_usage));
        let dummy_mask = (!opts.write_mask).then(|| {
            texture(
                device,
                "dummy mask",
                (1, 1),
                MSAA_SAMPLES,
                MASK_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            )
            .create_view(&Default::default())
        });
        let readback = ReadbackLayout::new(&opts);
        let slots = (0..READBACK_SLOTS)
            .map(|i| Slot {
                buffer: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(&format!("readback {i}")),
                    size: readback.total,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
                submission: None,
                mapped: Arc::new(Mutex::new(None)),
            })
            .collect();
        ctx.take_error()?;
        Ok(Self {
            ctx,
            opts,
            pipelines,
            frame_uniform,
            shadow_bind_group,
            shadow_view,
            shadow_sampler,
            road_sampler,
            linear_sampler,
            road_quad,
            map_uniform,
            map_buffer,
            post_uniform,
            out_colour,
            out_mask,
            out_depth,
            dummy_mask,
            readback,
            slots,
            in_flight: VecDeque::new(),
            ready: VecDeque::new(),
            sequence: None,
            targets: None,
        })
    }

    /// Name, backend and driver of the adapter, for the manifest.
    pub fn adapter_summary(&self) -> AdapterSummary {
        self.ctx.adapter_summary()
    }

    /// The options this renderer was built with.
    pub fn options(&self) -> &RenderOptions {
        &self.opts
    }

    /// Frames submitted and not yet collected.
    pub fn in_flight(&self) -> usize {
        self.in_flight.len() + self.ready.len()
    }

    /// Uploads a sequence's static data (tire mesh, static meshes, road
    /// texture with its mip chain), replacing the previous sequence's.
    pub fn load_sequence(&mut self, scene: &SequenceScene) -> Result<(), RenderError> {
        validate_mesh("tire mesh", &scene.tire)?;
        for (i, m) in scene.static_meshes.iter().enumerate() {
            validate_mesh(&format!("static mesh {i}"), m)?;
        }
        let road = &scene.road;
        if road.width == 0
            || road.height == 0
            || road.rgba.len() != road.width as usize * road.height as usize * 4
            || !(road.texel_mm.is_finite() && road.texel_mm > 0.0)
        {
            return Err(RenderError::InvalidScene(format!(
                "road texture {}×{} with {} bytes and texel {} mm",
                road.width,
                road.height,
                road.rgba.len(),
                road.texel_mm
            )));
        }
        let max_dim = self.ctx.device.limits().max_texture_dimension_2d;
        if road.width > max_dim || road.height > max_dim {
            return Err(RenderError::InvalidScene(format!(
                "road texture larger than {max_dim} texels"
            )));
        }
        let device = &self.ctx.device;
        // Vertices as they are; indices regrouped by sector below.
        let (mut tv, mut _unsorted) = (Vec::new(), Vec::new());
        append_vertices(&mut tv, &mut _unsorted, &scene.tire);
        let (ti, tire_sectors) = sector_indices(&scene.tire);
        let tire_vertices = buffer_init(
            device,
            "tire vertices",
            bytemuck::cast_slice(&tv),
            wgpu::BufferUsages::VERTEX,
        );
        let tire_indices = buffer_init(
            device,
            "tire indices",
            bytemuck::cast_slice(&ti),
            wgpu::BufferUsages::INDEX,
        );
        let (mut sv, mut si) = (Vec::new(), Vec::new());
        for m in &scene.static_meshes {
            append_vertices(&mut sv, &mut si, m);
        }
        let static_vertices = (!si.is_empty()).then(|| {
            (
                buffer_init(
                    device,
                    "static vertices",
                    bytemuck::cast_slice(&sv),
                    wgpu::BufferUsages::VERTEX,
                ),
                buffer_init(
                    device,
                    "static indices",
                    bytemuck::cast_slice(&si),
                    wgpu::BufferUsages::INDEX,
                ),
                si.len() as u32,
            )
        });
        let to_d = |p: &[f32; 3]| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        let static_bounds = mesh_bounds(
            scene
                .static_meshes
                .iter()
                .flat_map(|m| m.positions.iter().map(to_d)),
        );
        let (mut r_xz, mut y0, mut y1) = (0.0f64, 0.0f64, 0.0f64);
        for p in &scene.tire.positions {
            let q = to_d(p);
            r_xz = r_xz.max((q.x * q.x + q.z * q.z).sqrt());
            y0 = y0.min(q.y);
            y1 = y1.max(q.y);
        }

        let levels = mip_chain(road);
        let road_tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("road"),
            size: wgpu::Extent3d {
                width: road.width,
                height: road.height,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (level, (w, h, data)) in levels.iter().enumerate() {
            self.ctx.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &road_tex,
                    mip_level: level as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                data,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(w * 4),
                    rows_per_image: Some(*h),
                },
                wgpu::Extent3d {
                    width: *w,
                    height: *h,
                    depth_or_array_layers: 1,
                },
            );
        }
        let road_view = road_tex.create_view(&Default::default());
        let scene_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &self.pipelines.scene_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.frame_uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&self.shadow_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&self.shadow_sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&road_view),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(&self.road_sampler),
                },
            ],
        });
        let albedo = scene.albedo.map(|[r, g, b]| [r, g, b, 1.0]);
        self.sequence = Some(SequenceGpu {
            tire_vertices,
            tire_indices,
            tire_sectors,
            static_vertices,
            scene_bind_group,
            road_size: (road.width, road.height),
            road_texel_mm: road.texel_mm,
            albedo,
            tire_extent: (r_xz, y0, y1),
            static_bounds,
        });
        self.ctx.take_error()
    }

    fn ensure_targets(&mut self, k: &Intrinsics) -> Result<(), RenderError> {
        if self.targets.as_ref().is_some_and(|t| t.intrinsics == *k) {
            return Ok(());
        }
        let direct = self.direct_output(k);
        let layout = if direct {
            InternalLayout {
                width: k.width,
                height: k.height,
                fx: k.fx,
                fy: k.fy,
                cx: k.cx,
                cy: k.cy,
            }
        } else {
            InternalLayout::for_camera(k, self.opts.supersample)?
        };
        let max_dim = self.ctx.device.limits().max_texture_dimension_2d;
        if layout.width > max_dim || layout.height > max_dim {
            return Err(RenderError::DistortionTooStrong(
                layout.width.max(layout.height) - max_dim,
            ));
        }
        let device = &self.ctx.device;
        let size = (layout.width, layout.height);
        let att = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let msaa_colour = texture(
            device,
            "msaa colour",
            size,
            MSAA_SAMPLES,
            COLOUR_FORMAT,
            att,
        )
        .create_view(&Default::default());
        let resolved = texture(
            device,
            "resolved",
            size,
            1,
            COLOUR_FORMAT,
            att | wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .create_view(&Default::default());
        let msaa_mask = self.opts.write_mask.then(|| {
            texture(
                device,
                "msaa mask",
                size,
                MSAA_SAMPLES,
                MASK_FORMAT,
                att | wgpu::TextureUsages::TEXTURE_BINDING,
            )
            .create_view(&Default::default())
        });
        let msaa_depth = texture(
            device,
            "msaa depth",
            size,
            MSAA_SAMPLES,
            DEPTH_FORMAT,
            att | wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .create_view(&Default::default());
        let mask_view = match (&msaa_mask, &self.dummy_mask) {
            (Some(v), _) | (None, Some(v)) => v,
            (None, None) => return Err(RenderError::Gpu("mask view missing".into())),
        };
        let post_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("post"),
            layout: &self.pipelines.post_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.post_uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&resolved),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&self.linear_sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: self.map_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::TextureView(mask_view),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: wgpu::BindingResource::TextureView(&msaa_depth),
                },
            ],
        });
        let map_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("map"),
            layout: &self.pipelines.map_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.map_uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.map_buffer.as_entire_binding(),
                },
            ],
        });
        let internal_k = [
            layout.fx as f32,
            layout.fy as f32,
            layout.cx as f32,
            layout.cy as f32,
        ];
        let map = MapUniform {
            size: [k.width, k.height],
            iterations: UNDISTORT_ITERATIONS,
            _pad: 0,
            k: [k.fx as f32, k.fy as f32, k.cx as f32, k.cy as f32],
            dist: [
                k.dist[0] as f32,
                k.dist[1] as f32,
                k.dist[2] as f32,
                k.dist[3] as f32,
            ],
            dist_k3: [k.dist[4] as f32, 0.0, 0.0, 0.0],
            internal_k,
        };
        self.ctx
            .queue
            .write_buffer(&self.map_uniform, 0, bytemuck::bytes_of(&map));
        let post = PostUniform {
            size: [k.width, k.height],
            supersample: self.opts.supersample,
            _pad0: 0,
            internal_size: [layout.width as f32, layout.height as f32],
            near_mm: NEAR_MM as f32,
            _pad1: 0.0,
            internal_k,
        };
        self.ctx
            .queue
            .write_buffer(&self.post_uniform, 0, bytemuck::bytes_of(&post));
        self.targets = Some(Targets {
            intrinsics: *k,
            layout,
            msaa_colour,
            resolved,
            msaa_mask,
            msaa_depth,
            post_bind_group,
            map_bind_group,
            map_pending: !direct,
            direct,
        });
        Ok(())
    }

    /// Whether frames of intrinsics `k` skip the post pass: with no lens
    /// distortion, no supersampling and neither mask nor distance requested,
    /// the post pass would copy the resolved image texel for texel (its
    /// lookups land on texel centres), so the main pass renders at the
    /// output size without margins and resolves into the output target.
    fn direct_output(&self, k: &Intrinsics) -> bool {
        self.opts.supersample == 1
            && !self.opts.write_mask
            && !self.opts.write_depth
            && k.dist.iter().all(|&d| d == 0.0)
    }

    /// The undistorted internal image layout used for the current camera.
    pub fn internal_layout(&self) -> Option<InternalLayout> {
        self.targets.as_ref().map(|t| t.layout)
    }

    /// Queues one frame. When [`READBACK_SLOTS`] frames are already in
    /// flight, the oldest is read back first (kept for [`Renderer::collect`]).
    pub fn submit(&mut self, frame: &FrameScene) -> Result<(), RenderError> {
        let k = frame.camera.intrinsics;
        if k.width != self.opts.width || k.height != self.opts.height {
            return Err(RenderError::ResolutionMismatch {
                camera_w: k.width,
                camera_h: k.height,
                render_w: self.opts.width,
                render_h: self.opts.height,
            });
        }
        if self.sequence.is_none() {
            return Err(RenderError::NoSequence);
        }
        if self.in_flight.len() >= self.slots.len() {
            let f = self.read_oldest()?;
            self.ready.push_back(f);
        }
        self.ensure_targets(&k)?;
        let slot_index = (0..self.slots.len())
            .find(|i| !self.in_flight.contains(i))
            .ok_or_else(|| RenderError::Gpu("no free readback slot".into()))?;
        let (Some(seq), Some(targets)) = (self.sequence.as_ref(), self.targets.as_mut()) else {
            return Err(RenderError::NoSequence);
        };

        // 1. Uniforms.
        let layout = targets.layout;
        let clip = layout.clip_from_world(&frame.camera);
        let tire_model = DMat4::from_translation(frame.wheel_centre)
            * DMat4::from_rotation_z(frame.steer_rad)
            * DMat4::from_rotation_y(frame.wheel_angle);
        let light = &frame.light;
        let sun_on =
            light.sun_intensity > 0.0 && light.sun_dir.z > 0.0 && light.sun_dir.length() > 0.0;
        let (r_xz, y0, y1) = seq.tire_extent;
        let c = frame.wheel_centre;
        let mut casters = vec![if frame.steer_rad == 0.0 {
            (
                c + DVec3::new(-r_xz, y0, -r_xz),
                c + DVec3::new(r_xz, y1, r_xz),
            )
        } else {
            // The steered tire's box: the axis-aligned bounds of the
            // tire-frame box's corners turned about z.
            let turn = glam::DMat3::from_rotation_z(frame.steer_rad);
            let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            for &x in &[-r_xz, r_xz] {
                for &y in &[y0, y1] {
                    for &z in &[-r_xz, r_xz] {
                        let q = c + turn * DVec3::new(x, y, z);
                        lo = lo.min(q);
                        hi = hi.max(q);
                    }
                }
            }
            (lo, hi)
        }];
        casters.extend(seq.static_bounds);
        let (light_m, extent_mm) = if sun_on {
            light_view_proj(light.sun_dir, &frame.camera, &layout, &casters)
        } else {
            (DMat4::IDENTITY, 1.0)
        };
        let shadow_texel_mm = extent_mm / f64::from(self.opts.shadow_map_size);
        let sun = light.sun_dir.normalize_or_zero();
        let (rw, rh) = seq.road_size;
        let period_x = f64::from(rh) * seq.road_texel_mm;
        let period_y = f64::from(rw) * seq.road_texel_mm;
        let uniform = FrameUniform {
            view_proj: mat_f32(clip),
            light_view_proj: mat_f32(light_m),
            tire_model: mat_f32(tire_model),
            sun: [
                sun.x as f32,
                sun.y as f32,
                sun.z as f32,
                if sun_on {
                    light.sun_intensity as f32
                } else {
                    0.0
                },
            ],
            params: [
                light.ambient as f32,
                light.exposure as f32,
                (SHADOW_NORMAL_OFFSET_TEXELS * shadow_texel_mm) as f32,
                1.0 / self.opts.shadow_map_size as f32,
            ],
            road: [
                frame.road_offset.x.rem_euclid(period_x) as f32,
                frame.road_offset.y.rem_euclid(period_y) as f32,
                (1.0 / period_x) as f32,
                (1.0 / period_y) as f32,
            ],
            camera: {
                let c = frame.camera.centre_world();
                [c.x as f32, c.y as f32, c.z as f32, light.illuminator as f32]
            },
            albedo: seq.albedo,
        };
        let q = &self.ctx.queue;
        q.write_buffer(&self.frame_uniform, 0, bytemuck::bytes_of(&uniform));

        // 2. Commands.
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        if targets.map_pending {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("distortion map"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipelines.build_map);
            pass.set_bind_group(0, &targets.map_bind_group, &[]);
            pass.dispatch_workgroups(self.opts.width.div_ceil(8), self.opts.height.div_ceil(8), 1);
            drop(pass);
            targets.map_pending = false;
        }
        // Without sun the shading never samples the shadow map: no pass.
        if sun_on {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.shadow_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.shadow_bind_group, &[]);
            pass.set_pipeline(&self.pipelines.shadow_tire);
            pass.set_vertex_buffer(0, seq.tire_vertices.slice(..));
            pass.set_index_buffer(seq.tire_indices.slice(..), wgpu::IndexFormat::Uint32);
            for range in visible_ranges(&seq.tire_sectors, &(light_m * tire_model), false) {
                pass.draw_indexed(range, 0, 0..1);
            }
            if let Some((vb, ib, n)) = &seq.static_vertices {
                pass.set_pipeline(&self.pipelines.shadow_world);
                pass.set_vertex_buffer(0, vb.slice(..));
                pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..*n, 0, 0..1);
            }
        }
        let out_colour = self.out_colour.create_view(&Default::default());
        {
            let resolve_target = if targets.direct {
                &out_colour
            } else {
                &targets.resolved
            };
            let mut colour_attachments = vec![Some(wgpu::RenderPassColorAttachment {
                view: &targets.msaa_colour,
                depth_slice: None,
                resolve_target: Some(resolve_target),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Discard,
                },
            })];
            if let Some(mask) = &targets.msaa_mask {
                colour_attachments.push(Some(wgpu::RenderPassColorAttachment {
                    view: mask,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                }));
            }
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("main"),
                color_attachments: &colour_attachments,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.msaa_depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: if self.opts.write_depth {
                            wgpu::StoreOp::Store
                        } else {
                            wgpu::StoreOp::Discard
                        },
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &seq.scene_bind_group, &[]);
            // Nearest first, so early depth rejects the road under the tire.
            pass.set_pipeline(&self.pipelines.main_tire);
            pass.set_vertex_buffer(0, seq.tire_vertices.slice(..));
            pass.set_index_buffer(seq.tire_indices.slice(..), wgpu::IndexFormat::Uint32);
            for range in visible_ranges(&seq.tire_sectors, &(clip * tire_model), true) {
                pass.draw_indexed(range, 0, 0..1);
            }
            if let Some((vb, ib, n)) = &seq.static_vertices {
                pass.set_pipeline(&self.pipelines.main_world);
                pass.set_vertex_buffer(0, vb.slice(..));
                pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..*n, 0, 0..1);
            }
            pass.set_pipeline(&self.pipelines.main_road);
            pass.set_vertex_buffer(0, self.road_quad.0.slice(..));
            pass.set_index_buffer(self.road_quad.1.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..6, 0, 0..1);
        }
        if !targets.direct {
            let out_mask = self
                .out_mask
                .as_ref()
                .map(|t| t.create_view(&Default::default()));
            let out_depth = self
                .out_depth
                .as_ref()
                .map(|t| t.create_view(&Default::default()));
            fn att(view: &wgpu::TextureView) -> Option<wgpu::RenderPassColorAttachment<'_>> {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })
            }
            let mut colour_attachments = vec![att(&out_colour)];
            if let Some(v) = &out_mask {
                colour_attachments.push(att(v));
            }
            if let Some(v) = &out_depth {
                colour_attachments.push(att(v));
            }
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("post"),
                color_attachments: &colour_attachments,
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipelines.post);
            pass.set_bind_group(0, &targets.post_bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        let slot = &mut self.slots[slot_index];
        let rb = self.readback;
        let extent = wgpu::Extent3d {
            width: self.opts.width,
            height: self.opts.height,
            depth_or_array_layers: 1,
        };
        let copy = |enc: &mut wgpu::CommandEncoder, tex: &wgpu::Texture, offset: u64, row: u32| {
            enc.copy_texture_to_buffer(
                tex.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &slot.buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset,
                        bytes_per_row: Some(row),
                        rows_per_image: None,
                    },
                },
                extent,
            );
        };
        copy(&mut enc, &self.out_colour, 0, rb.colour_row);
        if let Some(t) = &self.out_mask {
            copy(&mut enc, t, rb.mask_offset, rb.mask_row);
        }
        if let Some(t) = &self.out_depth {
            copy(&mut enc, t, rb.depth_offset, rb.depth_row);
        }
        let index = q.submit(Some(enc.finish()));
        let flag = Arc::clone(&slot.mapped);
        if let Ok(mut f) = flag.lock() {
            *f = None;
        }
        slot.buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            if let Ok(mut f) = flag.lock() {
                *f = Some(r.map_err(|e| e.to_string()));
            }
        });
        slot.submission = Some(index);
        self.in_flight.push_back(slot_index);
        self.ctx.take_error()
    }

    /// Returns the oldest submitted frame, waiting for the GPU if needed.
    pub fn collect(&mut self) -> Result<RenderedFrame, RenderError> {
        if let Some(f) = self.ready.pop_front() {
            return Ok(f);
        }
        self.read_oldest()
    }

    fn read_oldest(&mut self) -> Result<RenderedFrame, RenderError> {
        let slot_index = self
            .in_flight
            .pop_front()
            .ok_or(RenderError::NothingInFlight)?;
        let slot = &mut self.slots[slot_index];
        let submission = slot.submission.take();
        let take_state = |slot: &Slot| -> Result<Option<Result<(), String>>, RenderError> {
            Ok(slot
                .mapped
                .lock()
                .map_err(|_| RenderError::Gpu("map flag poisoned".into()))?
                .take())
        };
        let wait = |submission_index| {
            self.ctx
                .device
                .poll(wgpu::PollType::Wait {
                    submission_index,
                    timeout: None,
                })
                .map_err(|e| RenderError::Gpu(e.to_string()))
        };
        wait(submission)?;
        let mut state = take_state(slot)?;
        if state.is_none() {
            // The map callback can still be pending once the submission is
            // done (seen on lavapipe under load): wait for all work, which
            // runs the pending callbacks, and look again.
            wait(None)?;
            state = take_state(slot)?;
        }
        match state {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(RenderError::Gpu(format!("readback mapping failed: {e}"))),
            None => {
                return Err(RenderError::Gpu(
                    "readback buffer not mapped after the GPU finished".into(),
                ));
            }
        }
        let (w, h) = (self.opts.width as usize, self.opts.height as usize);
        let rb = self.readback;
        let frame = {
            let view = slot
                .buffer
                .get_mapped_range(..)
                .map_err(|e| RenderError::Gpu(e.to_string()))?;
            let data: &[u8] = &view;
            let mut rgb = Vec::with_capacity(w * h * 3);
            for row in data[..rb.colour_row as usize * h].chunks_exact(rb.colour_row as usize) {
                for px in row[..w * 4].chunks_exact(4) {
                    rgb.extend_from_slice(&px[..3]);
                }
            }
            let mask = self.opts.write_mask.then(|| {
                let start = rb.mask_offset as usize;
                let mut m = Vec::with_capacity(w * h);
                for row in
                    data[start..start + rb.mask_row as usize * h].chunks_exact(rb.mask_row as usize)
                {
                    m.extend_from_slice(&row[..w]);
                }
                m
            });
            let depth = self.opts.write_depth.then(|| {
                let start = rb.depth_offset as usize;
                let mut d = Vec::with_capacity(w * h);
                for row in data[start..start + rb.depth_row as usize * h]
                    .chunks_exact(rb.depth_row as usize)
                {
                    d.extend(
                        row[..w * 4]
                            .chunks_exact(4)
                            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    );
                }
                d
            });
            RenderedFrame {
                width: self.opts.width,
                height: self.opts.height,
                rgb,
                mask,
                depth,
            }
        };
        slot.buffer.unmap();
        self.ctx.take_error()?;
        Ok(frame)
    }

    /// Renders one frame synchronously (submit + collect); for tests and
    /// single images. Panics never; fails if frames are already in flight.
    pub fn render(&mut self, frame: &FrameScene) -> Result<RenderedFrame, RenderError> {
        if self.in_flight() > 0 {
            return Err(RenderError::InvalidOptions(
                "render() called with frames in flight; collect them first".into(),
            ));
        }
        self.submit(frame)?;
        self.collect()
    }
}

fn buffer_init(
    device: &wgpu::Device,
    label: &str,
    contents: &[u8],
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    // wgpu refuses empty buffers; a 4-byte placeholder keeps the draw valid.
    let contents: &[u8] = if contents.is_empty() {
        &[0; 4]
    } else {
        contents
    };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests
mod tests {
    use super::*;
    use crate::camera::Tilt;
    use glam::DVec4;

    fn cam(dist: [f64; 5], s: u32) -> (Camera, InternalLayout) {
        let k = Intrinsics::from_hfov(320, 180, 65.0, dist).unwrap();
        let c = Camera::look_down(
            k,
            DVec3::new(316.0, 0.0, 450.0),
            Tilt {
                pitch: 0.02,
                yaw: -0.01,
                roll: 0.03,
            },
        );
        (c, InternalLayout::for_camera(&k, s).unwrap())
    }

    /// The clip transform reproduces `Camera::project` (undistorted) in the
    /// internal image, with OpenCV pixel centres at framebuffer centres.
    #[test]
    fn clip_transform_matches_the_pinhole_projection() {
        for s in [1, 3] {
            let (c, l) = cam([0.0; 5], s);
            let m = l.clip_from_world(&c);
            for p in [
                DVec3::new(300.0, 20.0, 0.0),
                DVec3::new(250.0, -90.0, 150.0),
                DVec3::new(400.0, 60.0, 30.0),
            ] {
                let clip = m * p.extend(1.0);
                let ndc = clip.truncate() / clip.w;
                let fb = DVec2::new(
                    (ndc.x + 1.0) * 0.5 * f64::from(l.width),
                    (1.0 - ndc.y) * 0.5 * f64::from(l.height),
                );
                let px = c.project(p).unwrap();
                // Output pixel px ↔ internal s·(px − c) + c' (undistorted).
                let k = c.intrinsics;
                let expect = DVec2::new(
                    f64::from(s) * (px.x - k.cx) + l.cx + 0.5,
                    f64::from(s) * (px.y - k.cy) + l.cy + 0.5,
                );
                assert!((fb - expect).length() < 1e-9, "s={s} {p}: {fb} vs {expect}");
                let z = c.to_camera(p).z;
                assert!((ndc.z - NEAR_MM / z).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn internal_layout_covers_the_undistorted_border() {
        let (c, l) = cam([-0.12, 0.03, 0.0, 0.0, 0.0], 2);
        let k = c.intrinsics;
        for px in [
            DVec2::new(0.0, 0.0),
            DVec2::new(319.0, 179.0),
            DVec2::new(0.0, 90.0),
        ] {
            let n = k.undistort(k.from_pixel(px));
            let q = DVec2::new(l.fx * n.x + l.cx, l.fy * n.y + l.cy);
            assert!(q.x >= 1.0 && q.y >= 1.0, "{q}");
            assert!(
                q.x <= f64::from(l.width) - 2.0 && q.y <= f64::from(l.height) - 2.0,
                "{q}"
            );
        }
        // Barrel distortion needs margins; none gives exactly s·size + reach.
        assert!(l.width > 640);
        let (_, plain) = cam([0.0; 5], 1);
        assert_eq!((plain.width, plain.height), (320 + 4, 180 + 4));
    }

    #[test]
    fn light_transform_keeps_the_view_inside_the_map() {
        let (c, l) = cam([0.0; 5], 1);
        let sun = DVec3::new(0.3, -0.5, 0.6).normalize();
        let casters = [(
            DVec3::new(-316.0, -100.0, 0.0),
            DVec3::new(316.0, 100.0, 632.0),
        )];
        let (m, extent) = light_view_proj(sun, &c, &l, &casters);
        assert!(extent > 100.0);
        // The road and points below the camera land inside [-1, 1]² × [0, 1].
        for p in [
            DVec3::new(316.0, 0.0, 0.0),
            DVec3::new(330.0, 40.0, 200.0),
            DVec3::new(400.0, -100.0, 0.0),
            c.centre_world(),
        ] {
            let q = m * DVec4::from((p, 1.0));
            assert!(
                q.x.abs() <= 1.0 && q.y.abs() <= 1.0 && (0.0..=1.0).contains(&q.z),
                "{p} -> {q}"
            );
        }
        // Nearer the sun → smaller depth.
        let a = m * DVec4::from((DVec3::ZERO, 1.0));
        let b = m * DVec4::from((sun * 100.0, 1.0));
        assert!(b.z < a.z);
    }

    #[test]
    fn sectors_cover_every_triangle_and_cull_the_back() {
        // A ring of radius 300 about y, one triangle per degree.
        let mut mesh = Mesh::default();
        for i in 0..360 {
            let a = (i as f32).to_radians();
            let b = ((i + 1) as f32).to_radians();
            let base = mesh.positions.len() as u32;
            mesh.positions.extend([
                [300.0 * a.cos(), -10.0, 300.0 * a.sin()],
                [300.0 * b.cos(), -10.0, 300.0 * b.sin()],
                [300.0 * a.cos(), 10.0, 300.0 * a.sin()],
            ]);
            mesh.indices.extend([base, base + 1, base + 2]);
        }
        mesh.normals = vec![[1.0, 0.0, 0.0]; mesh.positions.len()];
        mesh.materials = vec![1; mesh.positions.len()];
        let (idx, sectors) = sector_indices(&mesh);
        let mut sorted = idx.clone();
        sorted.sort_unstable();
        let mut orig = mesh.indices.clone();
        orig.sort_unstable();
        assert_eq!(sorted, orig);
        assert_eq!(
            sectors.iter().map(|s| s.count).sum::<u32>() as usize,
            idx.len()
        );
        // The camera looking down at the ring's front (+x) sees part of it only.
        let (c, l) = cam([0.0; 5], 1);
        let m = l.clip_from_world(&c) * DMat4::from_translation(DVec3::new(0.0, 0.0, 316.0));
        let drawn: u32 = visible_ranges(&sectors, &m, true)
            .iter()
            .map(|r| r.end - r.start)
            .sum();
        assert!(
            drawn > 0 && (drawn as usize) < idx.len() / 2,
            "{drawn} of {}",
            idx.len()
        );
    }

    #[test]
    fn mip_chain_halves_to_one_texel() {
        let tex = RoadTexture {
            width: 8,
            height: 4,
            texel_mm: 1.0,
            rgba: vec![100; 8 * 4 * 4],
        };
        let levels = mip_chain(&tex);
        let sizes: Vec<(u32, u32)> = levels.iter().map(|(w, h, _)| (*w, *h)).collect();
        assert_eq!(sizes, vec![(8, 4), (4, 2), (2, 1), (1, 1)]);
        assert!(levels.iter().all(|(_, _, d)| d.iter().all(|&v| v == 100)));
    }
}
