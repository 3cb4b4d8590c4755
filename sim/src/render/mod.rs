//! Headless wgpu renderer of the wheel-well view.
//!
//! What is drawn: the road plane z = 0 textured with the sequence's
//! [`RoadTexture`](crate::scene::RoadTexture) (repeat; texture point = world
//! (x, y) − road offset; row index along world x), the tire mesh rotated by
//! the wheel angle about world +y (`DMat4::from_rotation_y`), steered about
//! world +z (`DMat4::from_rotation_z`) and translated to the wheel centre,
//! and the static meshes in the world frame. Lighting is Lambertian:
//! per-pixel linear value = exposure · albedo · (ambient + sun · max(0, n·l)
//! · visibility), plus, on road texels with a specular strength (the
//! texture's alpha is `1 − strength`; wet patches), a water film's sun
//! highlight (Schlick Fresnel, normalised Blinn–Phong, see `scene.wgsl`),
//! with the sun's visibility from an orthographic shadow map fitted to the
//! visible region (3×3 PCF of 2×2 comparisons); then a tone curve (linear
//! up to 0.8, exponential shoulder) and sRGB encoding.
//!
//! Projection matches [`Camera`](crate::camera::Camera) exactly: the clip
//! transform is built from K, R, t, OpenCV pixel centres map to framebuffer
//! pixel centres, and depth is reversed and infinite (see `projection`).
//!
//! # A frame, pass by pass
//!
//! [`Renderer::load_sequence`] uploads a sequence's meshes and road texture
//! once (`sequence`). [`Renderer::submit`] then, per frame (a jittered
//! motion-blur sub-frame, [`Renderer::submit_subframe`], draws its main pass
//! at one sample per pixel, colour only, and its post pass colour only):
//!
//! 1. reads back the oldest frame first if all [`READBACK_SLOTS`] are in
//!    flight (`readback`);
//! 2. (re)builds the intrinsics-dependent targets when the camera's
//!    intrinsics change (`targets`): a 4× multisampled target of
//!    `supersample ×` the output resolution plus a margin, rendered
//!    *undistorted* (the margin covers the undistorted corners of a barrel
//!    lens);
//! 3. computes the transforms and writes the `Frame` uniform
//!    (`passes::FramePlan`, `gpu`);
//! 4. records the passes (`passes`): the distortion map (once per
//!    intrinsics), the shadow pass (skipped without sun; the tire's angular
//!    sectors outside the map are culled, `culling`), the main pass (the
//!    sectors outside the view culled)
//!    with its hardware resolve (in linear light: the target is sRGB), and
//!    the post pass: each output pixel looks up the undistorted position of
//!    its centre in the distortion map, integrates the resolved image over
//!    an `s × s` grid across its footprint (bilinear, linear light) and, on
//!    request, takes the material id and the camera distance from the
//!    multisample nearest to its centre. With `supersample = s` the outline
//!    is integrated with `4 s²` samples per pixel;
//! 5. copies the output targets into a free readback slot, submits, and
//!    maps the slot.
//!
//! [`Renderer::collect`] returns the oldest frame (FIFO) once its readback
//! buffer is mapped, so the caller's CPU work on one frame overlaps the GPU
//! work on the next.
//!
//! Shortcut: with no lens distortion, `s = 1` and neither mask nor distance
//! requested, the post pass would be a texel-for-texel copy, so the main
//! pass renders at the output size (no margins) and resolves straight into
//! the output target (same pixel-centre convention; the colour may differ
//! from the post-pass path by one sRGB level from rounding).
//!
//! # Modules
//!
//! - `context`: instance, adapter and device ([`GpuContext`]);
//! - `gpu`: texture formats, vertex layout, WGSL-laid-out uniform blocks;
//! - `projection`: [`InternalLayout`], the camera's clip transform and the
//!   sun's shadow fit;
//! - `culling`: the tire's angular sectors and their clip-space culling;
//! - `sequence`: a sequence's meshes and road texture on the GPU;
//! - `resources`: uniform buffers, samplers, shadow map, road quad, bind
//!   groups;
//! - `targets`: output targets and the intrinsics-dependent main targets;
//! - `pipelines`: shader modules, bind-group layouts, pipelines;
//! - `passes`: one function per pass;
//! - `readback`: the ring of mappable readback buffers;
//! - `types`: constants, options, frames, errors (re-exported here).
//!
//! Dependencies run one way (no cycles): `types` and `gpu` use no sibling;
//! `context`, `projection`, `culling` and `pipelines` use only those;
//! `resources` adds `pipelines`; `sequence` and `targets` add `resources`;
//! `readback` adds `targets`; `passes` uses all but `context` and
//! `readback`; `mod.rs` holds the public API and ties them together.
//!
//! GL backend: not supported (the distance target, R32Float, is not
//! renderable there and frames came out black); [`Renderer::with_context`]
//! refuses GL adapters with [`RenderError::NoAdapter`]. [`GpuContext::new`]
//! opens Vulkan only, and the other backends only if Vulkan has no adapter,
//! unless `WGPU_BACKEND` chooses.
//!
//! Adapter choice follows wgpu's environment variables: `WGPU_BACKEND`
//! (e.g. `vulkan`, `gl`), `WGPU_ADAPTER_NAME` (substring, case-insensitive,
//! e.g. `llvmpipe`), `WGPU_POWER_PREF` (`low`, `high`).

