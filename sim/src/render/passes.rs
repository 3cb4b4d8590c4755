//! The passes of one frame, in submission order, each recorded by its own
//! function into the frame's command encoder:
//!
//! 1. [`Passes::distortion_map`] (compute, once per intrinsics): the
//!    undistorted internal position of every output pixel centre, iterating
//!    like [`crate::camera::Intrinsics::undistort`];
//! 2. [`Passes::shadow`] (skipped without sun): the sun's depth map of the
//!    tire's sectors that face the map and of the static meshes;
//! 3. [`Passes::scene`]: the tire's visible sectors, the static meshes and
//!    the road into the 4× multisampled targets, nearest first so early
//!    depth rejects the road under the tire, with the colour's hardware
//!    resolve (in linear light) at the end of the pass;
//!    For a jittered motion-blur sub-frame, [`Passes::scene_single_sample`]
//!    draws the same at one sample per pixel, shifted by the sub-frame's
//!    jitter, straight into the resolved (or output) colour;
//! 4. [`Passes::post`] (skipped for direct output): each output pixel
//!    integrates the resolved image over its footprint and takes mask and
//!    distance from the multisample nearest to its centre.
//!
//! The readback copies follow ([`super::readback`]). [`FramePlan`] holds
//! what the passes need from the CPU: the main and sun transforms and the
//! `Frame` uniform.

use glam::{DMat4, DVec3};

use super::culling::visible_ranges;
use super::gpu::{FrameUniform, mat_f32};
use super::pipelines::{Pipelines, SingleSamplePipelines};
use super::projection::{light_view_proj, tire_bounds};
use super::resources::Resources;
use super::sequence::SequenceGpu;
use super::targets::{OutputTargets, Targets};
use super::types::RenderOptions;
use crate::scene::FrameScene;

/// Receiver normal offset against shadow acne, in shadow texels.
const SHADOW_NORMAL_OFFSET_TEXELS: f64 = 1.5;

/// The CPU side of one frame: transforms and the uniform block.
pub(super) struct FramePlan {
    /// World → clip of the main pass.
    clip: DMat4,
    /// Tire frame → world.
    tire_model: DMat4,
    /// World → shadow-map clip (identity without sun).
    light: DMat4,
    /// The sun shines (irradiance > 0, above the horizon): the shadow pass runs.
    pub(super) sun_on: bool,
    pub(super) uniform: FrameUniform,
}

impl FramePlan {
    /// The plan of `frame`, its geometry shifted by `jitter_px` internal
    /// pixels (right, down; zero for an ordinary frame).
    pub(super) fn new(
        frame: &FrameScene,
        seq: &SequenceGpu,
        targets: &Targets,
        opts: &RenderOptions,
        jitter_px: [f64; 2],
    ) -> Self {
        let layout = targets.layout;
        let shift = DMat4::from_translation(DVec3::new(
            2.0 * jitter_px[0] / f64::from(layout.width),
            -2.0 * jitter_px[1] / f64::from(layout.height),
            0.0,
        ));
        let clip = shift * layout.clip_from_world(&frame.camera);
        let tire_model = DMat4::from_translation(frame.wheel_centre)
            * DMat4::from_rotation_z(frame.steer_rad)
            * DMat4::from_rotation_y(frame.wheel_angle);
        let light = &frame.light;
        let sun_on =
            light.sun_intensity > 0.0 && light.sun_dir.z > 0.0 && light.sun_dir.length() > 0.0;
        let mut casters = vec![tire_bounds(
            frame.wheel_centre,
            frame.steer_rad,
            seq.tire_extent,
        )];
        casters.extend(seq.static_bounds);
        let (light_m, extent_mm) = if sun_on {
            light_view_proj(light.sun_dir, &frame.camera, &layout, &casters)
        } else {
            (DMat4::IDENTITY, 1.0)
        };
        let shadow_texel_mm = extent_mm / f64::from(opts.shadow_map_size);
        let sun = light.sun_dir.normalize_or_zero();
        let (rw, rh) = seq.road_size;
        let period_x = f64::from(rh) * seq.road_texel_mm;
        let period_y = f64::from(rw) * seq.road_texel_mm;
        let centre: DVec3 = frame.camera.centre_world();
        let uniform = FrameUniform {
            view_proj: mat_f32(clip),
            light_view_proj: mat_f32(light_m),
            tire_model: mat_f32(tire_model),
            sun_dir: [sun.x as f32, sun.y as f32, sun.z as f32],
            sun_irradiance: if sun_on {
                light.sun_intensity as f32
            } else {
                0.0
            },
            ambient: light.ambient as f32,
            exposure: light.exposure as f32,
            shadow_normal_offset_mm: (SHADOW_NORMAL_OFFSET_TEXELS * shadow_texel_mm) as f32,
            shadow_texel_uv: 1.0 / opts.shadow_map_size as f32,
            road_offset_mm: [
                frame.road_offset.x.rem_euclid(period_x) as f32,
                frame.road_offset.y.rem_euclid(period_y) as f32,
            ],
            road_inv_period_x: (1.0 / period_x) as f32,
            road_inv_period_y: (1.0 / period_y) as f32,
            camera_centre: [centre.x as f32, centre.y as f32, centre.z as f32],
            illuminator_irradiance: light.illuminator as f32,
            albedo: seq.albedo,
        };
        Self {
            clip,
            tire_model,
            light: light_m,
            sun_on,
            uniform,
        }
    }
}

