//! Scene model: from a sequence's resolved parameters to what the renderer
//! draws ([`SequenceScene`], [`FrameScene`]) and the analytic truth of every
//! frame ([`FrameTruth`], [`SequenceTruth`]).
//!
//! # Frames and pose
//! Vehicle frame (DESIGN.md): x forward, y left, z up, origin on the road
//! under the wheel centre; the wheel centre is at `(0, 0, R)` with `R` the
//! worn crown radius (the tire touches the road). The camera looks straight
//! down ([`Camera::look_down`]) from `height_mm` above the grazing point of
//! the centred groove's tread surface — `(surface(y_g), y_g, R)`, the tire's
//! front at wheel-centre height, where the vertical line of sight is tangent
//! to the tread — so the groove is centred in the image; the scenario's
//! small tilts are applied about the camera's own axes.
//!
//! # Motion
//! Frame `i` is at `t = i / fps`; the tread advances `d = v·t` (speed in
//! km/h → mm/s) and the wheel angle is `α = α₀ + d / R`. Turning in place
//! keeps the road fixed; rolling moves it: road offset `x = −d`. `α₀` puts
//! the chosen TWI of the centred groove at the grazing point of the floor
//! raised by its height (the 2-D tangent point, slightly below the front)
//! at `t = twi_pass_at · (frames − 1) / fps`, so every sequence contains a
//! TWI pass. With a speed profile (`set_off`, `stop`) `d` is the integral
//! of the speed ([`crate::scenario::MotionParams::travelled_mm`]), so the
//! wheel angle follows the speed changes; sub-frame times (motion blur) use
//! the same continuous `α(t)`.
//!
//! # Effects
//! * Vibration: the sequence's signal ([`effects::vibration::Vibration`],
//!   sequence seed) is sampled at each frame's (or sub-frame's) time and
//!   moves the camera in its own axes
//!   ([`effects::vibration::VibrationOffset::apply_to_camera`]); the truth
//!   is solved for the moved camera and records the offset.
//! * Stones ([`effects::dirt::place_stones`], sequence seed) lie on the
//!   centred groove's floor as meshes of `assets/stones.obj` in the tire
//!   frame, so they turn with the tire; `debris_in_view` is set while one
//!   is within [`DEBRIS_NEAR_GRAZING_MM`] of the grazing line.
//! * Dust blends the tread albedo towards the dust albedo by its mean
//!   coverage (one albedo per material: the renderer has no per-vertex
//!   tint).
//! * `soiling` is set on every frame when the lens has spots or a film;
//!   `steer_deg` is copied into every frame's flags.
//! * Steering (`motion.steer_deg`): the wheel turns about the vertical
//!   through its centre (no caster, kingpin inclination or scrub radius);
//!   the body-mounted camera stays where the straight wheel put it, so the
//!   groove moves in the image. Rolling, the road slides under the wheel
//!   along its heading. The truth is solved for the steered pose.
//! * Snow or mud ([`effects::dirt::place_fills`]) fills stretches of the
//!   centred groove (tire geometry, [`GrooveFill`]); blobs
//!   ([`effects::dirt::place_tread_debris`]) sit on the ribs beside it as UV
//!   spheres; frames record the perceived outlines
//!   ([`truth::perceived_floor_v`], [`truth::blob_bump`]).

use std::f64::consts::TAU;

use glam::{DVec2, DVec3};

use crate::assets;
use crate::camera::{Camera, Intrinsics, Tilt};
use crate::effects::{
    self,
    dirt::{BlobPlacement, StonePlacement},
    vibration::Vibration as VibrationSignal,
};
use crate::error::SimError;
use crate::scenario::{MotionMode, SequenceParams};
use crate::scene::{
    FrameScene, Light, MATERIAL_COUNT, MaterialId, Mesh, RoadTexture, SequenceScene,
};
use crate::tire::{GrooveFill, TireGeometry, TireSpec, wrap_angle};
use crate::truth::{
    self, CameraLabel, DebrisBump, FrameFlags, FrameTruth, Pose, SequenceTruth, Sphere,
    TWI_IN_VIEW_PX, Vibration, outlines,
};

