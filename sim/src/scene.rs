//! Plain data that crosses from the scene model to the renderer.
//!
//! The scene model (tire geometry, motion, light, surfaces) fills these
//! structs; the renderer draws them and knows nothing about scenarios or
//! truth. Lengths in mm, angles in radians inside code.

use glam::{DVec2, DVec3};

use crate::camera::Camera;

/// Surface identities, stored per vertex. The renderer maps each to an
/// albedo and writes the id into the optional mask image.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MaterialId {
    /// Mask value where nothing was drawn.
    Background = 0,
    /// Tread surface of the ribs (including lateral groove and sipe walls).
    Tread = 1,
    /// Floor and walls of a main longitudinal groove.
    Groove = 2,
    /// Tread wear indicator bar.
    Twi = 3,
    /// Shoulders and sidewalls.
    Sidewall = 4,
    /// Road surface.
    Road = 5,
    /// Wheel arch / body shell.
    Arch = 6,
    /// Stones and debris.
    Debris = 7,
    /// Snow or mud filling a main groove.
    Fill = 8,
}

/// Number of material ids, for per-material tables.
pub const MATERIAL_COUNT: usize = 9;

/// Indexed triangle mesh, counter-clockwise front faces, outward normals.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions in mm.
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals.
    pub normals: Vec<[f32; 3]>,
    /// Per-vertex [`MaterialId`] as `u8`.
    pub materials: Vec<u8>,
    /// Triangle list.
    pub indices: Vec<u32>,
}

/// A road albedo texture precomputed once per sequence (never per pixel per
/// frame). Texels are linear-light albedo in 0..=255, RGBA8; the texture
/// repeats. Alpha is `255·(1 − specular strength)`: 255 on a dry road, lower
/// on wet patches, whose water film the renderer gives a sun highlight.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadTexture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Size of one texel on the road in mm.
    pub texel_mm: f64,
    /// `width · height · 4` bytes, row-major; row index runs along world x.
    pub rgba: Vec<u8>,
}

/// Lighting of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Unit vector from the scene towards the sun, world frame.
    pub sun_dir: DVec3,
    /// Sun irradiance relative to a nominal full sun (0 = overcast).
    pub sun_intensity: f64,
    /// Sky / indoor ambient irradiance, same scale.
    pub ambient: f64,
    /// Exposure scale applied before the tone curve.
    pub exposure: f64,
    /// Illuminator at the camera: irradiance at 100 mm (inverse square,
    /// cosine of incidence), same scale; 0 = none.
    pub illuminator: f64,
}

/// Everything fixed over one sequence: uploaded to the GPU once.
#[derive(Debug, Clone)]
pub struct SequenceScene {
    /// Tire mesh in the tire frame: origin at the wheel centre, axis along y.
    pub tire: Mesh,
    /// Other static meshes in the world frame (wheel arch shell, …).
    pub static_meshes: Vec<Mesh>,
    /// Road albedo.
    pub road: RoadTexture,
    /// Linear albedo (RGB, 0..1) per [`MaterialId`]; the road uses its
    /// texture times `albedo[Road]`.
    pub albedo: [[f32; 3]; MATERIAL_COUNT],
}

/// What changes from frame to frame.
#[derive(Debug, Clone, Copy)]
pub struct FrameScene {
    /// The camera for this frame (vibration already applied).
    pub camera: Camera,
    /// Wheel centre in the world frame, mm.
    pub wheel_centre: DVec3,
    /// Rotation of the tire frame about the world +y axis, radians.
    pub wheel_angle: f64,
    /// Steering: rotation of the wheel about the vertical (world +z) axis
    /// through its centre, applied after the wheel angle, radians; positive
    /// turns the wheel's heading (+x) towards +y (left). World point of a
    /// tire-frame point `p`: `wheel_centre + R_z(steer)·R_y(wheel_angle)·p`.
    pub steer_rad: f64,
    /// Translation of the road texture in the world frame (x, y), mm: the
    /// road point under world (x, y) is texture point (x, y) − offset.
    pub road_offset: DVec2,
    /// Lighting.
    pub light: Light,
}
