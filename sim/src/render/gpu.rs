//! GPU-side types and helpers: the texture formats of every target, the
//! interleaved vertex and its layout, the uniform blocks of `scene.wgsl`
//! (`Frame`) and `post.wgsl` (`MapParams`, `Post`) as `bytemuck::Pod`
//! structs laid out like their WGSL counterparts (uniform address space:
//! `vec3` aligned to 16 bytes, `vec2` to 8, `mat4x4` 64 bytes), and the
//! buffer/texture creation helpers the other modules share.
//!
//! The `const` assertions below pin each struct's size and field offsets to
//! the WGSL layout, so renaming or reordering a field on one side only fails
//! the build.

use std::mem::{offset_of, size_of};

use glam::DMat4;

use crate::scene::MATERIAL_COUNT;

/// Colour of the main (multisampled, resolved) and output targets; the
/// hardware resolve and the post pass's bilinear taps work in linear light.
pub(super) const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// Per-sample material id of the main pass and the output mask.
pub(super) const MASK_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Uint;
/// Output camera distance in mm.
pub(super) const DISTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// Reversed infinite depth of the main pass.
pub(super) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The sun's shadow map.
pub(super) const SHADOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Interleaved vertex: position (mm), unit normal, material id
/// (`scene.wgsl`'s `VertexIn`, locations 0, 1, 2).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct Vertex {
    pub(super) position: [f32; 3],
    pub(super) normal: [f32; 3],
    pub(super) material: u32,
}

const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32];

/// The vertex buffer layout of every scene and shadow pipeline.
pub(super) fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: size_of::<Vertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &VERTEX_ATTRIBUTES,
    }
}

/// Per-frame uniforms of `scene.wgsl` (`Frame`, group 0 binding 0 of the
/// shadow and main passes).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct FrameUniform {
    /// World → clip of the main pass ([`super::InternalLayout::clip_from_world`]).
    pub(super) view_proj: [[f32; 4]; 4],
    /// World → shadow-map clip (orthographic, fitted per frame).
    pub(super) light_view_proj: [[f32; 4]; 4],
    /// Tire frame → world: wheel angle about y, steer about z, wheel centre.
    pub(super) tire_model: [[f32; 4]; 4],
    /// Unit vector towards the sun, world.
    pub(super) sun_dir: [f32; 3],
    /// Sun irradiance; 0 = no sun (the shadow map is then not sampled).
    pub(super) sun_irradiance: f32,
    /// Ambient irradiance.
    pub(super) ambient: f32,
    /// Exposure multiplying the linear value before the tone curve.
    pub(super) exposure: f32,
    /// Receiver offset along the normal against shadow acne, mm.
    pub(super) shadow_normal_offset_mm: f32,
    /// One shadow-map texel in texture coordinates.
    pub(super) shadow_texel_uv: f32,
    /// Road texture offset, world x and y, mm (reduced modulo the period).
    pub(super) road_offset_mm: [f32; 2],
    /// 1 / (texel_mm · height): world x → texture v.
    pub(super) road_inv_period_x: f32,
    /// 1 / (texel_mm · width): world y → texture u.
    pub(super) road_inv_period_y: f32,
    /// Camera centre, world mm (wet road specular, illuminator position).
    pub(super) camera_centre: [f32; 3],
    /// Illuminator irradiance at `ILLUMINATOR_REF_MM`; 0 = none.
    pub(super) illuminator_irradiance: f32,
    /// Linear albedo per material id (rgb, a = 1).
    pub(super) albedo: [[f32; 4]; MATERIAL_COUNT],
}

const _: () = {
    assert!(offset_of!(FrameUniform, view_proj) == 0);
    assert!(offset_of!(FrameUniform, light_view_proj) == 64);
    assert!(offset_of!(FrameUniform, tire_model) == 128);
    assert!(offset_of!(FrameUniform, sun_dir) == 192);
    assert!(offset_of!(FrameUniform, sun_irradiance) == 204);
    assert!(offset_of!(FrameUniform, ambient) == 208);
    assert!(offset_of!(FrameUniform, exposure) == 212);
    assert!(offset_of!(FrameUniform, shadow_normal_offset_mm) == 216);
    assert!(offset_of!(FrameUniform, shadow_texel_uv) == 220);
    assert!(offset_of!(FrameUniform, road_offset_mm) == 224);
    assert!(offset_of!(FrameUniform, road_inv_period_x) == 232);
    assert!(offset_of!(FrameUniform, road_inv_period_y) == 236);
    assert!(offset_of!(FrameUniform, camera_centre) == 240);
    assert!(offset_of!(FrameUniform, illuminator_irradiance) == 252);
    assert!(offset_of!(FrameUniform, albedo) == 256);
    assert!(size_of::<FrameUniform>() == 256 + 16 * MATERIAL_COUNT);
    // `scene.wgsl` declares `albedo: array<vec4<f32>, 9>`.
    assert!(MATERIAL_COUNT == 9);
};

/// `post.wgsl`'s `MapParams` (the distortion-map compute pass).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct MapUniform {
    /// Output width, height.
    pub(super) size: [u32; 2],
    /// Fixed-point iterations of the distortion inverse.
    pub(super) iterations: u32,
    pub(super) _pad: u32,
    /// Output fx, fy, cx, cy.
    pub(super) k: [f32; 4],
    /// k1, k2, p1, p2.
    pub(super) dist: [f32; 4],
    /// x: k3 (yzw unused).
    pub(super) dist_k3: [f32; 4],
    /// Internal (undistorted, supersampled, padded) fx, fy, cx, cy.
    pub(super) internal_k: [f32; 4],
}

const _: () = {
    assert!(offset_of!(MapUniform, iterations) == 8);
    assert!(offset_of!(MapUniform, k) == 16);
    assert!(offset_of!(MapUniform, dist) == 32);
    assert!(offset_of!(MapUniform, dist_k3) == 48);
    assert!(offset_of!(MapUniform, internal_k) == 64);
    assert!(size_of::<MapUniform>() == 80);
};

/// `post.wgsl`'s `Post` (the post pass).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct PostUniform {
    /// Output width, height.
    pub(super) size: [u32; 2],
    /// Sub-pixel grid per axis.
    pub(super) supersample: u32,
    pub(super) _pad0: u32,
    /// Internal image width, height in texels.
    pub(super) internal_size: [f32; 2],
    /// Near plane of the reversed depth, mm.
    pub(super) near_mm: f32,
    pub(super) _pad1: f32,
    /// Internal fx, fy, cx, cy.
    pub(super) internal_k: [f32; 4],
}

const _: () = {
    assert!(offset_of!(PostUniform, supersample) == 8);
    assert!(offset_of!(PostUniform, internal_size) == 16);
    assert!(offset_of!(PostUniform, near_mm) == 24);
    assert!(offset_of!(PostUniform, internal_k) == 32);
    assert!(size_of::<PostUniform>() == 48);
};

/// A column-major `f32` matrix for a uniform.
pub(super) fn mat_f32(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

/// A buffer initialised with `contents`.
pub(super) fn buffer_init(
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

/// An uninitialised uniform buffer sized for `T`, written with
/// `Queue::write_buffer`.
pub(super) fn uniform_buffer<T>(device: &wgpu::Device, label: &str) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size_of::<T>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// A single-level 2-D texture.
pub(super) fn texture(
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