#[cfg(test)]
use crate::scenario::KMH_TO_MM_PER_S;
/// Linear albedo of tread rubber (carbon-black tires reflect 3–5 %).
const RUBBER_ALBEDO: f32 = 0.045;
/// Groove floors and walls: the same rubber, a touch darker (less worn,
/// slightly dusty in reality; kept close so edges come from geometry).
const GROOVE_ALBEDO: f32 = 0.04;
/// Sidewall rubber.
const SIDEWALL_ALBEDO: f32 = 0.05;
/// Wheel-arch plastic.
const ARCH_ALBEDO: f32 = 0.06;
/// Stones and debris.
const DEBRIS_ALBEDO: f32 = 0.3;
/// A stone whose edge is within this arc length of the grazing line counts
/// as debris in view (it can occlude or imitate the floor outline).
pub const DEBRIS_NEAR_GRAZING_MM: f64 = 5.0;
/// Tread arc beyond the grazing arc on either side that is still in the
/// image (stones placed there show up without touching the grazing line).
const VISIBLE_MARGIN_MM: f64 = 40.0;
/// Latitude rings of a tread-bar blob's UV sphere.
pub const SPHERE_RINGS: usize = 16;
/// Longitude segments of a blob's UV sphere: with vertices on the sphere the
/// outline lies within `r·(1 − cos(π/32)) ≈ 0.005·r` inside the true one
/// (0.01 mm for a 4 mm blob), below the truth's pixel tolerance at these
/// distances.
pub const SPHERE_SEGMENTS: usize = 32;
/// File name of the stone mesh inside the assets folder (unit size: the
/// mesh is scaled by each stone's size).
pub const STONES_FILE: &str = "stones.obj";

/// Tint of the road texture: the texture itself holds each surface's linear
/// albedo (`road.rs`: floor ≈ 0.35, asphalt ≈ 0.1, all lighter than rubber), so
/// the tint is neutral. (Multiplying by a second per-surface albedo made
/// asphalt ≈ 0.012, darker than the tire.)
const ROAD_TINT: [f32; 3] = [1.0; 3];

/// Appends a UV sphere (vertices on the sphere, outward normals, CCW) of
/// `radius_mm` at `centre` to `mesh`.
fn append_sphere(mesh: &mut Mesh, centre: DVec3, radius_mm: f64, material: MaterialId) {
    let base = mesh.positions.len() as u32;
    for i in 0..=SPHERE_RINGS {
        let theta = std::f64::consts::PI * i as f64 / SPHERE_RINGS as f64;
        for j in 0..SPHERE_SEGMENTS {
            let phi = TAU * j as f64 / SPHERE_SEGMENTS as f64;
            let n = DVec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            mesh.positions
                .push((centre + n * radius_mm).as_vec3().to_array());
            mesh.normals.push(n.as_vec3().to_array());
            mesh.materials.push(material as u8);
        }
    }
    let seg = SPHERE_SEGMENTS as u32;
    for i in 0..SPHERE_RINGS as u32 {
        for j in 0..seg {
            let (a, b) = (base + i * seg + j, base + i * seg + (j + 1) % seg);
            let (c, d) = (a + seg, b + seg);
            // For n = (sinθ cosφ, cosθ, sinθ sinφ), ∂φ × ∂θ points outward,
            // so (a, b, c) and (b, d, c) wind counter-clockwise from outside.
            if i > 0 {
                mesh.indices.extend_from_slice(&[a, b, c]);
            }
            if i + 1 < SPHERE_RINGS as u32 {
                mesh.indices.extend_from_slice(&[b, d, c]);
            }
        }
    }
}

/// The per-material albedo table of a sequence.
pub fn albedo_table() -> [[f32; 3]; MATERIAL_COUNT] {
    let mut a = [[0.0_f32; 3]; MATERIAL_COUNT];
    a[MaterialId::Tread as usize] = [RUBBER_ALBEDO; 3];
    a[MaterialId::Groove as usize] = [GROOVE_ALBEDO; 3];
    a[MaterialId::Twi as usize] = [RUBBER_ALBEDO; 3];
    a[MaterialId::Sidewall as usize] = [SIDEWALL_ALBEDO; 3];
    a[MaterialId::Road as usize] = ROAD_TINT;
    a[MaterialId::Arch as usize] = [ARCH_ALBEDO; 3];
    a[MaterialId::Debris as usize] = [DEBRIS_ALBEDO; 3];
    a[MaterialId::Fill as usize] = crate::effects::dirt::MUD_ALBEDO_LINEAR;
    a
}

