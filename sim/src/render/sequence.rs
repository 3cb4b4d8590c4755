//! A sequence's static GPU data: the tire mesh (vertices as given, indices
//! regrouped by angular sector, see [`super::culling`]), the static meshes
//! in one buffer pair, and the road texture with its box-filtered mip chain
//! (linear values, sampled with repeat), plus the bounds the shadow fit
//! needs. Uploaded once per sequence by [`super::Renderer::load_sequence`]
//! after checking that the meshes and the texture are consistent.

use glam::DVec3;

use super::context::GpuContext;
use super::culling::{Sector, mesh_bounds, sector_indices};
use super::gpu::{Vertex, buffer_init};
use super::pipelines::Pipelines;
use super::resources::Resources;
use super::types::RenderError;
use crate::scene::{MATERIAL_COUNT, Mesh, RoadTexture, SequenceScene};

/// GPU data of one sequence.
pub(super) struct SequenceGpu {
    pub(super) tire_vertices: wgpu::Buffer,
    pub(super) tire_indices: wgpu::Buffer,
    /// Contiguous index ranges per angular sector with their tire-frame bounds.
    pub(super) tire_sectors: Vec<Sector>,
    /// Vertices, indices and index count of all static meshes.
    pub(super) static_vertices: Option<(wgpu::Buffer, wgpu::Buffer, u32)>,
    pub(super) scene_bind_group: wgpu::BindGroup,
    /// Road texture width, height in texels.
    pub(super) road_size: (u32, u32),
    pub(super) road_texel_mm: f64,
    pub(super) albedo: [[f32; 4]; MATERIAL_COUNT],
    /// Tire-frame radius bound about y and y range (bodies of revolution
    /// about y: the world bounds do not depend on the wheel angle).
    pub(super) tire_extent: (f64, f64, f64),
    pub(super) static_bounds: Option<(DVec3, DVec3)>,
}

impl SequenceGpu {
    /// Checks and uploads `scene`'s static data.
    pub(super) fn upload(
        ctx: &GpuContext,
        pipelines: &Pipelines,
        resources: &Resources,
        scene: &SequenceScene,
    ) -> Result<Self, RenderError> {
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
        let max_dim = ctx.device.limits().max_texture_dimension_2d;
        if road.width > max_dim || road.height > max_dim {
            return Err(RenderError::InvalidScene(format!(
                "road texture larger than {max_dim} texels"
            )));
        }
        let device = &ctx.device;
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
            ctx.queue.write_texture(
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
        let scene_bind_group = resources.scene_bind_group(device, pipelines, &road_view);
        let albedo = scene.albedo.map(|[r, g, b]| [r, g, b, 1.0]);
        Ok(Self {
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
        })
    }
}

/// Checks that `mesh`'s attribute arrays agree, its indices form triangles
/// of existing vertices and its positions are finite.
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

/// Appends `mesh`'s vertices to `out` and its indices, offset by the
/// vertices already there, to `indices`.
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests
mod tests {
    use super::*;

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
