//! Analytic ground truth: the tire's outline in the image, solved from the
//! geometry and the camera, never from images and never through the paper's
//! linear formula.
//!
//! # Outlines
//! For a frame (camera with tilts and distortion, wheel centre, wheel angle,
//! steer) the truth column is the image column `u` of the centred groove's
//! grazing point (world point at the groove centre's y, tread-surface radius
//! ahead of the wheel centre, at its height; turned about the vertical
//! through the wheel centre by the steer). The solver works in the tire
//! frame (world → tire `(R_z(δ)·R_y(α))ᵀ`), so a steered wheel's outlines are
//! as exact as a straight one's. Along that pixel column (in distorted
//! pixel space, so distortion is exact) every pixel `v` has a ray; the
//! outline of a surface is the `v` where the ray family turns from missing
//! the surface to hitting it: the ray that grazes it.
//!
//! A ray misses when its clearance `g = min_s (ρ(s) − r(ψ(s), y(s)))` is
//! positive, with `ρ` the distance from the wheel axis and `r` the surface's
//! radius function in the tire frame. The inner minimum samples the ray
//! every [`RAY_STEP_MM`] where it passes within the tire's largest radius,
//! then refines the best sample by golden-section search (the TWI ramps make
//! `g` non-convex along the ray, so a pure local search is not enough). The
//! outer solve brackets the sign change and bisects on `v` to
//! [`V_TOLERANCE_PX`].
//!
//! - **tread line**: outline of the crown surface `r = surface(y)` continued
//!   across the groove (the tread bar's line in the paper's Figure 2);
//! - **floor line**: outline of the full tread radius function with TWIs
//!   (what the image shows at that column: the groove floor, a TWI, or a wall
//!   where tilts carry the column there); scanned from the tread line in
//!   [`SCAN_STEP_PX`] steps because a TWI can make the hit set non-monotone;
//! - `dp_px` = floor line − tread line (v, pixels, positive);
//! - `twi_raise_px` = floor line without TWIs − floor line with them.
//!
//! # Perceived outlines (snow, mud, debris)
//! What a perfect edge detector sees where something that is not rubber
//! occludes the outline, beside the true (rubber) values above, from the
//! same solver:
//! - **perceived floor line** ([`perceived_floor_v`]): outline of the
//!   visible surface ([`TireGeometry::visible_radius`]: the rubber with the
//!   groove's snow or mud on top) at the truth column, scanned like the
//!   floor line; `perceived_dp_px` = perceived floor − tread line,
//!   `fill_raise_px` = floor line − perceived floor line (0 where no fill
//!   reaches the rays);
//! - **tread-bar bumps** ([`blob_bump`]): a blob (sphere) stuck on a rib
//!   near the grazing line raises the tread bar's outline at its own column
//!   (the column of its centre's projection): the outline of the union of
//!   crown and sphere is the first hit from the road side, i.e.
//!   `min(v_crown, v_sphere)`, and the bump is `v_crown − v_sphere` when
//!   positive. The sphere's first hit is bisected on the exact ray–sphere
//!   distance. Blobs lie wholly on the ribs, so they never reach the truth
//!   column (the groove centre) and leave the tread and floor lines there
//!   unchanged.
//!
//! # Perspective
//! The paper's estimate from perfect pixels `d̂ = 1.6·dp/(dp − dp_TWI)`
//! over-reads because the grazing ray to the floor touches it lower down
//! than the ray to the tread. [`perspective`] computes it from this solver
//! (`dp_TWI` from the floor raised by the nominal TWI height, i.e. a TWI
//! plateau at the grazing point) and [`tangent_estimate_2d`] in closed form
//! for a cylinder; DESIGN.md's figures are reproduced by a test.

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::SimError;
use crate::scenario::{LightParams, SequenceParams, Surface};
use crate::tire::{TireGeometry, TireSpec, TwiMode, wrap_angle};

/// Sampling step of the inner minimisation along a ray, mm: well below the
/// shortest raised feature (a TWI plateau, ≥ 2 mm), so the coarse minimum is
/// in the right basin.
pub const RAY_STEP_MM: f64 = 0.1;
/// Golden-section iterations refining the coarse minimum (bracket 0.2 mm →
/// 0.2·0.618⁴⁰ ≈ 1e-9 mm).
const GOLDEN_ITERATIONS: usize = 40;
/// Bisection tolerance on the outline's row, px.
pub const V_TOLERANCE_PX: f64 = 1e-7;
/// Differences of two outlines below this are bisection noise, px (ten
/// times [`V_TOLERANCE_PX`]).
pub const RAISE_NOISE_PX: f64 = 10.0 * V_TOLERANCE_PX;
/// Step of the scan for the first hit when TWIs are on, px.
pub const SCAN_STEP_PX: f64 = 0.25;
/// A TWI raising the floor outline by more than this counts as in view, px.
pub const TWI_IN_VIEW_PX: f64 = 1e-3;
/// Largest bracket search distance from the first guess, px.
const BRACKET_MAX_PX: f64 = 1e5;

/// Which surface an outline is of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutlineSurface {
    /// The crown surface continued across the grooves.
    Crown,
    /// The full tread radius function (rubber).
    Tread(TwiMode),
    /// The visible surface: the rubber with snow or mud in the grooves.
    Visible(TwiMode),
}

/// Where the tire is in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// The camera.
    pub camera: Camera,
    /// Wheel centre, world (vehicle) frame, mm.
    pub wheel_centre: DVec3,
    /// Wheel angle α, radians (tire frame = `DMat3::from_rotation_y(α)`).
    pub wheel_angle: f64,
    /// Steering δ about the vertical through the wheel centre, radians
    /// (world = centre + `R_z(δ)·R_y(α)`·tire point; see
    /// [`crate::scene::FrameScene::steer_rad`]).
    pub steer_rad: f64,
}

impl Pose {
    /// Tire frame → world rotation `R_z(δ)·R_y(α)`.
    pub fn tire_to_world(&self) -> DMat3 {
        DMat3::from_rotation_z(self.steer_rad) * DMat3::from_rotation_y(self.wheel_angle)
    }

    fn world_to_tire(&self) -> DMat3 {
        self.tire_to_world().transpose()
    }
}

/// Exact outline solver over a tire geometry.
#[derive(Debug, Clone, Copy)]
pub struct OutlineSolver<'a> {
    geom: &'a TireGeometry,
}

impl<'a> OutlineSolver<'a> {
    /// A solver for `geom`.
    pub fn new(geom: &'a TireGeometry) -> Self {
        Self { geom }
    }

    fn radius(&self, surf: OutlineSurface, psi: f64, y: f64) -> f64 {
        match surf {
            OutlineSurface::Crown => self.geom.surface_radius(y),
            OutlineSurface::Tread(m) => self.geom.tread_radius(psi, y, m).0,
            OutlineSurface::Visible(m) => self.geom.visible_radius(psi, y, m).0,
        }
    }