/// The triangles of all stones in the tire frame: the unit mesh scaled to
/// each stone's size and placed at its centre, as drawn
/// ([`SceneModel::tire_mesh_with_stones`]).
fn stone_triangles(stones: &[StonePlacement], stone: &Mesh) -> Vec<[DVec3; 3]> {
    let p = |i: u32, s: &StonePlacement| {
        let v = stone.positions[i as usize];
        DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])) * s.size_mm
            + s.centre_tire_mm()
    };
    stones
        .iter()
        .flat_map(|s| {
            stone
                .indices
                .chunks_exact(3)
                .map(move |t| [p(t[0], s), p(t[1], s), p(t[2], s)])
        })
        .collect()
}

/// The scene and truth model of one sequence.
#[derive(Debug, Clone)]
pub struct SceneModel {
    params: SequenceParams,
    geom: TireGeometry,
    camera: Camera,
    wheel_centre: DVec3,
    start_angle: f64,
    theta_graze: f64,
    /// Time between the starts of trigger windows, s (`motion.twi_windows`).
    window_period_s: f64,
    vibration: VibrationSignal,
    stones: Vec<StonePlacement>,
    /// The stones' triangles in the tire frame (for the perceived outline).
    stone_tris: Vec<[DVec3; 3]>,
    blobs: Vec<BlobPlacement>,
}

impl SceneModel {
    /// Builds the geometry, camera and motion of a sequence.
    pub fn new(params: &SequenceParams) -> Result<Self, SimError> {
        let spec = TireSpec::parse(&params.tire_size)?;
        let geom = TireGeometry::new(spec, params.tread.clone())?;
        let c = &params.camera;
        let intr =
            Intrinsics::from_hfov(c.width, c.height, c.hfov_deg, c.dist).ok_or_else(|| {
                SimError::Geometry {
                    key: "camera.hfov_deg".into(),
                    message: format!(
                        "{} with {}×{} px is not a valid camera",
                        c.hfov_deg, c.width, c.height
                    ),
                }
            })?;
        if c.groove >= geom.grooves().len() {
            return Err(SimError::Geometry {
                key: "camera.groove".into(),
                message: format!(
                    "{} but the tire has {} grooves",
                    c.groove,
                    geom.grooves().len()
                ),
            });
        }
        let r = geom.max_radius_mm();
        let wheel_centre = DVec3::new(0.0, 0.0, r);
        let gp = truth::grazing_point(&geom, c.groove, wheel_centre);
        let tilt = Tilt {
            pitch: c.tilt_deg.pitch.to_radians(),
            yaw: c.tilt_deg.yaw.to_radians(),
            roll: c.tilt_deg.roll.to_radians(),
        };
        let camera = Camera::look_down(intr, gp + DVec3::new(0.0, 0.0, c.height_mm), tilt);
        let m = &params.motion;
        let twi = geom
            .groove_twis(c.groove)
            .nth(m.passing_twi)
            .copied()
            .ok_or_else(|| SimError::Geometry {
                key: "motion.passing_twi".into(),
                message: format!(
                    "{} but the groove has {} TWIs",
                    m.passing_twi, geom.params.twi.count
                ),
            })?;
        // 2-D tangent point on the floor raised by the TWI's height.
        let (cx, cz) = (gp.x - wheel_centre.x, c.height_mm);
        let rho = geom.grooves()[c.groove].floor_radius_mm + twi.height_mm;
        let theta_graze = cz.atan2(cx) - (rho / cx.hypot(cz)).min(1.0).acos();
        let t_pass = m.twi_pass_at * m.window_frames().saturating_sub(1) as f64 / m.fps;
        // Trigger windows: one TWI spacing of arc between window starts.
        let window_period_s = TAU / f64::from(geom.params.twi.count) * r / m.speed_mm_s(0.0);
        if m.twi_windows > 0 && window_period_s <= m.duration_s() {
            return Err(SimError::Geometry {
                key: "motion.twi_windows".into(),
                message: format!(
                    "windows of {} frames ({:.2} s) overlap: TWIs pass every {window_period_s:.2} s",
                    m.window_frames(),
                    m.duration_s()
                ),
            });
        }
        let start_angle = twi.angle_rad - theta_graze - m.travelled_mm(t_pass) / r;
        let fx = &params.effects;
        let vibration = VibrationSignal::new(&fx.vibration, params.seed)?;
        let mut model = Self {
            params: params.clone(),
            geom,
            camera,
            wheel_centre,
            start_angle,
            theta_graze,
            window_period_s,
            vibration,
            stones: Vec::new(),
            stone_tris: Vec::new(),
            blobs: Vec::new(),
        };
        if fx.stones.count > 0 {
            let g = &model.geom.grooves()[c.groove];
            let spec = effects::dirt::GrooveSpec {
                centre_y_mm: g.centre_mm,
                width_mm: 2.0 * g.floor_half_mm,
                floor_radius_mm: g.floor_radius_mm,
            };
            // Tire angles ψ = α + θ at the grazing line; dirt's angle is −ψ.
            let psi0 = model.angle_at(0.0) + theta_graze;
            let psi1 = model.angle_at(model.last_frame_s()) + theta_graze;
            let margin = VISIBLE_MARGIN_MM / r;
            model.stones = effects::dirt::place_stones(
                &fx.stones,
                &spec,
                (-psi1 - margin, -psi0 + margin),
                (-psi1, -psi0),
                params.seed,
            )?;
            if let Some(stone) = model.stone_asset()? {
                model.stone_tris = stone_triangles(&model.stones, &stone);
            }
        }
        // Fills and blobs use tire-frame ψ directly.
        let psi0 = model.angle_at(0.0) + theta_graze;
        let psi1 = model.angle_at(model.last_frame_s()) + theta_graze;
        let margin = VISIBLE_MARGIN_MM / r;
        let visible = (psi0 - margin, psi1 + margin);
        if fx.fill.stretches > 0 {
            let fills = effects::dirt::place_fills(&fx.fill, visible, (psi0, psi1), params.seed)?
                .into_iter()
                .map(|f| GrooveFill {
                    groove: c.groove,
                    angle_rad: f.angle_rad,
                    length_mm: f.length_mm,
                    ramp_mm: f.ramp_mm,
                    height_mm: f.height_mm,
                })
                .collect();
            model.geom = model.geom.clone().with_fills(fills)?;
        }
        if fx.tread_debris.count > 0 {
            let geom = &model.geom;
            let gs = geom.grooves();
            let g = &gs[c.groove];
            let half = 0.5 * geom.params.tread_width_mm;
            let ribs = effects::dirt::RibSpan {
                left_mm: (
                    c.groove
                        .checked_sub(1)
                        .map_or(-half, |i| gs[i].wall_tops_mm[1]),
                    g.wall_tops_mm[0],
                ),
                right_mm: (
                    g.wall_tops_mm[1],
                    gs.get(c.groove + 1).map_or(half, |n| n.wall_tops_mm[0]),
                ),
            };
            model.blobs = effects::dirt::place_tread_debris(
                &fx.tread_debris,
                &ribs,
                &|y| geom.surface_radius(y),
                visible,
                (psi0, psi1),
                params.seed,
            )?;
        }
        Ok(model)
    }

