//! Shared support of the GPU render tests and the render benchmark: one GPU
//! context per test binary, a tire-like mesh generator with its analytic
//! ray caster, scene builders and golden-image comparison.
#![allow(dead_code)] // reason: each test binary and the bench use a subset
#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: test support

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use glam::{DVec2, DVec3, Vec3};
use tireeye_sim::camera::{Camera, Intrinsics, Tilt};
use tireeye_sim::render::{GpuContext, RenderedFrame, default_albedo};
use tireeye_sim::scene::{FrameScene, Light, MaterialId, Mesh, RoadTexture, SequenceScene};

/// The one device all GPU tests of a binary share.
pub fn gpu() -> &'static GpuContext {
    static CTX: OnceLock<GpuContext> = OnceLock::new();
    CTX.get_or_init(|| {
        let ctx = GpuContext::new()
            .unwrap_or_else(|e| panic!("GPU tests need an adapter (lavapipe in CI): {e}"));
        eprintln!("GPU tests run on {:?}", ctx.adapter_summary());
        ctx
    })
}

/// Geometry of the test tire: a cylinder with one rectangular groove ring
/// centred at y = 0, flat sidewall discs.
#[derive(Debug, Clone, Copy)]
pub struct TireLike {
    pub radius_mm: f64,
    pub width_mm: f64,
    pub groove_width_mm: f64,
    pub groove_depth_mm: f64,
}

impl Default for TireLike {
    fn default() -> Self {
        Self {
            radius_mm: 316.0,
            width_mm: 205.0,
            groove_width_mm: 10.0,
            groove_depth_mm: 6.0,
        }
    }
}

impl TireLike {
    /// Mesh in the tire frame (origin at the wheel centre, axis along y),
    /// `segments` around the circumference and `across` subdivisions of each
    /// rib's width (vertex count ≈ segments · (2·across + 10)).
    pub fn mesh(&self, segments: usize, across: usize) -> Mesh {
        let (r, hw, gw, gd) = (
            self.radius_mm as f32,
            0.5 * self.width_mm as f32,
            0.5 * self.groove_width_mm as f32,
            self.groove_depth_mm as f32,
        );
        let mut mesh = Mesh::default();
        let lin = |a: f32, b: f32, n: usize| -> Vec<f32> {
            (0..=n).map(|i| a + (b - a) * i as f32 / n as f32).collect()
        };
        let tread = MaterialId::Tread as u8;
        let groove = MaterialId::Groove as u8;
        let side = MaterialId::Sidewall as u8;
        // Profiles as (y, r) points with a normal kind: 0 radial out, ±y.
        let ribs: [(Vec<f32>, u8); 2] =
            [(lin(-hw, -gw, across), tread), (lin(gw, hw, across), tread)];
        for (ys, m) in &ribs {
            let pts: Vec<(f32, f32)> = ys.iter().map(|&y| (y, r)).collect();
            ring_strip(&mut mesh, &pts, segments, *m, Normal::Radial);
        }
        let floor: Vec<(f32, f32)> = lin(-gw, gw, 2).into_iter().map(|y| (y, r - gd)).collect();
        ring_strip(&mut mesh, &floor, segments, groove, Normal::Radial);
        ring_strip(
            &mut mesh,
            &[(-gw, r - gd), (-gw, r)],
            segments,
            groove,
            Normal::PlusY,
        );
        ring_strip(
            &mut mesh,
            &[(gw, r - gd), (gw, r)],
            segments,
            groove,
            Normal::MinusY,
        );
        ring_strip(
            &mut mesh,
            &[(-hw, r), (-hw, 0.0)],
            segments,
            side,
            Normal::MinusY,
        );
        ring_strip(
            &mut mesh,
            &[(hw, r), (hw, 0.0)],
            segments,
            side,
            Normal::PlusY,
        );
        mesh
    }