    /// Clearance of a world ray (origin, unit direction) from the surface:
    /// `min_s ρ(s) − r(ψ(s), y(s))` over `s ≥ 0`, mm. Positive: the ray
    /// misses.
    pub fn clearance(&self, pose: &Pose, surf: OutlineSurface, origin: DVec3, dir: DVec3) -> f64 {
        self.clearance_impl(pose, surf, origin, dir, false)
    }

    /// [`Self::clearance`]; with `stop_at_hit` it returns the first negative
    /// sample instead of the minimum (the sign is all the outline solves need,
    /// and sampling outward from the ray's closest approach to the axis finds
    /// a hit in a few samples).
    fn clearance_impl(
        &self,
        pose: &Pose,
        surf: OutlineSurface,
        origin: DVec3,
        dir: DVec3,
        stop_at_hit: bool,
    ) -> f64 {
        let m = pose.world_to_tire();
        let o = m * (origin - pose.wheel_centre);
        let d = m * dir;
        let k = d.x * d.x + d.z * d.z;
        let r_max = self.geom.max_radius_mm();
        if k < 1e-18 {
            return o.x.hypot(o.z) - r_max;
        }
        let s0 = -(o.x * d.x + o.z * d.z) / k;
        let rho0 = (o.x + s0 * d.x).hypot(o.z + s0 * d.z);
        if rho0 >= r_max {
            return rho0 - r_max + 1.0;
        }
        let half = ((r_max * r_max - rho0 * rho0) / k).sqrt();
        let (lo, hi) = ((s0 - half).max(0.0), s0 + half);
        if hi <= lo {
            return 1.0;
        }
        let f = |s: f64| {
            let p = o + s * d;
            p.x.hypot(p.z) - self.radius(surf, p.z.atan2(p.x), p.y)
        };
        let n = ((hi - lo) / RAY_STEP_MM).ceil().max(2.0) as usize;
        let step = (hi - lo) / n as f64;
        let (mut best_i, mut best) = (0, f64::INFINITY);
        // Outward from the sample nearest the closest approach.
        let i0 = (((s0 - lo) / step).round().max(0.0) as usize).min(n);
        for j in 0..=n {
            for i in [
                i0.checked_add(j),
                if j > 0 { i0.checked_sub(j) } else { None },
            ]
            .into_iter()
            .flatten()
            .filter(|&i| i <= n)
            {
                let g = f(lo + step * i as f64);
                if g < best {
                    best = g;
                    best_i = i;
                    if stop_at_hit && g < 0.0 {
                        return g;
                    }
                }
            }
            if j > i0 && i0 + j > n {
                break;
            }
        }
        // Golden-section refinement in the neighbouring intervals.
        let (mut a, mut b) = (
            lo + step * best_i.saturating_sub(1) as f64,
            lo + step * (best_i + 1).min(n) as f64,
        );
        let phi = 0.5 * (5.0_f64.sqrt() - 1.0);
        let (mut c, mut e) = (b - phi * (b - a), a + phi * (b - a));
        let (mut fc, mut fe) = (f(c), f(e));
        for _ in 0..GOLDEN_ITERATIONS {
            if fc < fe {
                b = e;
                e = c;
                fe = fc;
                c = b - phi * (b - a);
                fc = f(c);
            } else {
                a = c;
                c = e;
                fc = fe;
                e = a + phi * (b - a);
                fe = f(e);
            }
        }
        best.min(fc).min(fe)
    }

    /// Clearance of the ray through pixel (u, v).
    pub fn pixel_clearance(&self, pose: &Pose, surf: OutlineSurface, u: f64, v: f64) -> f64 {
        let dir = pose.camera.ray_world(DVec2::new(u, v));
        self.clearance(pose, surf, pose.camera.centre_world(), dir)
    }

    /// Whether the ray through pixel (u, v) misses the surface.
    fn pixel_misses(&self, pose: &Pose, surf: OutlineSurface, u: f64, v: f64) -> bool {
        let dir = pose.camera.ray_world(DVec2::new(u, v));
        self.clearance_impl(pose, surf, pose.camera.centre_world(), dir, true) > 0.0
    }

    fn bisect(
        &self,
        pose: &Pose,
        surf: OutlineSurface,
        u: f64,
        mut miss: f64,
        mut hit: f64,
    ) -> f64 {
        while (hit - miss).abs() > V_TOLERANCE_PX {
            let mid = 0.5 * (miss + hit);
            if self.pixel_misses(pose, surf, u, mid) {
                miss = mid
            } else {
                hit = mid
            }
        }
        0.5 * (miss + hit)
    }

    /// Outline row of a surface whose hit set along the column is an
    /// interval (crown, TWIs off), searched outward from `v_guess`.
    pub fn outline_v(
        &self,
        pose: &Pose,
        surf: OutlineSurface,
        u: f64,
        v_guess: f64,
    ) -> Result<f64, SimError> {
        let miss0 = self.pixel_misses(pose, surf, u, v_guess);
        let mut step = 1.0;
        // Rays towards the tire (larger v in the look-down pose) hit.
        let dir = if miss0 { 1.0 } else { -1.0 };
        let mut prev = v_guess;
        while step < BRACKET_MAX_PX {
            let v = v_guess + dir * step;
            if self.pixel_misses(pose, surf, u, v) != miss0 {
                let (miss, hit) = if miss0 { (prev, v) } else { (v, prev) };
                return Ok(self.bisect(pose, surf, u, miss, hit));
            }
            prev = v;
            step *= 2.0;
        }
        Err(SimError::NoOutline(format!(
            "column u = {u:.2} px never grazes the {surf:?} surface"
        )))
    }

    /// First hit scanning from `v_miss` towards `v_hit` in
    /// [`SCAN_STEP_PX`] steps, then bisection: the outline for surfaces whose
    /// hit set may not be an interval (TWIs on).
    pub fn outline_scan(
        &self,
        pose: &Pose,
        surf: OutlineSurface,
        u: f64,
        v_miss: f64,
        v_hit: f64,
    ) -> Result<f64, SimError> {
        let span = v_hit - v_miss;
        let n = (span.abs() / SCAN_STEP_PX).ceil().max(1.0) as usize;
        let mut prev = v_miss;
        if !self.pixel_misses(pose, surf, u, v_miss) {
            return Err(SimError::NoOutline(format!(
                "scan start v = {v_miss:.2} px already hits the surface"
            )));
        }
        for i in 1..=n {
            let v = v_miss + span * i as f64 / n as f64;
            if !self.pixel_misses(pose, surf, u, v) {
                return Ok(self.bisect(pose, surf, u, prev, v));
            }
            prev = v;
        }
        Err(SimError::NoOutline(format!(
            "no hit between v = {v_miss:.2} and {v_hit:.2} px"
        )))
    }
}

