//! The outline solver (module doc of [`crate::truth`], "Outlines"): the
//! clearance of a ray to a surface and the row where a pixel column's rays
//! turn from missing to grazing it.

use glam::{DMat3, DVec2, DVec3};

use crate::camera::Camera;
use crate::error::SimError;
use crate::tire::{TireGeometry, TwiMode};

/// Sampling step of the inner minimisation along a ray, mm: well below the
/// shortest raised feature (a TWI plateau, ≥ 2 mm), so the coarse minimum is
/// in the right basin.
pub const RAY_STEP_MM: f64 = 0.1;
/// Golden-section iterations refining the coarse minimum (bracket 0.2 mm →
/// 0.2·0.618⁴⁰ ≈ 1e-9 mm).
pub(super) const GOLDEN_ITERATIONS: usize = 40;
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
pub(super) const BRACKET_MAX_PX: f64 = 1e5;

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
