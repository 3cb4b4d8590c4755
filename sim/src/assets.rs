//! Mesh assets loaded at run time from the workspace `assets/` folder.
//!
//! OBJ files are read with tobj (triangulated, one index per vertex). The
//! wheel-arch shell `assets/arch.obj` is stored in a normalised frame
//! (origin at the wheel centre, vehicle axes x forward, y left, z up; x and
//! z in units of the arch's inner radius, y in units of its half-width; see
//! `assets/src/make_arch.py`), and [`wheel_arch`] scales and places it from
//! the tire's outer radius and width. The arch covers the tire from 35°
//! above the front horizontal over the top to the rear and is open below,
//! so a camera at the front-top of the tire sees the tire front and the
//! road ahead, while the shell's lip and its inboard wall (the wheel-house
//! liner, on the −y side unless mirrored) cast the sun's shadow edges.

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};

use crate::scene::{MaterialId, Mesh};

/// Environment variable that overrides the assets folder.
pub const ASSETS_DIR_ENV: &str = "TIREEYE_ASSETS";
/// File name of the wheel-arch shell inside the assets folder.
pub const ARCH_FILE: &str = "arch.obj";

/// Default radial gap between the tread and the arch's inner surface; real
/// passenger-car arches leave 40–80 mm for suspension travel and chains.
pub const DEFAULT_ARCH_CLEARANCE_MM: f64 = 60.0;
/// Default gap between each tire shoulder and the arch's side edge.
pub const DEFAULT_ARCH_SIDE_CLEARANCE_MM: f64 = 30.0;
/// Smallest distance kept between a camera and the arch's inner surface by
/// [`ArchPlacement::enclosing_camera`] (housing and the near plane).
pub const CAMERA_ARCH_MARGIN_MM: f64 = 25.0;

/// Errors of asset loading; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    /// The OBJ file could not be read or parsed.
    #[error("cannot load OBJ file {path}: {reason}")]
    Load {
        /// The file.
        path: PathBuf,
        /// What tobj reported.
        reason: String,
    },
    /// The file parsed but holds no usable triangles or has bad numbers.
    #[error("OBJ file {path} is not a usable mesh: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// The assets folder: `$TIREEYE_ASSETS` when set, else the workspace's
/// `assets/` next to this crate.
pub fn assets_dir() -> PathBuf {
    match std::env::var_os(ASSETS_DIR_ENV) {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join("assets"),
    }
}

/// Loads every model of an OBJ file into one mesh of one material. Missing
/// normals are computed (area-weighted vertex normals).
pub fn load_obj(path: &Path, material: MaterialId) -> Result<Mesh, AssetError> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _materials) = tobj::load_obj(path, &options).map_err(|e| AssetError::Load {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    let invalid = |reason: String| AssetError::Invalid {
        path: path.to_owned(),
        reason,
    };
    let mut mesh = Mesh::default();
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        let count = m.positions.len() / 3;
        if m.indices.iter().any(|&i| i as usize >= count) {
            return Err(invalid(format!(
                "model {:?} has an index out of range",
                model.name
            )));
        }
        mesh.positions
            .extend(m.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        if m.normals.len() == m.positions.len() {
            mesh.normals.extend(m.normals.chunks_exact(3).map(|n| {
                let v = Vec3::new(n[0], n[1], n[2]).normalize_or_zero();
                v.to_array()
            }));
        } else {
            let computed = vertex_normals(&m.positions, &m.indices);
            mesh.normals.extend(computed);
        }
        mesh.indices.extend(m.indices.iter().map(|&i| base + i));
    }
    if mesh.indices.len() < 3 {
        return Err(invalid("no triangles".to_owned()));
    }
    if mesh.positions.iter().flatten().any(|v| !v.is_finite()) {
        return Err(invalid("a vertex position is not finite".to_owned()));
    }
    mesh.materials = vec![material as u8; mesh.positions.len()];
    Ok(mesh)
}

fn vertex_normals(positions: &[f32], indices: &[u32]) -> Vec<[f32; 3]> {
    let p = |i: u32| {
        let i = i as usize * 3;
        Vec3::new(positions[i], positions[i + 1], positions[i + 2])
    };
    let mut acc = vec![Vec3::ZERO; positions.len() / 3];
    for tri in indices.chunks_exact(3) {
        let n = (p(tri[1]) - p(tri[0])).cross(p(tri[2]) - p(tri[0]));
        for &i in tri {
            acc[i as usize] += n;
        }
    }
    acc.into_iter()
        .map(|n| n.normalize_or_zero().to_array())
        .collect()
}

/// Where and how large the wheel arch is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArchPlacement {
    /// Wheel centre in the world frame, mm.
    pub wheel_centre_mm: DVec3,
    /// Tire outer radius, mm.
    pub tire_radius_mm: f64,
    /// Tire section width, mm.
    pub tire_width_mm: f64,
    /// Radial gap between the tread and the arch's inner surface, mm.
    pub clearance_mm: f64,
    /// Gap between each shoulder and the arch's side edge, mm.
    pub side_clearance_mm: f64,
    /// Put the inboard wall on the +y side (right-hand wheels).
    pub mirror_y: bool,
}