/// Camera as OpenCV stores it, for `frames.jsonl`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraLabel {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// 3×3 camera matrix, row-major.
    #[serde(rename = "K")]
    pub k: [[f64; 3]; 3],
    /// `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
    /// World-to-camera rotation, row-major.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// World-to-camera translation, mm.
    pub t: [f64; 3],
}

impl CameraLabel {
    /// From a camera.
    pub fn from_camera(c: &Camera) -> Self {
        Self {
            width: c.intrinsics.width,
            height: c.intrinsics.height,
            k: c.intrinsics.k_matrix(),
            dist: c.intrinsics.dist,
            r: c.r.transpose().to_cols_array_2d(),
            t: c.t.to_array(),
        }
    }
}

/// Camera–tire relative motion applied in this frame (the vibration effect's
/// vibration): the offset of the camera in its own (untilted) axes, see
/// [`crate::effects::vibration::VibrationOffset`]; zeros without vibration.
pub type Vibration = crate::effects::vibration::VibrationOffset;

/// Per-frame flags.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameFlags {
    /// A TWI of the centred groove raises the floor outline at the truth
    /// column (`twi_raise_px` > [`TWI_IN_VIEW_PX`]).
    pub twi_in_view: bool,
    /// A stone lies near the grazing line of the centred groove.
    pub debris_in_view: bool,
    /// The lens is soiled (spots or a veiling film).
    pub soiling: bool,
    /// Steering angle of the frame, degrees; non-zero means the paper's
    /// measurement does not apply.
    #[serde(default)]
    pub steer_deg: f64,
    /// Snow or mud in the centred groove raises the visible floor outline at
    /// the truth column (`fill_raise_px` > [`TWI_IN_VIEW_PX`]).
    #[serde(default)]
    pub fill_in_view: bool,
    /// A blob on the tread bar puts a bump on its outline
    /// (`tread_debris_px` not empty).
    #[serde(default)]
    pub tread_debris_in_view: bool,
}

/// A bump on the tread bar's outline from a blob stuck on a rib.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DebrisBump {
    /// Index of the blob in `truth.json`'s `tread_debris`.
    pub blob: usize,
    /// Column of the blob centre's projection, px.
    pub u_px: f64,
    /// Row of the perceived (bumped) outline at that column, px.
    pub v_px: f64,
    /// How far the blob moves the outline towards the road there, px.
    pub raise_px: f64,
    /// Half the blob's projected width, px (the bump spans about
    /// `u_px ± half_width_px`).
    pub half_width_px: f64,
}

/// One line of `frames.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Frame index in the sequence.
    pub index: usize,
    /// Time since the first frame, s.
    pub time_s: f64,
    /// The trigger window of the frame with `motion.twi_windows` (frames of
    /// one window are consecutive at the frame rate; windows lie one TWI
    /// spacing apart); absent for a continuous run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger_window: Option<usize>,
    /// Wheel angle α, degrees.
    pub wheel_angle_deg: f64,
    /// Wheel centre, world frame, mm.
    pub wheel_centre_mm: [f64; 3],
    /// Road texture offset (x, y), mm.
    pub road_offset_mm: [f64; 2],
    /// The camera of this frame (vibration included).
    pub camera: CameraLabel,
    /// Vibration offsets applied.
    pub vibration: Vibration,
    /// Light.
    pub light: LightParams,
    /// Road surface.
    pub surface: Surface,
    /// Tread-surface outline at the truth column, (u, v) px, distorted.
    pub tread_line_px: [f64; 2],
    /// Groove-floor outline at the truth column, (u, v) px, distorted.
    pub floor_line_px: [f64; 2],
    /// `floor v − tread v`, px.
    pub dp_px: f64,
    /// How far TWIs raise the floor outline in this frame, px (0 when none).
    pub twi_raise_px: f64,
    /// Perceived groove-floor outline at the truth column (snow or mud on
    /// the floor; equal to `floor_line_px` when none reaches the rays), px.
    /// `None` only in datasets written without perceived outlines.
    #[serde(default)]
    pub perceived_floor_line_px: Option<[f64; 2]>,
    /// `perceived floor v − tread v`, px: what a perfect edge detector
    /// measures (equal to `dp_px` when nothing occludes).
    #[serde(default)]
    pub perceived_dp_px: Option<f64>,
    /// How far snow or mud raises the floor outline, px (0 when none).
    #[serde(default)]
    pub fill_raise_px: f64,
    /// Bumps that blobs on the tread bar put on its outline.
    #[serde(default)]
    pub tread_debris_px: Vec<DebrisBump>,
    /// World angles θ of the centred groove's TWI centres, degrees in
    /// (−180, 180] (0 = front at wheel-centre height, +90 = top).
    pub twi_world_deg: Vec<f64>,
    /// Flags.
    pub flags: FrameFlags,
}

/// The outlines of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outlines {
    /// Truth column, px.
    pub u_px: f64,
    /// Tread line row, px.
    pub tread_v_px: f64,
    /// Floor line row with TWIs, px.
    pub floor_v_px: f64,
    /// Floor line row without TWIs, px.
    pub bare_floor_v_px: f64,
}

impl Outlines {
    /// `floor − tread`, px.
    pub fn dp_px(&self) -> f64 {
        self.floor_v_px - self.tread_v_px
    }

    /// TWI raise of the floor line, px (solver noise below
    /// [`RAISE_NOISE_PX`] → 0).
    pub fn twi_raise_px(&self) -> f64 {
        let raise = self.bare_floor_v_px - self.floor_v_px;
        if raise > RAISE_NOISE_PX { raise } else { 0.0 }
    }
}

/// World grazing point of a groove's tread surface for a wheel centre.
pub fn grazing_point(geom: &TireGeometry, groove: usize, wheel_centre: DVec3) -> DVec3 {
    let y = geom.grooves()[groove].centre_mm;
    wheel_centre + DVec3::new(geom.surface_radius(y), y, 0.0)
}

