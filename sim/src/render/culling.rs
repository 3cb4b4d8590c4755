//! View and shadow culling of the tire by angular sectors.
//!
//! A wheel-well camera sees a quarter of the tire or less, and llvmpipe's
//! vertex stage is its least parallel part, so the tire's index buffer is
//! regrouped into [`TIRE_SECTORS`] runs by the angle of each triangle's
//! centroid about the tire's y axis, each with its tire-frame bounding box.
//! Per pass, a run is drawn unless its box lies entirely outside one clip
//! plane ([`visible_ranges`]); consecutive drawn runs merge into one draw.

use glam::{DMat4, DVec3, DVec4};

use super::types::NEAR_MM;
use crate::scene::Mesh;

/// Angular sectors of the tire mesh (about its y axis).
const TIRE_SECTORS: usize = 64;

/// The axis-aligned bounds of `positions` (`None` when empty).
pub(super) fn mesh_bounds(positions: impl Iterator<Item = DVec3>) -> Option<(DVec3, DVec3)> {
    let mut b: Option<(DVec3, DVec3)> = None;
    for p in positions {
        b = Some(match b {
            None => (p, p),
            Some((lo, hi)) => (lo.min(p), hi.max(p)),
        });
    }
    b
}

/// A run of the tire's index buffer and the tire-frame bounds of its triangles.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sector {
    first: u32,
    count: u32,
    lo: DVec3,
    hi: DVec3,
}

/// Reorders the tire's triangles by the angle of their centroid about the
/// y axis into [`TIRE_SECTORS`] runs, with each run's bounding box.
pub(super) fn sector_indices(mesh: &Mesh) -> (Vec<u32>, Vec<Sector>) {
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
    let corners: Vec<DVec4> = (0..8)
        .map(|i| {
            let p = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            *m * p.extend(1.0)
        })
        .collect();
    let all = |f: &dyn Fn(&DVec4) -> bool| corners.iter().all(f);
    all(&|c| c.x > c.w)
        || all(&|c| c.x < -c.w)
        || all(&|c| c.y > c.w)
        || all(&|c| c.y < -c.w)
        || (check_near && all(&|c| c.w < NEAR_MM))
}

/// Index ranges of the sectors not culled, consecutive ones merged.
pub(super) fn visible_ranges(
    sectors: &[Sector],
    m: &DMat4,
    check_near: bool,
) -> Vec<std::ops::Range<u32>> {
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests
mod tests {
    use super::*;
    use crate::render::projection::tests::cam;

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
}