/// What every pass draws with: the renderer's pipelines, fixed resources
/// and output targets.
pub(super) struct Passes<'a> {
    pub(super) pipelines: &'a Pipelines,
    pub(super) resources: &'a Resources,
    pub(super) outputs: &'a OutputTargets,
    pub(super) opts: &'a RenderOptions,
}

impl Passes<'_> {
    /// Computes the distortion map of `targets`' intrinsics.
    pub(super) fn distortion_map(&self, enc: &mut wgpu::CommandEncoder, targets: &Targets) {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("distortion map"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipelines.build_map);
        pass.set_bind_group(0, &targets.map_bind_group, &[]);
        pass.dispatch_workgroups(self.opts.width.div_ceil(8), self.opts.height.div_ceil(8), 1);
    }

    /// Renders the sun's shadow map.
    pub(super) fn shadow(
        &self,
        enc: &mut wgpu::CommandEncoder,
        seq: &SequenceGpu,
        plan: &FramePlan,
    ) {
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadow"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.resources.shadow_view,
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
        pass.set_bind_group(0, &self.resources.shadow_bind_group, &[]);
        draw_meshes(
            &mut pass,
            seq,
            (&self.pipelines.shadow_tire, &self.pipelines.shadow_world),
            &(plan.light * plan.tire_model),
            false,
        );
    }

    /// Renders the main pass and resolves its colour into `targets.resolved`
    /// or, for direct output, into `out_colour`.
    pub(super) fn scene(
        &self,
        enc: &mut wgpu::CommandEncoder,
        seq: &SequenceGpu,
        targets: &Targets,
        plan: &FramePlan,
        out_colour: &wgpu::TextureView,
    ) {
        let resolve_target = if targets.direct {
            out_colour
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
        let p = self.pipelines;
        draw_scene(
            &mut pass,
            (seq, plan, self.resources),
            (&p.main_tire, &p.main_world, &p.main_road),
        );
    }

    /// Renders the main pass at one sample per pixel, colour only, into
    /// `targets.resolved` or, for direct output, into `out_colour`, with
    /// the single-sample depth buffer `depth`.
    pub(super) fn scene_single_sample(
        &self,
        enc: &mut wgpu::CommandEncoder,
        (seq, targets, plan): (&SequenceGpu, &Targets, &FramePlan),
        single: &SingleSamplePipelines,
        depth: &wgpu::TextureView,
        out_colour: &wgpu::TextureView,
    ) {
        let colour = if targets.direct {
            out_colour
        } else {
            &targets.resolved
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("main, single sample"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: colour,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        draw_scene(
            &mut pass,
            (seq, plan, self.resources),
            (&single.main_tire, &single.main_world, &single.main_road),
        );
    }

    /// Renders the output colour (`out_colour`), mask and distance from the
    /// resolved image and the multisampled mask and depth; with
    /// `colour_only` (a pipeline drawing only colour), the colour alone.
    pub(super) fn post(
        &self,
        enc: &mut wgpu::CommandEncoder,
        targets: &Targets,
        out_colour: &wgpu::TextureView,
        colour_only: Option<&wgpu::RenderPipeline>,
    ) {
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let (out_mask, out_depth) = match colour_only {
            Some(_) => (None, None),
            None => (
                self.outputs.mask.as_ref().map(view),
                self.outputs.depth.as_ref().map(view),
            ),
        };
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
        let mut colour_attachments = vec![att(out_colour)];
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
        pass.set_pipeline(colour_only.unwrap_or(&self.pipelines.post));
        pass.set_bind_group(0, &targets.post_bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// Draws the tire's sectors that `clip_from_tire` does not cull (with the
/// near plane for `check_near`) with the first pipeline, then the static
/// meshes with the second.
fn draw_meshes(
    pass: &mut wgpu::RenderPass<'_>,
    seq: &SequenceGpu,
    (tire, world): (&wgpu::RenderPipeline, &wgpu::RenderPipeline),
    clip_from_tire: &DMat4,
    check_near: bool,
) {
    pass.set_pipeline(tire);
    pass.set_vertex_buffer(0, seq.tire_vertices.slice(..));
    pass.set_index_buffer(seq.tire_indices.slice(..), wgpu::IndexFormat::Uint32);
    for range in visible_ranges(&seq.tire_sectors, clip_from_tire, check_near) {
        pass.draw_indexed(range, 0, 0..1);
    }
    if let Some((vb, ib, n)) = &seq.static_vertices {
        pass.set_pipeline(world);
        pass.set_vertex_buffer(0, vb.slice(..));
        pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..*n, 0, 0..1);
    }
}

/// Draws the main pass's scene with the (tire, static meshes, road)
/// pipelines: nearest first, so early depth rejects the road under the tire.
fn draw_scene(
    pass: &mut wgpu::RenderPass<'_>,
    (seq, plan, resources): (&SequenceGpu, &FramePlan, &Resources),
    (tire, world, road): (
        &wgpu::RenderPipeline,
        &wgpu::RenderPipeline,
        &wgpu::RenderPipeline,
    ),
) {
    pass.set_bind_group(0, &seq.scene_bind_group, &[]);
    draw_meshes(
        pass,
        seq,
        (tire, world),
        &(plan.clip * plan.tire_model),
        true,
    );
    let (road_vertices, road_indices) = &resources.road_quad;
    pass.set_pipeline(road);
    pass.set_vertex_buffer(0, road_vertices.slice(..));
    pass.set_index_buffer(road_indices.slice(..), wgpu::IndexFormat::Uint32);
    pass.draw_indexed(0..6, 0, 0..1);
}