/// Solves the three outlines of a frame at the groove's truth column: the
/// column of the groove's grazing point (turned with the wheel's steer).
pub fn outlines(geom: &TireGeometry, groove: usize, pose: &Pose) -> Result<Outlines, SimError> {
    let solver = OutlineSolver::new(geom);
    let gp = pose.wheel_centre
        + DMat3::from_rotation_z(pose.steer_rad) * (grazing_point(geom, groove, DVec3::ZERO));
    let px = pose
        .camera
        .project(gp)
        .ok_or_else(|| SimError::NoOutline("grazing point behind the camera".into()))?;
    let u = px.x;
    let tread = solver.outline_v(pose, OutlineSurface::Crown, u, px.y)?;
    let bare = solver.outline_v(pose, OutlineSurface::Tread(TwiMode::Off), u, tread)?;
    let floor = if twi_near_column(geom, groove, pose) {
        // No TWI raises the floor above the floor raised by the tallest TWI
        // everywhere, so a ray just short of that outline misses for sure.
        let h_max = geom
            .groove_twis(groove)
            .map(|t| t.height_mm)
            .fold(0.0, f64::max);
        let raised = OutlineSurface::Tread(TwiMode::Raised {
            groove,
            height_mm: h_max,
        });
        let v_raised = solver.outline_v(pose, raised, u, tread)?;
        let dir = (bare - tread).signum();
        let start = v_raised - dir * SCAN_STEP_PX;
        let end = bare + dir * SCAN_STEP_PX;
        solver.outline_scan(pose, OutlineSurface::Tread(TwiMode::On), u, start, end)?
    } else {
        bare
    };
    Ok(Outlines {
        u_px: u,
        tread_v_px: tread,
        floor_v_px: floor,
        bare_floor_v_px: bare,
    })
}

/// The perceived groove-floor row at the truth column of `o` (the outlines
/// of the same pose): the outline of the visible surface, snow or mud
/// included; `o.floor_v_px` when no fill reaches the rays.
pub fn perceived_floor_v(
    geom: &TireGeometry,
    groove: usize,
    pose: &Pose,
    o: &Outlines,
) -> Result<f64, SimError> {
    if !fill_near_column(geom, groove, pose) {
        return Ok(o.floor_v_px);
    }
    let solver = OutlineSolver::new(geom);
    // The visible surface is below the floor raised everywhere by the
    // tallest TWI or fill, so a ray just short of that outline misses.
    let h_max = geom
        .groove_twis(groove)
        .map(|t| t.height_mm)
        .chain(
            geom.fills()
                .iter()
                .filter(|f| f.groove == groove)
                .map(|f| f.height_mm),
        )
        .fold(0.0, f64::max);
    let raised = OutlineSurface::Tread(TwiMode::Raised {
        groove,
        height_mm: h_max,
    });
    let v_raised = solver.outline_v(pose, raised, o.u_px, o.tread_v_px)?;
    let dir = (o.bare_floor_v_px - o.tread_v_px).signum();
    let start = v_raised - dir * SCAN_STEP_PX;
    let end = o.bare_floor_v_px + dir * SCAN_STEP_PX;
    solver.outline_scan(
        pose,
        OutlineSurface::Visible(TwiMode::On),
        o.u_px,
        start,
        end,
    )
}

/// Whether any fill of the groove lies within the arc the floor-grazing
/// rays sample (as [`twi_near_column`]).
fn fill_near_column(geom: &TireGeometry, groove: usize, pose: &Pose) -> bool {
    let r_max = geom.max_radius_mm();
    let fr = geom.grooves()[groove].floor_radius_mm;
    let reach_mm = 2.0 * (r_max * r_max - fr * fr).max(0.0).sqrt();
    geom.fills().iter().filter(|f| f.groove == groove).any(|f| {
        let theta = wrap_angle(f.angle_rad - pose.wheel_angle);
        theta.abs() * fr < reach_mm + 0.5 * f.length_mm
    })
}

/// Distance along the ray `origin + s·dir` to triangle `tri`
/// (Möller–Trumbore), `None` when it misses or the hit is behind the origin.
pub fn ray_triangle(origin: DVec3, dir: DVec3, tri: &[DVec3; 3]) -> Option<f64> {
    const EPS: f64 = 1e-12;
    let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < EPS {
        return None;
    }
    let inv = 1.0 / det;
    let t = origin - tri[0];
    let u = t.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = t.cross(e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let s = e2.dot(q) * inv;
    (s > 0.0).then_some(s)
}

/// The perceived floor line where stones (`tris`, tire frame, mm) lie in
/// the groove: scanning the truth column `u` from the tread line
/// `tread_v` toward `floor_v` in [`SCAN_STEP_PX`] steps, the first row
/// whose camera ray hits a stone, refined by bisection to
/// [`V_TOLERANCE_PX`]. Rays between the two lines pass over the tread
/// bar into the groove and meet no rubber before the floor line, so a
/// stone they hit is what an edge detector sees there. `None` when no
/// ray between the lines hits a stone.
pub fn stone_floor_v(
    tris: &[[DVec3; 3]],
    pose: &Pose,
    u: f64,
    tread_v: f64,
    floor_v: f64,
) -> Option<f64> {
    if tris.is_empty() || floor_v == tread_v {
        return None;
    }
    let rot = pose.tire_to_world();
    let world: Vec<[DVec3; 3]> = tris
        .iter()
        .map(|t| t.map(|p| pose.wheel_centre + rot * p))
        .collect();
    let cam = &pose.camera;
    let origin = cam.centre_world();
    let hits = |v: f64| {
        let dir = cam.ray_world(DVec2::new(u, v));
        world.iter().any(|t| ray_triangle(origin, dir, t).is_some())
    };
    let dir = (floor_v - tread_v).signum();
    let span = (floor_v - tread_v).abs();
    let mut miss = tread_v;
    let mut step = SCAN_STEP_PX;
    while step <= span {
        let v = tread_v + dir * step;
        if hits(v) {
            let mut hit = v;
            while (hit - miss).abs() > V_TOLERANCE_PX {
                let mid = 0.5 * (hit + miss);
                if hits(mid) {
                    hit = mid;
                } else {
                    miss = mid;
                }
            }
            return Some(hit);
        }
        miss = v;
        step += SCAN_STEP_PX;
    }
    None
}

/// A sphere in the world frame, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub centre: DVec3,
    /// Radius.
    pub radius_mm: f64,
}

impl Sphere {
    /// Clearance of the ray `origin + s·dir` (`s ≥ 0`, `dir` unit) from the
    /// sphere: its closest distance to the centre minus the radius, mm
    /// (positive: it misses).
    pub fn clearance(&self, origin: DVec3, dir: DVec3) -> f64 {
        let s = (self.centre - origin).dot(dir).max(0.0);
        (origin + s * dir - self.centre).length() - self.radius_mm
    }

    fn pixel_misses(&self, camera: &Camera, u: f64, v: f64) -> bool {
        self.clearance(camera.centre_world(), camera.ray_world(DVec2::new(u, v))) > 0.0
    }
}