    /// The blobs on the tread bar beside the centred groove (tire frame).
    pub fn tread_debris(&self) -> &[BlobPlacement] {
        &self.blobs
    }

    /// Bumps the blobs put on the tread bar's outline in a pose (blobs
    /// within reach of the grazing line only: farther ones cannot stick out
    /// beyond the silhouette).
    fn debris_bumps(&self, pose: &Pose, tread_v_px: f64) -> Result<Vec<DebrisBump>, SimError> {
        let r = self.geom.max_radius_mm();
        let psi_graze = pose.wheel_angle + self.theta_graze;
        let rot = pose.tire_to_world();
        let mut bumps = Vec::new();
        for (i, b) in self.blobs.iter().enumerate() {
            // A blob protruding p = size beyond the surface clears the
            // silhouette only within √(2·R·p) of the grazing point.
            let reach_mm = (2.0 * r * b.size_mm).sqrt() + b.size_mm + DEBRIS_NEAR_GRAZING_MM;
            if wrap_angle(b.angle_rad - psi_graze).abs() * b.radius_mm > reach_mm {
                continue;
            }
            let sphere = Sphere {
                centre: pose.wheel_centre + rot * b.centre_tire_mm(),
                radius_mm: 0.5 * b.size_mm,
            };
            if let Some(bump) = truth::blob_bump(&self.geom, pose, i, &sphere, tread_v_px)? {
                bumps.push(bump);
            }
        }
        Ok(bumps)
    }