mod context;
mod culling;
mod gpu;
mod passes;
mod pipelines;
mod projection;
mod readback;
mod resources;
mod sequence;
mod targets;
mod types;

use std::collections::VecDeque;

pub use context::GpuContext;
pub use projection::InternalLayout;
pub use types::{
    AdapterSummary, MSAA_SAMPLES, NEAR_MM, READBACK_SLOTS, RenderError, RenderOptions,
    RenderedFrame, default_albedo,
};

use crate::camera::Intrinsics;
use crate::scene::{FrameScene, SequenceScene};
use passes::{FramePlan, Passes};
use pipelines::{Pipelines, SingleSamplePipelines};
use readback::ReadbackRing;
use resources::Resources;
use sequence::SequenceGpu;
use targets::{OutputTargets, Targets};

/// The headless renderer. See the module doc.
pub struct Renderer {
    ctx: GpuContext,
    opts: RenderOptions,
    pipelines: Pipelines,
    resources: Resources,
    outputs: OutputTargets,
    readback: ReadbackRing,
    /// Frames read back to free a slot, not yet collected.
    ready: VecDeque<RenderedFrame>,
    sequence: Option<SequenceGpu>,
    targets: Option<Targets>,
    /// Built on the first jittered sub-frame.
    single: Option<SingleSamplePipelines>,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("ctx", &self.ctx)
            .field("opts", &self.opts)
            .finish()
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
        let resources = Resources::new(device, &opts, &pipelines);
        let outputs = OutputTargets::new(device, &opts);
        let readback = ReadbackRing::new(device, &opts);
        ctx.take_error()?;
        Ok(Self {
            ctx,
            opts,
            pipelines,
            resources,
            outputs,
            readback,
            ready: VecDeque::new(),
            sequence: None,
            targets: None,
            single: None,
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
        self.readback.in_flight() + self.ready.len()
    }

    /// Uploads a sequence's static data (tire mesh, static meshes, road
    /// texture with its mip chain), replacing the previous sequence's.
    pub fn load_sequence(&mut self, scene: &SequenceScene) -> Result<(), RenderError> {
        let seq = SequenceGpu::upload(&self.ctx, &self.pipelines, &self.resources, scene)?;
        self.sequence = Some(seq);
        self.ctx.take_error()
    }

    /// The targets for intrinsics `k`, rebuilt only when they change.
    fn ensure_targets(&mut self, k: &Intrinsics) -> Result<(), RenderError> {
        if self.targets.as_ref().is_some_and(|t| t.intrinsics == *k) {
            return Ok(());
        }
        let targets = Targets::new(
            &self.ctx,
            &self.opts,
            &self.pipelines,
            &self.resources,
            &self.outputs,
            k,
        )?;
        self.targets = Some(targets);
        Ok(())
    }

    /// The undistorted internal image layout used for the current camera.
    pub fn internal_layout(&self) -> Option<InternalLayout> {
        self.targets.as_ref().map(|t| t.layout)
    }

    /// Queues one frame. When [`READBACK_SLOTS`] frames are already in
    /// flight, the oldest is read back first (kept for [`Renderer::collect`]).
    pub fn submit(&mut self, frame: &FrameScene) -> Result<(), RenderError> {
        self.submit_with(frame, None)
    }

    /// Queues one motion-blur sub-frame: multisampled like any frame for
    /// `jitter_px = None`; otherwise drawn at one sample per pixel, its
    /// geometry shifted by `jitter_px` output pixels (right, down), so that
    /// sub-frames jittered over the 4× pattern's sample positions average
    /// to the same spatial anti-aliasing as multisampled frames at a
    /// fraction of the cost. A jittered render's colour is what the
    /// frame's would be; its mask and distance are not drawn (those outputs
    /// hold stale values).
    pub fn submit_subframe(
        &mut self,
        frame: &FrameScene,
        jitter_px: Option<[f64; 2]>,
    ) -> Result<(), RenderError> {
        self.submit_with(frame, jitter_px)
    }

    fn submit_with(
        &mut self,
        frame: &FrameScene,
        jitter_px: Option<[f64; 2]>,
    ) -> Result<(), RenderError> {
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
        if self.readback.is_full() {
            let f = self.readback.read_oldest(&self.ctx, &self.opts)?;
            self.ready.push_back(f);
        }
        self.ensure_targets(&k)?;
        let slot = self.readback.free_slot()?;
        let (Some(seq), Some(targets)) = (self.sequence.as_ref(), self.targets.as_mut()) else {
            return Err(RenderError::NoSequence);
        };

        let scale = f64::from(self.opts.supersample);
        let jitter_internal = jitter_px.map_or([0.0; 2], |[x, y]| [x * scale, y * scale]);
        let plan = FramePlan::new(frame, seq, targets, &self.opts, jitter_internal);
        let q = &self.ctx.queue;
        q.write_buffer(
            &self.resources.frame_uniform,
            0,
            bytemuck::bytes_of(&plan.uniform),
        );

        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let passes = Passes {
            pipelines: &self.pipelines,
            resources: &self.resources,
            outputs: &self.outputs,
            opts: &self.opts,
        };
        if targets.map_pending {
            passes.distortion_map(&mut enc, targets);
            targets.map_pending = false;
        }
        // Without sun the shading never samples the shadow map: no pass.
        if plan.sun_on {
            passes.shadow(&mut enc, seq, &plan);
        }
        let out_colour = self.outputs.colour.create_view(&Default::default());
        let mut colour_only = None;
        if jitter_px.is_some() {
            let single = self
                .single
                .get_or_insert_with(|| self.pipelines.single_sample(&self.ctx.device));
            let depth = targets.single_depth(&self.ctx.device).clone();
            passes.scene_single_sample(
                &mut enc,
                (seq, targets, &plan),
                single,
                &depth,
                &out_colour,
            );
            colour_only = Some(&single.post_colour);
        } else {
            passes.scene(&mut enc, seq, targets, &plan, &out_colour);
        }
        if !targets.direct {
            passes.post(&mut enc, targets, &out_colour, colour_only);
        }
        self.readback
            .encode_copies(&mut enc, slot, &self.outputs, &self.opts);
        let index = q.submit(Some(enc.finish()));
        self.readback.map(slot, index);
        self.ctx.take_error()
    }

    /// Returns the oldest submitted frame, waiting for the GPU if needed.
    pub fn collect(&mut self) -> Result<RenderedFrame, RenderError> {
        if let Some(f) = self.ready.pop_front() {
            return Ok(f);
        }
        self.readback.read_oldest(&self.ctx, &self.opts)
    }

    /// Renders one frame synchronously (submit + collect); for tests and
    /// single images. Panics never; fails if frames are already in flight.
    pub fn render(&mut self, frame: &FrameScene) -> Result<RenderedFrame, RenderError> {
        self.render_subframe(frame, None)
    }

    /// [`Renderer::submit_subframe`] + [`Renderer::collect`], synchronously.
    pub fn render_subframe(
        &mut self,
        frame: &FrameScene,
        jitter_px: Option<[f64; 2]>,
    ) -> Result<RenderedFrame, RenderError> {
        if self.in_flight() > 0 {
            return Err(RenderError::InvalidOptions(
                "render() called with frames in flight; collect them first".into(),
            ));
        }
        self.submit_with(frame, jitter_px)?;
        self.collect()
    }
}