/// The bump a sphere on the tread (blob number `blob`) puts on the tread
/// bar's outline at the column of its centre's projection, or `None` when it
/// does not reach beyond the crown's outline there by more than
/// [`TWI_IN_VIEW_PX`] (it is seen against the tire, hidden, or out of the
/// image).
pub fn blob_bump(
    geom: &TireGeometry,
    pose: &Pose,
    blob: usize,
    sphere: &Sphere,
    tread_v_guess: f64,
) -> Result<Option<DebrisBump>, SimError> {
    let cam = &pose.camera;
    let Some(c_px) = cam.project(sphere.centre) else {
        return Ok(None);
    };
    let (w, h) = (
        f64::from(cam.intrinsics.width),
        f64::from(cam.intrinsics.height),
    );
    if !(0.0..w).contains(&c_px.x) || !(0.0..h).contains(&c_px.y) {
        return Ok(None);
    }
    let u = c_px.x;
    let solver = OutlineSolver::new(geom);
    let v_crown = solver.outline_v(pose, OutlineSurface::Crown, u, tread_v_guess)?;
    // The ray through the centre's projection passes through the centre;
    // the sphere's hits along the column are an interval around it. Bracket
    // its road-side end and bisect.
    let mut hit = c_px.y;
    let mut step = 1.0;
    let mut miss = hit - step;
    while !sphere.pixel_misses(cam, u, miss) {
        hit = miss;
        step *= 2.0;
        miss = hit - step;
        if step > BRACKET_MAX_PX {
            return Err(SimError::NoOutline(format!(
                "column u = {u:.2} px never leaves the blob at {:?}",
                sphere.centre
            )));
        }
    }
    while (hit - miss).abs() > V_TOLERANCE_PX {
        let mid = 0.5 * (miss + hit);
        if sphere.pixel_misses(cam, u, mid) {
            miss = mid;
        } else {
            hit = mid;
        }
    }
    let v_sphere = 0.5 * (miss + hit);
    let raise = v_crown - v_sphere;
    if raise <= TWI_IN_VIEW_PX {
        return Ok(None);
    }
    // Half width: the projected offset of the centre by one radius across
    // the image (camera x, along which the tire's width runs).
    let side = cam.r.transpose() * DVec3::X;
    let half_width = cam
        .project(sphere.centre + side * sphere.radius_mm)
        .map_or(0.0, |p| (p.x - u).abs());
    Ok(Some(DebrisBump {
        blob,
        u_px: u,
        v_px: v_sphere,
        raise_px: raise,
        half_width_px: half_width,
    }))
}

/// Whether any TWI of the groove lies within the arc the floor-grazing rays
/// sample (`±√(R_max² − r_floor²)` around the front, with a factor 2 of
/// margin for tilts): otherwise TWIs cannot change the floor outline.
fn twi_near_column(geom: &TireGeometry, groove: usize, pose: &Pose) -> bool {
    let r_max = geom.max_radius_mm();
    let fr = geom.grooves()[groove].floor_radius_mm;
    let reach_mm = 2.0 * (r_max * r_max - fr * fr).max(0.0).sqrt();
    geom.groove_twis(groove).any(|t| {
        let theta = wrap_angle(t.angle_rad - pose.wheel_angle);
        theta.abs() * fr < reach_mm + 0.5 * t.length_mm
    })
}

/// The paper's estimate from perfect pixels for one pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerspectiveTruth {
    /// dp without TWIs, px.
    pub dp_px: f64,
    /// dp with a nominal TWI plateau at the grazing point, px.
    pub dp_twi_px: f64,
    /// TWI height the formula assumes, mm.
    pub twi_height_mm: f64,
    /// `h·dp/(dp − dp_twi)`, mm.
    pub estimate_mm: f64,
    /// Estimate minus the true depth, mm: the perspective part of the error.
    pub error_mm: f64,
}

/// The paper's formula applied to exact outlines of `pose` (vibration-free).
pub fn perspective(
    geom: &TireGeometry,
    groove: usize,
    pose: &Pose,
    twi_height_mm: f64,
) -> Result<PerspectiveTruth, SimError> {
    let solver = OutlineSolver::new(geom);
    let o = outlines(geom, groove, pose)?;
    let raised = OutlineSurface::Tread(TwiMode::Raised {
        groove,
        height_mm: twi_height_mm,
    });
    let v_twi = solver.outline_v(pose, raised, o.u_px, o.tread_v_px)?;
    let dp = o.bare_floor_v_px - o.tread_v_px;
    let dp_twi = v_twi - o.tread_v_px;
    let estimate_mm = twi_height_mm * dp / (dp - dp_twi);
    Ok(PerspectiveTruth {
        dp_px: dp,
        dp_twi_px: dp_twi,
        twi_height_mm,
        estimate_mm,
        error_mm: estimate_mm - geom.groove_depth_mm(groove),
    })
}

/// The 2-D tangent geometry in closed form: a cylinder of radius `r_mm`, a
/// camera `h_mm` above its front point looking straight down; the grazing
/// ray to a circle of radius `ρ` leaves at angle `atan(r/h) − asin(ρ/|C|)`
/// from the vertical. Returns the paper's estimate `t·tanβ_d/(tanβ_d −
/// tanβ_{d−t})` for a groove `depth_mm` deep and a TWI of `twi_mm`.
pub fn tangent_estimate_2d(r_mm: f64, h_mm: f64, depth_mm: f64, twi_mm: f64) -> f64 {
    let c = r_mm.hypot(h_mm);
    let angle = |rho: f64| (r_mm.atan2(h_mm) - (rho / c).asin()).tan();
    let (a, b) = (angle(r_mm - depth_mm), angle(r_mm - depth_mm + twi_mm));
    twi_mm * a / (a - b)
}

/// A TWI in `truth.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwiTruth {
    /// Index within its groove.
    pub index: usize,
    /// Tire-frame angle ψ of its centre, degrees (world θ = ψ − α).
    pub angle_deg: f64,
    /// Length at the floor, ramps included, mm.
    pub length_mm: f64,
    /// Ramp length at each end, mm.
    pub ramp_mm: f64,
    /// Height above the groove floor, mm.
    pub height_mm: f64,
}

/// A main groove in `truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrooveTruth {
    /// Index (ascending y).
    pub index: usize,
    /// Centre, tire-frame y, mm.
    pub centre_y_mm: f64,
    /// Width at the worn surface (between the wall tops), mm.
    pub width_mm: f64,
    /// Width of the floor between the walls' lines, mm.
    pub floor_width_mm: f64,
    /// Wall draft from radial, degrees.
    pub draft_deg: f64,
    /// Floor fillet radius, mm.
    pub fillet_mm: f64,
    /// Floor radius, mm.
    pub floor_radius_mm: f64,
    /// Tread surface radius above the centre, mm.
    pub surface_radius_mm: f64,
    /// True depth, mm.
    pub depth_mm: f64,
    /// Its TWIs.
    pub twis: Vec<TwiTruth>,
}

