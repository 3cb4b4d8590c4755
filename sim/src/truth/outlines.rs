//! A frame's outlines at the truth column (module doc of [`crate::truth`]):
//! tread, floor and bare-floor lines, what a perfect edge detector perceives
//! under snow, mud, stones and blobs, and the paper's formula on perfect
//! pixels ("Perspective").

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::SimError;
use crate::tire::{TireGeometry, TwiMode, wrap_angle};

use super::*;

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