    /// Analytic first hit of a world ray with the tire (wheel centre `c`,
    /// wheel angle 0) or the road: (distance, material).
    pub fn ray_cast(&self, c: DVec3, origin: DVec3, dir: DVec3) -> (f64, MaterialId) {
        let (r, hw, gw, gd) = (
            self.radius_mm,
            0.5 * self.width_mm,
            0.5 * self.groove_width_mm,
            self.groove_depth_mm,
        );
        let o = origin - c;
        let mut best = (f64::INFINITY, MaterialId::Background);
        let mut consider = |t: f64, m: MaterialId| {
            if t > 1e-6 && t < best.0 {
                best = (t, m);
            }
        };
        // Cylinders about y: (o.x + t d.x)² + (o.z + t d.z)² = ρ².
        for (rho, m, in_range) in [
            (
                r,
                MaterialId::Tread,
                &(|y: f64| y.abs() <= hw && y.abs() >= gw) as &dyn Fn(f64) -> bool,
            ),
            (
                r - gd,
                MaterialId::Groove,
                &(|y: f64| y.abs() < gw) as &dyn Fn(f64) -> bool,
            ),
        ] {
            let a = dir.x * dir.x + dir.z * dir.z;
            let b = 2.0 * (o.x * dir.x + o.z * dir.z);
            let cc = o.x * o.x + o.z * o.z - rho * rho;
            let disc = b * b - 4.0 * a * cc;
            if a > 0.0 && disc >= 0.0 {
                for t in [
                    (-b - disc.sqrt()) / (2.0 * a),
                    (-b + disc.sqrt()) / (2.0 * a),
                ] {
                    if in_range(o.y + t * dir.y) {
                        consider(t, m);
                    }
                }
            }
        }
        // Planes y = const: groove walls (ρ in [r − d, r]) and sidewalls (ρ ≤ r).
        if dir.y != 0.0 {
            for (y, lo, hi, m) in [
                (gw, r - gd, r, MaterialId::Groove),
                (-gw, r - gd, r, MaterialId::Groove),
                (hw, 0.0, r, MaterialId::Sidewall),
                (-hw, 0.0, r, MaterialId::Sidewall),
            ] {
                let t = (y - o.y) / dir.y;
                let p = o + dir * t;
                let rho = (p.x * p.x + p.z * p.z).sqrt();
                if rho >= lo && rho <= hi {
                    consider(t, m);
                }
            }
        }
        if dir.z < 0.0 {
            consider(-origin.z / dir.z, MaterialId::Road);
        }
        best
    }
}

#[derive(Clone, Copy)]
enum Normal {
    Radial,
    PlusY,
    MinusY,
}

/// A surface of revolution through profile points (y, ρ), outward-facing
/// triangles (checked against the normals).
fn ring_strip(
    mesh: &mut Mesh,
    profile: &[(f32, f32)],
    segments: usize,
    material: u8,
    normal: Normal,
) {
    let base = mesh.positions.len() as u32;
    let per_ring = profile.len() as u32;
    for i in 0..=segments {
        let th = std::f32::consts::TAU * i as f32 / segments as f32;
        let (s, c) = th.sin_cos();
        for &(y, rho) in profile {
            mesh.positions.push([rho * c, y, rho * s]);
            mesh.normals.push(match normal {
                Normal::Radial => [c, 0.0, s],
                Normal::PlusY => [0.0, 1.0, 0.0],
                Normal::MinusY => [0.0, -1.0, 0.0],
            });
            mesh.materials.push(material);
        }
    }
    for i in 0..segments as u32 {
        for j in 0..per_ring - 1 {
            let a = base + i * per_ring + j;
            let b = a + 1;
            let c = a + per_ring;
            let d = c + 1;
            for tri in [[a, c, b], [b, c, d]] {
                let p = |k: u32| Vec3::from_array(mesh.positions[k as usize]);
                let face = (p(tri[1]) - p(tri[0])).cross(p(tri[2]) - p(tri[0]));
                let n = Vec3::from_array(mesh.normals[tri[0] as usize])
                    + Vec3::from_array(mesh.normals[tri[1] as usize])
                    + Vec3::from_array(mesh.normals[tri[2] as usize]);
                if face.length_squared() == 0.0 {
                    continue;
                }
                if face.dot(n) >= 0.0 {
                    mesh.indices.extend_from_slice(&tri);
                } else {
                    mesh.indices.extend_from_slice(&[tri[0], tri[2], tri[1]]);
                }
            }
        }
    }
}

/// A uniform road texture of linear albedo `value` (0..255).
pub fn flat_road(value: u8) -> RoadTexture {
    RoadTexture {
        width: 16,
        height: 16,
        texel_mm: 1.0,
        rgba: [value, value, value, 255].repeat(16 * 16),
    }
}