/// Tire description in `truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TireTruth {
    /// ISO size and its numbers.
    pub spec: TireSpec,
    /// Sidewall height, mm.
    pub sidewall_mm: f64,
    /// ISO outer diameter (new tire), mm.
    pub outer_diameter_mm: f64,
    /// ISO outer radius, mm.
    pub outer_radius_mm: f64,
    /// Crown radius of the worn tire = wheel-centre height, mm.
    pub crown_radius_mm: f64,
    /// New tread depth, mm.
    pub new_depth_mm: f64,
    /// Current depth (at `wear_reference_y_mm`; every groove's own depth is
    /// in `grooves`), mm.
    pub depth_mm: f64,
    /// Tread width, mm.
    pub tread_width_mm: f64,
    /// Crown drop of the new surface at the tread edge, mm.
    pub crown_drop_mm: f64,
    /// Uneven wear: depth of the last groove (largest y) minus the first's,
    /// linear across the width, mm (0 = even wear).
    #[serde(default)]
    pub wear_gradient_mm: f64,
    /// y where the groove depth is `depth_mm` under uneven wear (the centred
    /// groove's centre), mm.
    #[serde(default)]
    pub wear_reference_y_mm: f64,
    /// The surface model in words.
    pub surface_model: String,
}

/// `truth.json` of one sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceTruth {
    /// Global sequence index.
    pub sequence: usize,
    /// Sequence seed.
    pub seed: u64,
    /// Tire.
    pub tire: TireTruth,
    /// Wheel centre at frame 0, world frame, mm.
    pub wheel_centre_mm: [f64; 3],
    /// Index of the centred groove.
    pub centred_groove: usize,
    /// True depth of the centred groove, mm.
    pub depth_mm: f64,
    /// Every main groove.
    pub grooves: Vec<GrooveTruth>,
    /// The paper's estimate from perfect pixels and its error (perspective).
    pub perspective: PerspectiveTruth,
    /// Snow or mud in the grooves (tire frame; not rubber, so not in the
    /// depths).
    #[serde(default)]
    pub fills: Vec<crate::tire::GrooveFill>,
    /// Blobs on the tread bar (spheres, tire frame).
    #[serde(default)]
    pub tread_debris: Vec<crate::effects::dirt::BlobPlacement>,
    /// The error of the camera calibration written to `calibration.json`
    /// (reported minus true intrinsics); `None` in datasets without one.
    #[serde(default)]
    pub calibration_error: Option<crate::calibration::CalibrationError>,
    /// The resolved parameters.
    pub params: SequenceParams,
}

/// Describes the tire and its grooves for `truth.json`.
pub fn tire_truth(geom: &TireGeometry) -> (TireTruth, Vec<GrooveTruth>) {
    let p = &geom.params;
    let tire = TireTruth {
        spec: geom.spec.clone(),
        sidewall_mm: geom.spec.sidewall_mm(),
        outer_diameter_mm: geom.spec.outer_diameter_mm(),
        outer_radius_mm: geom.spec.outer_radius_mm(),
        crown_radius_mm: geom.max_radius_mm(),
        new_depth_mm: p.new_depth_mm,
        depth_mm: p.depth_mm,
        tread_width_mm: p.tread_width_mm,
        crown_drop_mm: p.crown_drop_mm,
        wear_gradient_mm: p.wear_gradient_mm,
        wear_reference_y_mm: p.wear_reference_y_mm,
        surface_model: "tire frame: point (r cos psi, y, r sin psi), world = wheel_centre + rot_y(wheel_angle) * point; \
            surface r(y) = outer_radius - crown_drop*(2y/tread_width)^2 - (new_depth - depth) \
            + wear_gradient*(y - wear_reference_y)/(y_last_groove - y_first_groove); \
            groove floor r = floor_radius (flat); TWI: floor + height over |s| <= length/2 - ramp, linear ramps, \
            s = arc length at the floor radius from the TWI centre"
            .into(),
    };
    let grooves = geom
        .grooves()
        .iter()
        .enumerate()
        .map(|(i, g)| GrooveTruth {
            index: i,
            centre_y_mm: g.centre_mm,
            width_mm: g.wall_tops_mm[1] - g.wall_tops_mm[0],
            floor_width_mm: 2.0 * g.floor_half_mm,
            draft_deg: p.grooves.draft_deg,
            fillet_mm: p.grooves.fillet_mm,
            floor_radius_mm: g.floor_radius_mm,
            surface_radius_mm: geom.surface_radius(g.centre_mm),
            depth_mm: geom.groove_depth_mm(i),
            twis: geom
                .groove_twis(i)
                .map(|t| TwiTruth {
                    index: t.index,
                    angle_deg: t.angle_rad.to_degrees(),
                    length_mm: t.length_mm,
                    ramp_mm: t.ramp_mm,
                    height_mm: t.height_mm,
                })
                .collect(),
        })
        .collect();
    (tire, grooves)
}

