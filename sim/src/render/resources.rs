//! GPU objects fixed for a renderer's lifetime other than pipelines and
//! targets: the uniform buffers of `scene.wgsl` and `post.wgsl`, the shadow
//! map with its comparison sampler, the road and resolve samplers, the road
//! quad, and the distortion map's storage buffer (one `vec2<f32>` per
//! output pixel); and the bind groups that bind them to the pipelines'
//! layouts.

use super::gpu::{
    FrameUniform, MapUniform, PostUniform, SHADOW_FORMAT, Vertex, buffer_init, texture,
    uniform_buffer,
};
use super::pipelines::Pipelines;
use super::types::RenderOptions;
use crate::scene::MaterialId;

/// Half the side of the road quad around the origin, mm: beyond any visible
/// road for cameras up to a few metres high.
const ROAD_HALF_EXTENT_MM: f32 = 20_000.0;

/// See the module doc.
pub(super) struct Resources {
    /// `Frame` of `scene.wgsl`, rewritten every frame.
    pub(super) frame_uniform: wgpu::Buffer,
    pub(super) shadow_bind_group: wgpu::BindGroup,
    pub(super) shadow_view: wgpu::TextureView,
    pub(super) shadow_sampler: wgpu::Sampler,
    pub(super) road_sampler: wgpu::Sampler,
    /// Bilinear sampler of the resolved image in the post pass.
    pub(super) linear_sampler: wgpu::Sampler,
    /// Vertices and indices of the road quad (z = 0, normal +z).
    pub(super) road_quad: (wgpu::Buffer, wgpu::Buffer),
    /// `MapParams` of `post.wgsl`, written per intrinsics.
    pub(super) map_uniform: wgpu::Buffer,
    /// The distortion map: undistorted internal position per output pixel.
    pub(super) map_buffer: wgpu::Buffer,
    /// `Post` of `post.wgsl`, written per intrinsics.
    pub(super) post_uniform: wgpu::Buffer,
}

impl Resources {
    pub(super) fn new(device: &wgpu::Device, opts: &RenderOptions, pipelines: &Pipelines) -> Self {
        let frame_uniform = uniform_buffer::<FrameUniform>(device, "frame");
        let shadow_bind_group = Self::shadow_bind_group(device, pipelines, &frame_uniform);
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
        let map_uniform = uniform_buffer::<MapUniform>(device, "map params");
        let map_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("distortion map"),
            size: u64::from(opts.width) * u64::from(opts.height) * 8,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let post_uniform = uniform_buffer::<PostUniform>(device, "post params");
        Self {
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
        }
    }

    /// The shadow pass's group 0: the frame uniform.
    fn shadow_bind_group(
        device: &wgpu::Device,
        pipelines: &Pipelines,
        frame_uniform: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        let shadow_bgl = pipelines.shadow_tire.get_bind_group_layout(0);
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow"),
            layout: &shadow_bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_uniform.as_entire_binding(),
            }],
        })
    }

    /// The main pass's group 0 for a sequence's road texture.
    pub(super) fn scene_bind_group(
        &self,
        device: &wgpu::Device,
        pipelines: &Pipelines,
        road_view: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &pipelines.scene_layout,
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
                    resource: wgpu::BindingResource::TextureView(road_view),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(&self.road_sampler),
                },
            ],
        })
    }

    /// The post pass's group 0 for one set of main targets.
    pub(super) fn post_bind_group(
        &self,
        device: &wgpu::Device,
        pipelines: &Pipelines,
        resolved: &wgpu::TextureView,
        msaa_mask: &wgpu::TextureView,
        msaa_depth: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("post"),
            layout: &pipelines.post_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.post_uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(resolved),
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
                    resource: wgpu::BindingResource::TextureView(msaa_mask),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: wgpu::BindingResource::TextureView(msaa_depth),
                },
            ],
        })
    }

    /// The distortion-map pass's group 0.
    pub(super) fn map_bind_group(
        &self,
        device: &wgpu::Device,
        pipelines: &Pipelines,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("map"),
            layout: &pipelines.map_layout,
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
        })
    }
}