impl ArchPlacement {
    /// An arch with the default clearances around a tire.
    pub fn new(wheel_centre_mm: DVec3, tire_radius_mm: f64, tire_width_mm: f64) -> Self {
        Self {
            wheel_centre_mm,
            tire_radius_mm,
            tire_width_mm,
            clearance_mm: DEFAULT_ARCH_CLEARANCE_MM,
            side_clearance_mm: DEFAULT_ARCH_SIDE_CLEARANCE_MM,
            mirror_y: false,
        }
    }

    /// Widens the radial clearance where needed so that a camera at
    /// `camera_centre_mm` sits at least [`CAMERA_ARCH_MARGIN_MM`] inside the
    /// arch's inner surface.
    pub fn enclosing_camera(mut self, camera_centre_mm: DVec3) -> Self {
        let rel = camera_centre_mm - self.wheel_centre_mm;
        let radial = (rel.x * rel.x + rel.z * rel.z).sqrt();
        let needed = radial + CAMERA_ARCH_MARGIN_MM - self.tire_radius_mm;
        self.clearance_mm = self.clearance_mm.max(needed);
        self
    }

    /// Inner radius of the arch shell, mm.
    pub fn inner_radius_mm(&self) -> f64 {
        self.tire_radius_mm + self.clearance_mm
    }

    /// Half-width of the arch shell, mm.
    pub fn half_width_mm(&self) -> f64 {
        0.5 * self.tire_width_mm + self.side_clearance_mm
    }
}

/// Loads the normalised arch OBJ at `path` and places it in the world
/// frame (material [`MaterialId::Arch`]).
pub fn wheel_arch(path: &Path, placement: &ArchPlacement) -> Result<Mesh, AssetError> {
    let mut mesh = load_obj(path, MaterialId::Arch)?;
    let r = placement.inner_radius_mm();
    let h = placement.half_width_mm();
    if !(r.is_finite() && h.is_finite() && r > 0.0 && h > 0.0) {
        return Err(AssetError::Invalid {
            path: path.to_owned(),
            reason: format!("arch placement gives radius {r} mm, half-width {h} mm"),
        });
    }
    let sign = if placement.mirror_y { -1.0 } else { 1.0 };
    let scale = DVec3::new(r, sign * h, r);
    let c = placement.wheel_centre_mm;
    for p in &mut mesh.positions {
        let q = DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * scale + c;
        *p = q.as_vec3().to_array();
    }
    // Normals transform with the inverse transpose of the diagonal scale.
    for n in &mut mesh.normals {
        let q = DVec3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2])) / scale;
        *n = q.normalize_or_zero().as_vec3().to_array();
    }
    if placement.mirror_y {
        // Mirroring flips the winding.
        for tri in mesh.indices.chunks_exact_mut(3) {
            tri.swap(1, 2);
        }
    }
    Ok(mesh)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests
mod tests {
    use super::*;

    fn arch_path() -> PathBuf {
        assets_dir().join(ARCH_FILE)
    }

    #[test]
    fn arch_loads_and_encloses_the_tire_with_clearance() {
        let place = ArchPlacement::new(DVec3::new(0.0, 0.0, 316.0), 316.0, 205.0);
        let mesh = wheel_arch(&arch_path(), &place).unwrap();
        assert!(mesh.indices.len() > 300);
        assert_eq!(mesh.normals.len(), mesh.positions.len());
        assert!(mesh.materials.iter().all(|&m| m == MaterialId::Arch as u8));
        for p in &mesh.positions {
            let rel = DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]) - 316.0);
            let radial = (rel.x * rel.x + rel.z * rel.z).sqrt();
            let inside_tire_width = rel.y.abs() < 102.5;
            // Nothing of the arch intersects the tire's volume.
            assert!(
                !(inside_tire_width && radial < 316.0),
                "arch vertex {p:?} inside the tire"
            );
            // Open below: the shell stays above the wheel centre.
            assert!(rel.z > 0.0, "arch vertex {p:?} below the wheel centre");
        }
    }

    #[test]
    fn enclosing_camera_keeps_the_camera_inside() {
        let centre = DVec3::new(0.0, 0.0, 316.0);
        let cam = DVec3::new(316.0, 0.0, 316.0 + 300.0);
        let place = ArchPlacement::new(centre, 316.0, 205.0).enclosing_camera(cam);
        let radial = ((cam.x).powi(2) + (cam.z - 316.0).powi(2)).sqrt();
        assert!(place.inner_radius_mm() >= radial + CAMERA_ARCH_MARGIN_MM - 1e-9);
        // A low camera keeps the default clearance.
        let low = ArchPlacement::new(centre, 316.0, 205.0).enclosing_camera(DVec3::new(
            316.0,
            0.0,
            316.0 + 20.0,
        ));
        assert_eq!(low.clearance_mm, DEFAULT_ARCH_CLEARANCE_MM);
    }

    #[test]
    fn normals_point_outward_from_the_faces() {
        let place = ArchPlacement {
            mirror_y: true,
            ..ArchPlacement::new(DVec3::ZERO, 300.0, 200.0)
        };
        let mesh = wheel_arch(&arch_path(), &place).unwrap();
        let v = |i: u32| Vec3::from_array(mesh.positions[i as usize]);
        let mut agree = 0;
        let tris = mesh.indices.chunks_exact(3).count();
        for t in mesh.indices.chunks_exact(3) {
            let face = (v(t[1]) - v(t[0])).cross(v(t[2]) - v(t[0]));
            let n = Vec3::from_array(mesh.normals[t[0] as usize]);
            if face.dot(n) > 0.0 {
                agree += 1;
            }
        }
        assert_eq!(agree, tris, "winding agrees with the normals");
    }

    #[test]
    fn missing_and_corrupt_files_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.obj");
        let err = load_obj(&missing, MaterialId::Arch).unwrap_err();
        assert!(err.to_string().contains("nope.obj"), "{err}");
        let corrupt = dir.path().join("bad.obj");
        std::fs::write(&corrupt, "v 1 2\nf 1 2 9\n").unwrap();
        let err = load_obj(&corrupt, MaterialId::Arch).unwrap_err();
        assert!(err.to_string().contains("bad.obj"), "{err}");
        let empty = dir.path().join("empty.obj");
        std::fs::write(&empty, "# nothing\n").unwrap();
        let err = load_obj(&empty, MaterialId::Arch).unwrap_err();
        assert!(err.to_string().contains("empty.obj"), "{err}");
    }
}