/// World angles θ (degrees) of a groove's TWI centres at wheel angle α.
pub fn twi_world_deg(geom: &TireGeometry, groove: usize, wheel_angle: f64) -> Vec<f64> {
    geom.groove_twis(groove)
        .map(|t| wrap_angle(t.angle_rad - wheel_angle).to_degrees())
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;
    use crate::camera::{Intrinsics, Tilt};
    use crate::tire::TreadParams;

    fn geometry(depth: f64, crown_drop: f64) -> TireGeometry {
        let spec = TireSpec::parse("205/50 R17").unwrap();
        let mut p = TreadParams::passenger(&spec, depth);
        p.crown_drop_mm = crown_drop;
        TireGeometry::new(spec, p).unwrap()
    }

    fn pose(
        geom: &TireGeometry,
        groove: usize,
        h: f64,
        tilt: Tilt,
        dist: [f64; 5],
        alpha: f64,
    ) -> Pose {
        let centre = DVec3::new(0.0, 0.0, geom.max_radius_mm());
        let gp = grazing_point(geom, groove, centre);
        let intr = Intrinsics::from_hfov(1920, 1080, 65.0, dist).unwrap();
        Pose {
            camera: Camera::look_down(intr, gp + DVec3::new(0.0, 0.0, h), tilt),
            wheel_centre: centre,
            wheel_angle: alpha,
            steer_rad: 0.0,
        }
    }

    /// An angle where no TWI of groove 1 is near the grazing line.
    const OFF_TWI: f64 = 0.5;

    #[test]
    fn design_perspective_figures_2d() {
        // DESIGN.md: +0.5 mm (7 mm, 95 mm), +0.25 mm (6 mm, 120 mm),
        // +0.06 mm (7 mm, 300 mm), for the 205/50 R17's 318.4 mm radius.
        let r = 318.4;
        let cases = [(7.0, 95.0, 0.53), (6.0, 120.0, 0.254), (7.0, 300.0, 0.063)];
        for (d, h, expected) in cases {
            let err = tangent_estimate_2d(r, h, d, 1.6) - d;
            assert!((err - expected).abs() < 0.005, "{d} mm at {h} mm: {err}");
        }
    }

    #[test]
    fn solver_matches_2d_geometry_on_a_cylinder() {
        for (d, h) in [(7.0, 95.0), (6.0, 120.0), (7.0, 300.0)] {
            let g = geometry(d, 0.0);
            let p = pose(&g, 1, h, Tilt::default(), [0.0; 5], OFF_TWI);
            let pt = perspective(&g, 1, &p, 1.6).unwrap();
            let closed = tangent_estimate_2d(g.max_radius_mm(), h, d, 1.6);
            assert!(
                (pt.estimate_mm - closed).abs() < 1e-4,
                "{} vs {closed}",
                pt.estimate_mm
            );
            assert!(pt.error_mm > 0.0);
        }
    }

    #[test]
    fn uneven_wear_truth_uses_each_grooves_own_depth() {
        // A cylinder-like crown (no crown drop) worn unevenly: at each
        // groove the column's plane y = c cuts circles of the surface and
        // floor radii there, so the 2-D closed form holds with that groove's
        // own depth, and the perspective error is measured against it.
        let spec = TireSpec::parse("205/50 R17").unwrap();
        let mut p = TreadParams::passenger(&spec, 6.0);
        p.crown_drop_mm = 0.0;
        p.wear_gradient_mm = 0.8;
        p.wear_reference_y_mm = p.grooves.centres_mm[1];
        let g = TireGeometry::new(spec, p).unwrap();
        for groove in [0, 3] {
            let d = g.groove_depth_mm(groove);
            assert!((d - 6.0).abs() > 0.1, "groove {groove} differs: {d}");
            let ps = pose(&g, groove, 150.0, Tilt::default(), [0.0; 5], OFF_TWI);
            let pt = perspective(&g, groove, &ps, 1.6).unwrap();
            let r = g.surface_radius(g.grooves()[groove].centre_mm);
            let closed = tangent_estimate_2d(r, 150.0, d, 1.6);
            assert!(
                (pt.estimate_mm - closed).abs() < 1e-4,
                "groove {groove}: {} vs {closed}",
                pt.estimate_mm
            );
            assert!((pt.error_mm - (pt.estimate_mm - d)).abs() < 1e-12);
            let o = outlines(&g, groove, &ps).unwrap();
            let s = OutlineSolver::new(&g);
            for (surf, v) in [
                (OutlineSurface::Crown, o.tread_v_px),
                (OutlineSurface::Tread(TwiMode::Off), o.bare_floor_v_px),
            ] {
                assert!(s.pixel_clearance(&ps, surf, o.u_px, v).abs() < 1e-5);
            }
        }
        let (_, grooves) = tire_truth(&g);
        for (i, gt) in grooves.iter().enumerate() {
            assert_eq!(gt.depth_mm, g.groove_depth_mm(i));
        }
        assert!((grooves[3].depth_mm - grooves[0].depth_mm - 0.8).abs() < 1e-12);
    }

    /// Row offset from the principal row of the 2-D grazing ray to a circle
    /// of radius `rho` (same axis) for a camera `h` above the front point of
    /// a cylinder of radius `r`, looking straight down: `fy·tan β` with
    /// `β = atan(r/h) − asin(ρ/|C|)` (positive towards the tire).
    fn grazing_row_2d(fy: f64, r: f64, h: f64, rho: f64) -> f64 {
        fy * (r.atan2(h) - (rho / r.hypot(h)).asin()).tan()
    }

    #[test]
    fn perceived_floor_under_mud_is_the_raised_floor_of_the_2d_geometry() {
        let g = geometry(6.0, 0.0);
        let h = 150.0;
        let p = pose(&g, 1, h, Tilt::default(), [0.0; 5], OFF_TWI);
        let fill_h = 2.0;
        // A long stretch of mud centred on the front (world θ = 0 ⇔ ψ = α).
        let mud = g
            .clone()
            .with_fills(vec![crate::tire::GrooveFill {
                groove: 1,
                angle_rad: OFF_TWI,
                length_mm: 200.0,
                ramp_mm: 3.0,
                height_mm: fill_h,
            }])
            .unwrap();
        let o = outlines(&mud, 1, &p).unwrap();
        // The rubber is unchanged by the mud: the true outlines are the clean
        // tire's.
        let clean = outlines(&g, 1, &p).unwrap();
        assert!((o.dp_px() - clean.dp_px()).abs() < 1e-6);
        let perceived = perceived_floor_v(&mud, 1, &p, &o).unwrap();
        let r = g.max_radius_mm();
        let fy = p.camera.intrinsics.fy;
        let fr = g.grooves()[1].floor_radius_mm;
        let dp_true = grazing_row_2d(fy, r, h, fr);
        let dp_seen = grazing_row_2d(fy, r, h, fr + fill_h);
        assert!(
            (o.dp_px() - dp_true).abs() < 1e-4,
            "{} vs {dp_true}",
            o.dp_px()
        );
        let perceived_dp = perceived - o.tread_v_px;
        assert!(
            (perceived_dp - dp_seen).abs() < 1e-4,
            "{perceived_dp} vs {dp_seen}"
        );
        assert!(perceived_dp < o.dp_px() - 5.0);
        // Without mud, or with it far from the grazing line, nothing changes.
        assert_eq!(
            perceived_floor_v(&g, 1, &p, &clean).unwrap(),
            clean.floor_v_px
        );
        let far = g
            .with_fills(vec![crate::tire::GrooveFill {
                groove: 1,
                angle_rad: OFF_TWI + 1.5,
                length_mm: 40.0,
                ramp_mm: 3.0,
                height_mm: fill_h,
            }])
            .unwrap();
        let of = outlines(&far, 1, &p).unwrap();
        assert_eq!(perceived_floor_v(&far, 1, &p, &of).unwrap(), of.floor_v_px);
    }

    #[test]
    fn blob_on_the_tread_bar_bumps_the_outline_by_the_2d_tangent() {
        // Camera above a rib point of a cylinder; a sphere of radius a with
        // its centre 0.5·a outside the surface at the front: in the column
        // plane the outer tangent to its circle leaves the camera at
        // φ + asin(a/|S − C|) from the vertical, φ the direction of S.
        let g = geometry(6.0, 0.0);
        let h = 150.0;
        let y_rib = g.grooves()[1].wall_tops_mm[1] + 4.0;
        let centre = DVec3::new(0.0, 0.0, g.max_radius_mm());
        let r = g.surface_radius(y_rib);
        let intr = Intrinsics::from_hfov(1920, 1080, 65.0, [0.0; 5]).unwrap();
        let p = Pose {
            camera: Camera::look_down(intr, centre + DVec3::new(r, y_rib, h), Tilt::default()),
            wheel_centre: centre,
            wheel_angle: OFF_TWI,
            steer_rad: 0.0,
        };
        let a = 1.5;
        let sphere = Sphere {
            centre: centre + DVec3::new(r + 0.5 * a, y_rib, 0.0),
            radius_mm: a,
        };
        let bump = blob_bump(&g, &p, 4, &sphere, intr.cy).unwrap().unwrap();
        let phi = (0.5 * a).atan2(h);
        let beta = phi + (a / (0.5 * a).hypot(h)).asin();
        let expected = intr.fy * beta.tan();
        assert!(
            (bump.raise_px - expected).abs() < 1e-4,
            "{} vs {expected}",
            bump.raise_px
        );
        assert_eq!(bump.blob, 4);
        assert!((bump.u_px - intr.cx).abs() < 1e-6);
        assert!((bump.v_px - (intr.cy - expected)).abs() < 1e-4);
        assert!((bump.half_width_px - intr.fx * a / h).abs() < 0.05 * intr.fx * a / h);
        // Well above the grazing line it is seen against the tread: no bump.
        let up = 0.3_f64;
        let top = Sphere {
            centre: centre + DVec3::new((r + 0.5 * a) * up.cos(), y_rib, (r + 0.5 * a) * up.sin()),
            radius_mm: a,
        };
        assert!(blob_bump(&g, &p, 0, &top, intr.cy).unwrap().is_none());
    }

    #[test]
    fn grazing_ray_touches_and_neighbours_miss_or_hit() {
        let g = geometry(6.0, 3.0);
        let tilt = Tilt {
            pitch: 0.003,
            yaw: -0.004,
            roll: 0.002,
        };
        let p = pose(
            &g,
            1,
            150.0,
            tilt,
            [-0.05, 0.01, 0.0005, -0.0003, 0.0],
            OFF_TWI,
        );
        let s = OutlineSolver::new(&g);
        let o = outlines(&g, 1, &p).unwrap();
        for (surf, v) in [
            (OutlineSurface::Crown, o.tread_v_px),
            (OutlineSurface::Tread(TwiMode::Off), o.bare_floor_v_px),
            (OutlineSurface::Tread(TwiMode::On), o.floor_v_px),
        ] {
            let at = s.pixel_clearance(&p, surf, o.u_px, v);
            assert!(
                at.abs() < 1e-5,
                "{surf:?}: clearance {at} mm at the outline"
            );
            // 0.05 px toward the road misses, 0.05 px toward the tire hits.
            assert!(s.pixel_clearance(&p, surf, o.u_px, v - 0.05) > 0.0);
            assert!(s.pixel_clearance(&p, surf, o.u_px, v + 0.05) < 0.0);
        }
        assert!(o.dp_px() > 10.0);
        assert_eq!(o.twi_raise_px(), 0.0);
    }

    #[test]
    fn untilted_tread_line_is_at_the_principal_point() {
        let g = geometry(6.0, 3.0);
        let p = pose(&g, 1, 200.0, Tilt::default(), [0.0; 5], OFF_TWI);
        let o = outlines(&g, 1, &p).unwrap();
        let c = p.camera.intrinsics;
        assert!((o.u_px - c.cx).abs() < 1e-9);
        // Tangent to the crown at the camera's foot: the central row (the
        // crown curvature across y does not move it at the groove centre).
        assert!((o.tread_v_px - c.cy).abs() < 1e-3, "{}", o.tread_v_px);
    }

    #[test]
    fn twi_at_grazing_point_raises_floor_to_the_plateau_outline() {
        let g = geometry(6.0, 3.0);
        let h = 150.0;
        let base = pose(&g, 1, h, Tilt::default(), [0.0; 5], OFF_TWI);
        let pt = perspective(&g, 1, &base, 1.6).unwrap();
        // Scan wheel angles around TWI 0's pass: the smallest dp equals the
        // raised-floor outline (the plateau covers the grazing point).
        let twi = g.groove_twis(1).next().copied().unwrap();
        let fr = g.grooves()[1].floor_radius_mm;
        let mut min_dp = f64::INFINITY;
        let mut raised_frames = 0;
        for k in -60..=60 {
            let alpha = twi.angle_rad + f64::from(k) * 0.5 / fr;
            let p = Pose {
                wheel_angle: alpha,
                steer_rad: 0.0,
                ..base
            };
            let o = outlines(&g, 1, &p).unwrap();
            min_dp = min_dp.min(o.dp_px());
            if o.twi_raise_px() > TWI_IN_VIEW_PX {
                raised_frames += 1;
            }
        }
        let expected = pt.dp_twi_px; // passenger TWIs are nominal
        assert!((min_dp - expected).abs() < 0.02, "{min_dp} vs {expected}");
        // The raise extends over tens of mm of arc (DESIGN.md), more than the
        // TWI's own 12 mm.
        assert!(f64::from(raised_frames) * 0.5 > 15.0, "{raised_frames}");
    }

    #[test]
    fn depth_shallower_gives_smaller_dp() {
        let a = geometry(6.0, 3.0);
        let b = geometry(3.0, 3.0);
        let oa = outlines(
            &a,
            1,
            &pose(&a, 1, 150.0, Tilt::default(), [0.0; 5], OFF_TWI),
        )
        .unwrap();
        let ob = outlines(
            &b,
            1,
            &pose(&b, 1, 150.0, Tilt::default(), [0.0; 5], OFF_TWI),
        )
        .unwrap();
        assert!(ob.dp_px() < oa.dp_px() && ob.dp_px() > 0.0);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(12))]
        /// For any camera the scenarios allow, every outline is a grazing
        /// ray: zero clearance, a miss just towards the road, a hit just
        /// towards the tire.
        #[test]
        fn outlines_are_tangent_for_random_cameras(
            h in 100.0..300.0f64,
            depth in 1.7..8.0f64,
            tilt in proptest::array::uniform3(-0.01..0.01f64),
            k1 in -0.1..0.1f64,
            alpha in 0.0..std::f64::consts::TAU,
        ) {
            let g = geometry(depth, 3.0);
            let t = Tilt { pitch: tilt[0], yaw: tilt[1], roll: tilt[2] };
            let p = pose(&g, 2, h, t, [k1, 0.0, 0.0, 0.0, 0.0], alpha);
            let s = OutlineSolver::new(&g);
            let o = outlines(&g, 2, &p).unwrap();
            for (surf, v) in [
                (OutlineSurface::Crown, o.tread_v_px),
                (OutlineSurface::Tread(TwiMode::Off), o.bare_floor_v_px),
                (OutlineSurface::Tread(TwiMode::On), o.floor_v_px),
            ] {
                proptest::prop_assert!(s.pixel_clearance(&p, surf, o.u_px, v).abs() < 1e-5);
                proptest::prop_assert!(s.pixel_clearance(&p, surf, o.u_px, v - 0.05) > 0.0);
                proptest::prop_assert!(s.pixel_clearance(&p, surf, o.u_px, v + 0.05) < 0.0);
            }
            proptest::prop_assert!(o.floor_v_px <= o.bare_floor_v_px + RAISE_NOISE_PX);
            proptest::prop_assert!(o.tread_v_px < o.floor_v_px);
        }
    }
}