    /// The stones in the centred groove (tire frame).
    pub fn stones(&self) -> &[StonePlacement] {
        &self.stones
    }

    /// Wheel angle α at time `t_s` (continuous; sub-frames), radians.
    pub fn angle_at(&self, t_s: f64) -> f64 {
        self.start_angle + self.params.motion.travelled_mm(t_s) / self.geom.max_radius_mm()
    }

    /// The vibration offset at time `t_s`.
    pub fn vibration_at(&self, t_s: f64) -> Vibration {
        self.vibration.offset(t_s)
    }

    /// A stone within [`DEBRIS_NEAR_GRAZING_MM`] of the grazing line at
    /// wheel angle `alpha`.
    fn debris_near_grazing(&self, alpha: f64) -> bool {
        let psi_graze = alpha + self.theta_graze;
        self.stones.iter().any(|s| {
            let d = (-s.angle_rad - psi_graze).rem_euclid(TAU);
            let d = d.min(TAU - d);
            d * s.radius_mm <= 0.5 * s.size_mm + DEBRIS_NEAR_GRAZING_MM
        })
    }

    /// The resolved parameters.
    pub fn params(&self) -> &SequenceParams {
        &self.params
    }

    /// The tire geometry.
    pub fn geometry(&self) -> &TireGeometry {
        &self.geom
    }

    /// The camera without vibration.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Frames in the sequence.
    pub fn frame_count(&self) -> usize {
        self.params.motion.frames
    }

    /// The tire mesh (tire frame), without stones.
    pub fn tire_mesh(&self) -> Mesh {
        self.geom.mesh()
    }

    /// The tire mesh with the stones in its groove (tire frame): copies of
    /// `stone` (unit size, centred at the origin) scaled to each stone's
    /// size and placed at its centre.
    pub fn tire_mesh_with_stones(&self, stone: &Mesh) -> Mesh {
        let mut mesh = self.tire_mesh();
        for s in &self.stones {
            let c = s.centre_tire_mm();
            let base = mesh.positions.len() as u32;
            for (p, n) in stone.positions.iter().zip(&stone.normals) {
                let q =
                    DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * s.size_mm + c;
                mesh.positions.push(q.as_vec3().to_array());
                mesh.normals.push(*n);
                mesh.materials.push(MaterialId::Debris as u8);
            }
            mesh.indices.extend(stone.indices.iter().map(|i| base + i));
        }
        mesh
    }

    /// Appends the tread-bar blobs to a tire mesh (tire frame) as UV spheres
    /// of [`SPHERE_RINGS`] × [`SPHERE_SEGMENTS`], vertices on the sphere.
    fn add_blobs(&self, mesh: &mut Mesh) {
        for b in &self.blobs {
            append_sphere(
                mesh,
                b.centre_tire_mm(),
                0.5 * b.size_mm,
                MaterialId::Debris,
            );
        }
    }

    /// The stone mesh from the assets folder, when the sequence has stones.
    pub fn stone_asset(&self) -> Result<Option<Mesh>, SimError> {
        if self.stones.is_empty() {
            return Ok(None);
        }
        let path = assets::assets_dir().join(STONES_FILE);
        Ok(Some(assets::load_obj(&path, MaterialId::Debris)?))
    }

    /// Everything fixed over the sequence; the renderer supplies the road
    /// texture and the static meshes (wheel arch, …).
    pub fn sequence_scene(
        &self,
        road: RoadTexture,
        static_meshes: Vec<Mesh>,
    ) -> Result<SequenceScene, SimError> {
        let mut tire = match self.stone_asset()? {
            Some(stone) => self.tire_mesh_with_stones(&stone),
            None => self.tire_mesh(),
        };
        self.add_blobs(&mut tire);
        let mut albedo = albedo_table();
        albedo[MaterialId::Fill as usize] = self.params.effects.fill.albedo_linear();
        let dust = &self.params.effects.dust;
        if dust.coverage > 0.0 {
            let c = dust.coverage as f32;
            for m in [MaterialId::Tread, MaterialId::Groove, MaterialId::Twi] {
                let a = &mut albedo[m as usize];
                for (v, d) in a.iter_mut().zip(dust.dust_albedo_linear) {
                    *v = (1.0 - c) * *v + c * d;
                }
            }
        }
        Ok(SequenceScene {
            tire,
            static_meshes,
            road,
            albedo,
        })
    }

