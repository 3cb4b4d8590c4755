//! Render targets.
//!
//! [`OutputTargets`] are fixed per renderer: the output colour (sRGB), and
//! on request the material-id mask and the camera distance, at the output
//! resolution; they are what the readback copies. [`Targets`] depend on the
//! camera intrinsics and are rebuilt when they change: the 4× multisampled
//! colour, mask and depth of the main pass at the internal layout's size,
//! the single-sample image the colour resolves into (in linear light: the
//! target is sRGB), and the post and distortion-map bind groups over them.
//!
//! Direct output ([`direct_output`]): with no lens distortion, `s = 1` and
//! neither mask nor distance requested, the post pass would be a
//! texel-for-texel copy, so the main pass renders at the output size (no
//! margins) and resolves straight into the output colour target (same
//! pixel-centre convention; the colour may differ from the post-pass path by
//! one sRGB level from rounding).

use super::context::GpuContext;
use super::gpu::{
    COLOUR_FORMAT, DEPTH_FORMAT, DISTANCE_FORMAT, MASK_FORMAT, MapUniform, PostUniform, texture,
};
use super::pipelines::Pipelines;
use super::projection::InternalLayout;
use super::resources::Resources;
use super::types::{MSAA_SAMPLES, NEAR_MM, RenderError, RenderOptions};
use crate::camera::Intrinsics;

/// Fixed-point iterations of the distortion inverse in the shader, as in
/// `camera.rs` (`UNDISTORT_ITERATIONS`).
const UNDISTORT_ITERATIONS: u32 = 20;

/// The output textures, at the output resolution.
pub(super) struct OutputTargets {
    pub(super) colour: wgpu::Texture,
    /// With `write_mask`.
    pub(super) mask: Option<wgpu::Texture>,
    /// With `write_depth`.
    pub(super) depth: Option<wgpu::Texture>,
    /// A 1×1 multisampled mask bound in the post pass's mask slot when no
    /// mask is drawn.
    dummy_mask: Option<wgpu::TextureView>,
}

impl OutputTargets {
    pub(super) fn new(device: &wgpu::Device, opts: &RenderOptions) -> Self {
        let out_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let size = (opts.width, opts.height);
        let colour = texture(device, "out colour", size, 1, COLOUR_FORMAT, out_usage);
        let mask = opts
            .write_mask
            .then(|| texture(device, "out mask", size, 1, MASK_FORMAT, out_usage));
        let depth = opts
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
        Self {
            colour,
            mask,
            depth,
            dummy_mask,
        }
    }
}

/// Render targets that depend on the camera intrinsics.
pub(super) struct Targets {
    pub(super) intrinsics: Intrinsics,
    pub(super) layout: InternalLayout,
    pub(super) msaa_colour: wgpu::TextureView,
    pub(super) resolved: wgpu::TextureView,
    pub(super) msaa_mask: Option<wgpu::TextureView>,
    pub(super) msaa_depth: wgpu::TextureView,
    pub(super) post_bind_group: wgpu::BindGroup,
    pub(super) map_bind_group: wgpu::BindGroup,
    /// The distortion map of these intrinsics is still to be computed.
    pub(super) map_pending: bool,
    /// The main pass resolves straight into the output colour target and the
    /// post pass is skipped (see [`direct_output`]).
    pub(super) direct: bool,
    /// Depth buffer of single-sample (jittered sub-frame) renders, made on
    /// first use.
    pub(super) single_depth: Option<wgpu::TextureView>,
}

impl Targets {
    /// The single-sample depth buffer, created on first use.
    pub(super) fn single_depth(&mut self, device: &wgpu::Device) -> &wgpu::TextureView {
        let size = (self.layout.width, self.layout.height);
        self.single_depth.get_or_insert_with(|| {
            texture(
                device,
                "single-sample depth",
                size,
                1,
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default())
        })
    }
}

/// Whether frames of intrinsics `k` skip the post pass: with no lens
/// distortion, no supersampling and neither mask nor distance requested,
/// the post pass would copy the resolved image texel for texel (its
/// lookups land on texel centres), so the main pass renders at the
/// output size without margins and resolves into the output target.
pub(super) fn direct_output(opts: &RenderOptions, k: &Intrinsics) -> bool {
    opts.supersample == 1
        && !opts.write_mask
        && !opts.write_depth
        && k.dist.iter().all(|&d| d == 0.0)
}

impl Targets {
    /// Creates the targets for intrinsics `k` and writes the map and post
    /// uniforms for them.
    pub(super) fn new(
        ctx: &GpuContext,
        opts: &RenderOptions,
        pipelines: &Pipelines,
        resources: &Resources,
        outputs: &OutputTargets,
        k: &Intrinsics,
    ) -> Result<Self, RenderError> {
        let direct = direct_output(opts, k);
        let layout = if direct {
            InternalLayout::output_sized(k)
        } else {
            InternalLayout::for_camera(k, opts.supersample)?
        };
        let max_dim = ctx.device.limits().max_texture_dimension_2d;
        if layout.width > max_dim || layout.height > max_dim {
            return Err(RenderError::DistortionTooStrong(
                layout.width.max(layout.height) - max_dim,
            ));
        }
        let device = &ctx.device;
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
        let msaa_mask = opts.write_mask.then(|| {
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
        let mask_view = match (&msaa_mask, &outputs.dummy_mask) {
            (Some(v), _) | (None, Some(v)) => v,
            (None, None) => return Err(RenderError::Gpu("mask view missing".into())),
        };
        let post_bind_group =
            resources.post_bind_group(device, pipelines, &resolved, mask_view, &msaa_depth);
        let map_bind_group = resources.map_bind_group(device, pipelines);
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
        ctx.queue
            .write_buffer(&resources.map_uniform, 0, bytemuck::bytes_of(&map));
        let post = PostUniform {
            size: [k.width, k.height],
            supersample: opts.supersample,
            _pad0: 0,
            internal_size: [layout.width as f32, layout.height as f32],
            near_mm: NEAR_MM as f32,
            _pad1: 0.0,
            internal_k,
        };
        ctx.queue
            .write_buffer(&resources.post_uniform, 0, bytemuck::bytes_of(&post));
        Ok(Self {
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
            single_depth: None,
        })
    }
}