/// The wheel-well camera: `height_mm` above the grazing point at the
/// tire's front, looking down.
pub fn wheel_well_camera(
    tire: &TireLike,
    width: u32,
    height: u32,
    height_mm: f64,
    dist: [f64; 5],
    tilt: Tilt,
) -> Camera {
    let k = Intrinsics::from_hfov(width, height, 65.0, dist).unwrap();
    let r = tire.radius_mm;
    Camera::look_down(k, DVec3::new(r, 0.0, r + height_mm), tilt)
}

/// Sun direction from elevation and azimuth (degrees; azimuth from +x
/// towards +y).
pub fn sun_dir(elevation_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
    DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

pub fn frame(camera: Camera, tire: &TireLike, light: Light) -> FrameScene {
    FrameScene {
        camera,
        wheel_centre: DVec3::new(0.0, 0.0, tire.radius_mm),
        wheel_angle: 0.0,
        steer_rad: 0.0,
        road_offset: DVec2::ZERO,
        light,
    }
}

pub fn sequence(tire: Mesh, static_meshes: Vec<Mesh>, road: RoadTexture) -> SequenceScene {
    SequenceScene {
        tire,
        static_meshes,
        road,
        albedo: default_albedo(),
    }
}

/// sRGB 8-bit → linear.
pub fn srgb_to_linear(v: u8) -> f64 {
    let c = f64::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

pub fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("golden")
}

/// Compares a frame with `golden/<name>.png`: at least `min_fraction` of the
/// pixels must be within `tolerance` levels in every channel. On failure
/// writes `<name>-actual.png` and `<name>-difference.png` (×8) next to the
/// golden; `REGENERATE=1` rewrites the golden instead, and
/// `GOLDEN_ACTUAL_DIR=<dir>` also saves every actual image there (to compare
/// two renderer versions exactly).
pub fn check_golden(name: &str, frame: &RenderedFrame, tolerance: u8, min_fraction: f64) {
    let dir = golden_dir();
    let golden_path = dir.join(format!("{name}.png"));
    let actual = image::RgbImage::from_raw(frame.width, frame.height, frame.rgb.clone()).unwrap();
    if let Some(d) = std::env::var_os("GOLDEN_ACTUAL_DIR") {
        actual
            .save(Path::new(&d).join(format!("{name}.png")))
            .unwrap();
    }
    if std::env::var_os("REGENERATE").is_some_and(|v| v == "1") {
        actual.save(&golden_path).unwrap();
        eprintln!("regenerated {}", golden_path.display());
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| {
            panic!(
                "cannot read golden {} ({e}); run with REGENERATE=1",
                golden_path.display()
            )
        })
        .to_rgb8();
    assert_eq!(
        golden.dimensions(),
        actual.dimensions(),
        "golden {} has another size",
        golden_path.display()
    );
    let mut diff = image::RgbImage::new(frame.width, frame.height);
    let mut within = 0usize;
    let mut worst = 0u8;
    for ((g, a), d) in golden.pixels().zip(actual.pixels()).zip(diff.pixels_mut()) {
        let delta = [0, 1, 2].map(|c| g[c].abs_diff(a[c]));
        let m = delta.into_iter().max().unwrap_or(0);
        worst = worst.max(m);
        if m <= tolerance {
            within += 1;
        }
        *d = image::Rgb(delta.map(|v| v.saturating_mul(8)));
    }
    let fraction = within as f64 / (frame.width * frame.height) as f64;
    if fraction < min_fraction {
        let actual_path = dir.join(format!("{name}-actual.png"));
        let diff_path = dir.join(format!("{name}-difference.png"));
        actual.save(&actual_path).unwrap();
        diff.save(&diff_path).unwrap();
        panic!(
            "{name}: only {:.3}% of pixels within {tolerance} levels (need {:.1}%, worst {worst}); wrote {} and {}",
            100.0 * fraction,
            100.0 * min_fraction,
            actual_path.display(),
            diff_path.display()
        );
    }
    eprintln!(
        "{name}: {:.3}% of pixels within {tolerance} levels, worst {worst}",
        100.0 * fraction
    );
}
