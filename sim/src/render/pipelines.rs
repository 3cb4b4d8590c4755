//! Shader modules, bind-group layouts and pipelines, fixed per
//! renderer by its [`RenderOptions`] (the mask and distance outputs select
//! the fragment entry points and colour targets).
//!
//! Pipelines: `shadow_tire`/`shadow_world` (depth only, slope-scaled bias,
//! no face culling), `main_tire`/`main_world` (back faces culled) and
//! `main_road` into the 4× multisampled main targets with reversed depth
//! (compare greater), `post` (full-screen triangle into the output targets)
//! and the `build_map` compute pipeline. Bind group 0 of each (made in
//! `resources`): `shadow`
//! (the frame uniform), `scene` (frame uniform, shadow map and comparison
//! sampler, road texture and sampler), `post` (post uniform, resolved
//! image and sampler, distortion map, multisampled mask and depth) and
//! `map` (map uniform, distortion map).

use super::gpu::{
    COLOUR_FORMAT, DEPTH_FORMAT, DISTANCE_FORMAT, MASK_FORMAT, SHADOW_FORMAT, vertex_layout,
};
use super::types::{MSAA_SAMPLES, RenderOptions};

/// Constant and slope-scaled depth bias of the shadow pass (acne on the
/// tread at grazing sun).
const SHADOW_DEPTH_BIAS: i32 = 2;
const SHADOW_SLOPE_BIAS: f32 = 2.0;

/// Pipelines and layouts, fixed per renderer.
pub(super) struct Pipelines {
    pub(super) shadow_tire: wgpu::RenderPipeline,
    pub(super) shadow_world: wgpu::RenderPipeline,
    pub(super) main_tire: wgpu::RenderPipeline,
    pub(super) main_world: wgpu::RenderPipeline,
    pub(super) main_road: wgpu::RenderPipeline,
    pub(super) post: wgpu::RenderPipeline,
    pub(super) build_map: wgpu::ComputePipeline,
    pub(super) scene_layout: wgpu::BindGroupLayout,
    pub(super) post_layout: wgpu::BindGroupLayout,
    pub(super) map_layout: wgpu::BindGroupLayout,
    /// What [`Pipelines::single_sample`] builds from.
    scene_module: wgpu::ShaderModule,
    scene_pipeline_layout: wgpu::PipelineLayout,
    post_module: wgpu::ShaderModule,
    post_pipeline_layout: wgpu::PipelineLayout,
}

/// The main pass's pipelines at one sample per pixel, colour only: for
/// jittered motion-blur sub-frames ([`super::Renderer::submit_jittered`]).
pub(super) struct SingleSamplePipelines {
    pub(super) main_tire: wgpu::RenderPipeline,
    pub(super) main_world: wgpu::RenderPipeline,
    pub(super) main_road: wgpu::RenderPipeline,
    /// The post pass into the output colour only.
    pub(super) post_colour: wgpu::RenderPipeline,
}

/// The post pass's pipeline: `entry` of post.wgsl into `targets`.
fn post_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    entry: &str,
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(entry),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_fullscreen"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A main-pass pipeline: `vs` and `fs` of scene.wgsl at `samples` per
/// pixel into `targets`, reversed depth (compare greater).
fn main_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    (vs, fs): (&str, &str),
    cull: Option<wgpu::Face>,
    samples: u32,
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    let depth = wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Greater),
        stencil: Default::default(),
        bias: Default::default(),
    };
    mesh_pipeline(
        device,
        (module, layout),
        (vs, cull),
        depth,
        samples,
        Some(wgpu::FragmentState {
            module,
            entry_point: Some(fs),
            compilation_options: Default::default(),
            targets,
        }),
    )
}

/// A pipeline drawing the meshes' vertices (`vertex_layout`) with vertex
/// entry `vs` of `module`: the shadow and main passes'.
fn mesh_pipeline(
    device: &wgpu::Device,
    (module, layout): (&wgpu::ShaderModule, &wgpu::PipelineLayout),
    (vs, cull): (&str, Option<wgpu::Face>),
    depth: wgpu::DepthStencilState,
    samples: u32,
    fragment: Option<wgpu::FragmentState<'_>>,
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(vs),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vs),
            compilation_options: Default::default(),
            buffers: &[Some(vertex_layout())],
        },
        primitive: wgpu::PrimitiveState {
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: cull,
            ..Default::default()
        },
        depth_stencil: Some(depth),
        multisample: wgpu::MultisampleState {
            count: samples,
            mask: !0,
            alpha_to_coverage_enabled: false,
        },
        fragment,
        multiview_mask: None,
        cache: None,
    })
}

fn colour_target() -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format: COLOUR_FORMAT,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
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
    pub(super) fn new(device: &wgpu::Device, opts: &RenderOptions) -> Self {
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
            let depth = wgpu::DepthStencilState {
                format: SHADOW_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: Default::default(),
                bias: wgpu::DepthBiasState {
                    constant: SHADOW_DEPTH_BIAS,
                    slope_scale: SHADOW_SLOPE_BIAS,
                    clamp: 0.0,
                },
            };
            mesh_pipeline(
                device,
                (&scene_module, &shadow_pl),
                (entry, cull),
                depth,
                1,
                None,
            )
        };
        // No face culling: the tire mesh is an open sheet from rim to rim
        // (no wheel), so sun rays entering the bore would leak through
        // culled inner faces; the arch liner is an open shell too.
        let shadow_tire = shadow("vs_shadow_tire", None);
        let shadow_world = shadow("vs_shadow_world", None);

        let colour_target = colour_target();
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
            main_pipeline(
                device,
                &scene_module,
                &scene_pl,
                (vs, &fs_entry),
                cull,
                MSAA_SAMPLES,
                &main_targets,
            )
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
        let post = post_pipeline(device, &post_module, &post_pl, post_entry, &post_targets);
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
            scene_module,
            scene_pipeline_layout: scene_pl,
            post_module,
            post_pipeline_layout: post_pl,
        }
    }

    /// Builds the single-sample, colour-only main-pass pipelines.
    pub(super) fn single_sample(&self, device: &wgpu::Device) -> SingleSamplePipelines {
        let targets = [colour_target()];
        let main = |vs: &str, fs: &str, cull: Option<wgpu::Face>| {
            main_pipeline(
                device,
                &self.scene_module,
                &self.scene_pipeline_layout,
                (vs, fs),
                cull,
                1,
                &targets,
            )
        };
        SingleSamplePipelines {
            main_tire: main("vs_tire", "fs_mesh", Some(wgpu::Face::Back)),
            main_world: main("vs_world", "fs_mesh", Some(wgpu::Face::Back)),
            main_road: main("vs_world", "fs_road", None),
            post_colour: post_pipeline(
                device,
                &self.post_module,
                &self.post_pipeline_layout,
                "fs_post",
                &targets,
            ),
        }
    }
}