    /// Time of frame `i`, s: `i / fps`, or with trigger windows
    /// (`motion.twi_windows`) the window's start plus the frame's place in it.
    pub fn time_s(&self, i: usize) -> f64 {
        let m = &self.params.motion;
        match self.trigger_window(i) {
            Some(w) => w as f64 * self.window_period_s + (i % m.window_frames()) as f64 / m.fps,
            None => i as f64 / m.fps,
        }
    }

    /// The trigger window of frame `i`; `None` without windows.
    pub fn trigger_window(&self, i: usize) -> Option<usize> {
        let m = &self.params.motion;
        (m.twi_windows > 0).then(|| i / m.window_frames())
    }

    /// Time of the last frame, s.
    fn last_frame_s(&self) -> f64 {
        self.time_s(self.frame_count().saturating_sub(1))
    }

    /// Wheel angle α of frame `i`, radians.
    pub fn wheel_angle(&self, i: usize) -> f64 {
        self.angle_at(self.time_s(i))
    }

    fn light(&self) -> Light {
        let l = &self.params.light;
        let (el, az) = (
            l.sun_elevation_deg.to_radians(),
            l.sun_azimuth_deg.to_radians(),
        );
        Light {
            sun_dir: DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()),
            sun_intensity: l.sun_intensity,
            ambient: l.ambient,
            exposure: l.exposure,
            illuminator: l.illuminator,
        }
    }

    /// The renderer's view of frame `i` (no truth solve).
    pub fn frame_scene(&self, i: usize) -> Result<FrameScene, SimError> {
        let count = self.frame_count();
        if i >= count {
            return Err(SimError::IndexOutOfRange {
                what: "frame",
                index: i,
                count,
            });
        }
        Ok(self.scene_at(self.time_s(i), &Vibration::default()))
    }

    /// The renderer's view at any time `t_s` (sub-frames) with the camera
    /// moved by `vib`.
    pub fn scene_at(&self, t_s: f64, vib: &Vibration) -> FrameScene {
        let travelled = self.params.motion.travelled_mm(t_s);
        let steer = self.steer_rad();
        let road_offset = match self.params.motion.mode {
            MotionMode::TurnInPlace => DVec2::ZERO,
            MotionMode::Roll if steer == 0.0 => DVec2::new(-travelled, 0.0),
            // The road slides under the wheel along its heading.
            MotionMode::Roll => -travelled * DVec2::new(steer.cos(), steer.sin()),
        };
        let camera = if *vib == Vibration::default() {
            self.camera
        } else {
            self.vibrated_camera(vib)
        };
        FrameScene {
            camera,
            wheel_centre: self.wheel_centre,
            wheel_angle: self.angle_at(t_s),
            steer_rad: steer,
            road_offset,
            light: self.light(),
        }
    }

    /// The wheel's steering angle, radians (`motion.steer_deg`).
    pub fn steer_rad(&self) -> f64 {
        self.params.motion.steer_deg.to_radians()
    }

    /// The renderer's view of a sub-frame at `t_s` with the vibration
    /// sampled at the same time.
    pub fn subframe_scene(&self, t_s: f64) -> FrameScene {
        self.scene_at(t_s, &self.vibration_at(t_s))
    }

    /// Frame `i`: the renderer's scene and the analytic truth.
    pub fn frame(&self, i: usize) -> Result<(FrameScene, FrameTruth), SimError> {
        self.frame_with_vibration(i, self.vibration_at(self.time_s(i)))
    }

    /// The camera moved by a vibration offset (in the camera's own axes).
    pub fn vibrated_camera(&self, vib: &Vibration) -> Camera {
        vib.apply_to_camera(&self.camera)
    }

    /// Frame `i` with the camera displaced by `vib` (the vibration effect
    /// samples it; the truth is solved for the displaced camera and records
    /// the offsets).
    pub fn frame_with_vibration(
        &self,
        i: usize,
        vib: Vibration,
    ) -> Result<(FrameScene, FrameTruth), SimError> {
        let mut fs = self.frame_scene(i)?;
        if vib != Vibration::default() {
            fs.camera = self.vibrated_camera(&vib);
        }
        let groove = self.params.camera.groove;
        let pose = Pose {
            camera: fs.camera,
            wheel_centre: fs.wheel_centre,
            wheel_angle: fs.wheel_angle,
            steer_rad: fs.steer_rad,
        };
        let o = outlines(&self.geom, groove, &pose)?;
        let raise = o.twi_raise_px();
        let scanned = truth::perceived_floor_v(&self.geom, groove, &pose, &o)?;
        // Differences below the bisection noise are no occlusion: then the
        // perceived outline is the true one, exactly.
        let (mut perceived_floor, fill_raise) = if o.floor_v_px - scanned > truth::RAISE_NOISE_PX {
            (scanned, o.floor_v_px - scanned)
        } else {
            (o.floor_v_px, 0.0)
        };
        // A stone seen between the tread and the floor line raises the
        // perceived floor to its own outline.
        let stone_v = truth::stone_floor_v(
            &self.stone_tris,
            &pose,
            o.u_px,
            o.tread_v_px,
            perceived_floor,
        );
        let stone_raise = stone_v.map_or(0.0, |v| (perceived_floor - v).abs());
        if let Some(v) = stone_v.filter(|_| stone_raise > truth::RAISE_NOISE_PX) {
            perceived_floor = v;
        }
        let bumps = self.debris_bumps(&pose, o.tread_v_px)?;
        let t = FrameTruth {
            index: i,
            time_s: self.time_s(i),
            trigger_window: self.trigger_window(i),
            wheel_angle_deg: fs.wheel_angle.to_degrees(),
            wheel_centre_mm: fs.wheel_centre.to_array(),
            road_offset_mm: fs.road_offset.to_array(),
            camera: CameraLabel::from_camera(&fs.camera),
            vibration: vib,
            light: self.params.light,
            surface: self.params.surface,
            tread_line_px: [o.u_px, o.tread_v_px],
            floor_line_px: [o.u_px, o.floor_v_px],
            dp_px: o.dp_px(),
            twi_raise_px: raise,
            perceived_floor_line_px: Some([o.u_px, perceived_floor]),
            perceived_dp_px: Some(perceived_floor - o.tread_v_px),
            fill_raise_px: fill_raise,
            twi_world_deg: truth::twi_world_deg(&self.geom, groove, fs.wheel_angle),
            flags: FrameFlags {
                twi_in_view: raise > TWI_IN_VIEW_PX,
                debris_in_view: self.debris_near_grazing(fs.wheel_angle)
                    || stone_raise > TWI_IN_VIEW_PX,
                soiling: self.params.effects.soiling.spots > 0
                    || self.params.effects.soiling.film_fraction > 0.0,
                steer_deg: self.params.motion.steer_deg,
                fill_in_view: fill_raise > TWI_IN_VIEW_PX,
                tread_debris_in_view: !bumps.is_empty(),
            },
            tread_debris_px: bumps,
        };
        Ok((fs, t))
    }

    /// `truth.json`: tire geometry, grooves and TWIs, and the perspective
    /// error of the paper's formula for this camera (between two TWIs).
    pub fn sequence_truth(&self) -> Result<SequenceTruth, SimError> {
        let groove = self.params.camera.groove;
        let (tire, grooves) = truth::tire_truth(&self.geom);
        let half_spacing = 0.5 * TAU / f64::from(self.geom.params.twi.count);
        let pose = Pose {
            camera: self.camera,
            wheel_centre: self.wheel_centre,
            wheel_angle: self.start_angle + half_spacing,
            steer_rad: self.steer_rad(),
        };
        let perspective = truth::perspective(
            &self.geom,
            groove,
            &pose,
            self.geom.params.twi.nominal_height_mm,
        )?;
        Ok(SequenceTruth {
            sequence: self.params.index,
            seed: self.params.seed,
            tire,
            wheel_centre_mm: self.wheel_centre.to_array(),
            centred_groove: groove,
            depth_mm: self.geom.groove_depth_mm(groove),
            grooves,
            perspective,
            fills: self.geom.fills().to_vec(),
            tread_debris: self.blobs.clone(),
            calibration_error: Some(self.calibration().1),
            params: self.params.clone(),
        })
    }

    /// `calibration.json` and its error (seeded by the sequence seed; see
    /// [`crate::calibration`]).
    pub fn calibration(
        &self,
    ) -> (
        crate::calibration::CalibrationFile,
        crate::calibration::CalibrationError,
    ) {
        crate::calibration::calibrate(
            &self.camera.intrinsics,
            &self.params.tire_size,
            self.params.seed,
        )
    }
}

#[cfg(test)]
mod tests;
