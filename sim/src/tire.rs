//! Parametric tire: ISO size, tread profile as an exact radius function, and
//! its triangle mesh.
//!
//! # Size
//! An ISO metric size `W/A R D` ("205/50 R17") gives the section width `W`
//! (mm), the aspect ratio `A` (sidewall height in % of `W`) and the rim
//! diameter `D` (inches): sidewall = `W·A/100`, outer diameter =
//! `2·sidewall + 25.4·D`. The ISO outer diameter is taken as the new tire's
//! (tread depth [`NEW_TREAD_DEPTH_MM`] by default).
//!
//! # Tire frame and the radius function
//! Origin at the wheel centre, wheel axis +y; `ψ` is the angle around the
//! axis in the x–z plane from +x towards +z, so a point is
//! `(r cos ψ, y, r sin ψ)`. The world sees the tire frame rotated about +y by
//! the wheel angle `α` (`DMat3::from_rotation_y(α)`): a tire-frame point at
//! `ψ` appears at world angle `θ = ψ − α`, and rolling forward increases `α`.
//!
//! Across the tread (`|y| ≤ tread_width/2`) the surface is the radius
//! function `r(ψ, y)` ([`TireGeometry::tread_radius`]):
//! - crown: the new surface `R_iso − crown_drop·(2y/W)²` (a slight crown
//!   curvature), lowered uniformly by the wear `new_depth − depth`;
//! - main longitudinal grooves: a flat floor at the fixed radius
//!   `R_new(y_c) − new_depth` (wear removes rubber from the top only), a
//!   circular floor fillet, walls inclined by the draft angle, up to the worn
//!   surface; the groove depth is `depth_mm` at every groove centre;
//! - TWIs: bars across the floor of every main groove, `count` of them equally
//!   spaced, `length_mm` long at the floor with linear ramps of `ramp_mm`,
//!   height above the floor per TWI (nominal 1.6 mm plus the drawn production
//!   deviation); clipped to the surface, so they are flush at 1.6 mm depth;
//! - lateral grooves (in the shoulder ribs or all ribs) and sipes (all ribs),
//!   straight across the rib, repeating at the pitch around the
//!   circumference; their floors are fixed below the new surface, so they wear
//!   out when the wear passes their depth.
//!
//! Shoulders (a circular arc) and sidewalls (down to the rim) are a fixed
//! profile independent of `ψ`.
//!
//! Snow or mud in a groove ([`GrooveFill`]) is not rubber: the
//! radius function [`TireGeometry::tread_radius`] (and so the groove depth
//! and the true outlines) ignores it, while
//! [`TireGeometry::visible_radius`] — what the mesh and a perfect edge
//! detector see — raises the groove's cross-section to the fill's top over
//! its stretch, with linear ramps at both ends like a TWI's.
//!
//! # Mesh
//! The mesh is the radius function on a tensor grid of angular columns ×
//! profile rows. Both sample lists contain every feature edge (groove wall
//! tops, fillet ends, TWI ramp ends, lateral groove and sipe edges): a kink
//! gets two coincident samples evaluated on either side, a step gets four
//! (so the wall has its own vertices and normals), so the mesh is exact at the
//! features. Between features, columns are at most `Δψ` apart with
//! `R_max·(1 − cos(Δψ/2)) ≤ 0.004 mm` — the sagitta, i.e. the largest
//! distance between the polygonal silhouette and the true circle — below the
//! required 0.005 mm silhouette error (for 205/50 R17: `Δψ ≈ 0.574°`, 627
//! base columns). [`TireGeometry::max_silhouette_error_mm`] reports the
//! figure for a built grid and a test checks it.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::scene::{MaterialId, Mesh};

/// Tread depth of a new passenger tire, mm (DESIGN.md).
pub const NEW_TREAD_DEPTH_MM: f64 = 8.0;
/// Legal minimum depth and nominal TWI height, mm (UNECE R30).
pub const TWI_HEIGHT_MM: f64 = 1.6;
/// Required bound on the mesh silhouette error, mm.
pub const SILHOUETTE_TOLERANCE_MM: f64 = 0.005;
/// Sagitta the column spacing is chosen for: below the tolerance with room
/// for f32 rounding of the vertex positions (≈ 3e-5 mm at 320 mm).
const SAGITTA_TARGET_MM: f64 = 0.004;
/// Largest spacing of profile rows across a rib, mm: the crown's sagitta
/// over 4 mm is below 0.002 mm for any plausible crown drop.
const RIB_ROW_SPACING_MM: f64 = 4.0;
/// Segments of each groove floor fillet (chord sagitta `ρ(1−cos(Δ/2))`
/// ≈ 0.02 mm for a 1.2 mm fillet: shading only, not on the outline).
const FILLET_SEGMENTS: usize = 4;
/// Rows of each shoulder arc.
const SHOULDER_SEGMENTS: usize = 6;
/// Rows of each sidewall (out of the camera's view: coarse).
const SIDEWALL_SEGMENTS: usize = 10;
/// One-sided evaluation offset at a feature edge, in mm across the width.
const EDGE_EPS_MM: f64 = 1e-9;
/// One-sided evaluation offset at a feature edge, in radians around the axis.
const EDGE_EPS_RAD: f64 = 1e-12;
/// Radius of the rim flange above the bead seat, mm (where the sidewall mesh
/// stops).
const RIM_FLANGE_MM: f64 = 15.0;
/// Triangles with twice their area below this (mm²) are dropped: they join
/// coincident edge samples.
const DEGENERATE_AREA2_MM2: f64 = 1e-12;

/// An ISO metric tire size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TireSpec {
    /// The size as written, e.g. "205/50 R17".
    pub size: String,
    /// Nominal section width, mm.
    pub section_width_mm: f64,
    /// Sidewall height in percent of the section width.
    pub aspect_ratio: f64,
    /// Rim diameter, inches.
    pub rim_in: f64,
}

impl TireSpec {
    /// Parses `W/A R D` (also `W/AR D`, `W/A ZR D`). A malformed string is a
    /// [`SimError::TireSize`] naming it.
    pub fn parse(size: &str) -> Result<Self, SimError> {
        let err = |reason: &str| SimError::TireSize {
            value: size.to_string(),
            reason: reason.into(),
        };
        let s = size.trim();
        let (w, rest) = s
            .split_once('/')
            .ok_or_else(|| err("no '/' between width and aspect ratio"))?;
        let w = w.trim();
        if w.is_empty() || !w.bytes().all(|b| b.is_ascii_digit()) {
            return Err(err("the section width must be a whole number of mm"));
        }
        let rest = rest.trim_start();
        let digits = rest
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(rest.len());
        if digits == 0 {
            return Err(err("the aspect ratio must be a whole number"));
        }
        let (a, rest) = rest.split_at(digits);
        let rest = rest.trim_start();
        let rest = rest.strip_prefix('Z').unwrap_or(rest);
        let rest = rest
            .strip_prefix('R')
            .ok_or_else(|| err("expected 'R' before the rim diameter"))?;
        let d = rest.trim();
        if d.is_empty() || !d.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
            return Err(err("the rim diameter must be a number of inches"));
        }
        let num = |t: &str| t.parse::<f64>().map_err(|_| err("not a number"));
        let (section_width_mm, aspect_ratio, rim_in) = (num(w)?, num(a)?, num(d)?);
        if !(100.0..=400.0).contains(&section_width_mm) {
            return Err(err("section width outside 100–400 mm"));
        }
        if !(20.0..=100.0).contains(&aspect_ratio) {
            return Err(err("aspect ratio outside 20–100"));
        }
        if !(10.0..=30.0).contains(&rim_in) {
            return Err(err("rim diameter outside 10–30 in"));
        }
        Ok(Self {
            size: size.to_string(),
            section_width_mm,
            aspect_ratio,
            rim_in,
        })
    }

    /// Sidewall height `W·A/100`, mm.
    pub fn sidewall_mm(&self) -> f64 {
        self.section_width_mm * self.aspect_ratio / 100.0
    }

    /// Outer diameter `2·sidewall + 25.4·D`, mm.
    pub fn outer_diameter_mm(&self) -> f64 {
        2.0 * self.sidewall_mm() + 25.4 * self.rim_in
    }

    /// Outer radius of the new tire, mm.
    pub fn outer_radius_mm(&self) -> f64 {
        0.5 * self.outer_diameter_mm()
    }

    /// Rim (bead seat) radius, mm.
    pub fn rim_radius_mm(&self) -> f64 {
        0.5 * 25.4 * self.rim_in
    }
}

/// Main longitudinal grooves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrooveParams {
    /// Groove centres across the width (tire-frame y), mm, ascending.
    pub centres_mm: Vec<f64>,
    /// Width at the new tread surface, mm.
    pub width_mm: f64,
    /// Wall inclination from the radial direction, degrees.
    pub draft_deg: f64,
    /// Radius of the fillet between floor and wall, mm.
    pub fillet_mm: f64,
}

/// Which ribs carry lateral grooves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LateralRibs {
    /// Only the two shoulder ribs.
    Shoulders,
    /// Every rib.
    All,
    /// No lateral grooves.
    None,
}

/// Lateral grooves, one per pitch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LateralParams {
    /// Width along the circumference, mm.
    pub width_mm: f64,
    /// Depth below the new surface, mm.
    pub depth_mm: f64,
    /// Which ribs they cut.
    pub ribs: LateralRibs,
}

/// Sipes: thin cuts across every rib.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SipeParams {
    /// Sipes per pitch (0 = none).
    pub per_pitch: u32,
    /// Width along the circumference, mm.
    pub width_mm: f64,
    /// Depth below the new surface, mm.
    pub depth_mm: f64,
}

/// Tread wear indicators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TwiParams {
    /// TWIs per circumference in each main groove, equally spaced.
    pub count: u32,
    /// Length along the circumference at the groove floor, ramps included, mm.
    pub length_mm: f64,
    /// Length of each end ramp, mm.
    pub ramp_mm: f64,
    /// Tire-frame angle ψ of the first TWI's centre, degrees.
    pub phase_deg: f64,
    /// Nominal height above the groove floor, mm.
    pub nominal_height_mm: f64,
    /// Height of every TWI, `[groove][twi]`, mm (nominal plus the drawn
    /// production deviation).
    pub heights_mm: Vec<Vec<f64>>,
}

/// Everything that shapes the tread (resolved scenario values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreadParams {
    /// Depth of the new tread, mm.
    pub new_depth_mm: f64,
    /// Current depth at the main grooves, mm.
    pub depth_mm: f64,
    /// Width of the tread between the shoulders, mm.
    pub tread_width_mm: f64,
    /// How far the new surface drops from the centre to the tread edge, mm.
    pub crown_drop_mm: f64,
    /// Radius of the shoulder arc, mm.
    pub shoulder_radius_mm: f64,
    /// Main grooves.
    pub grooves: GrooveParams,
    /// Pitch of the lateral pattern along the circumference, mm (rounded to
    /// a whole number of pitches).
    pub pitch_mm: f64,
    /// Lateral grooves.
    pub lateral: LateralParams,
    /// Sipes.
    pub sipes: SipeParams,
    /// Tread wear indicators.
    pub twi: TwiParams,
    /// Uneven wear: depth of the last groove (largest y) minus that of the
    /// first, linear across the width, mm (0 = even wear; module doc).
    #[serde(default)]
    pub wear_gradient_mm: f64,
    /// Tire-frame y where the groove depth equals `depth_mm` under uneven
    /// wear, mm (the scenario sets the centred groove's centre).
    #[serde(default)]
    pub wear_reference_y_mm: f64,
}

impl TreadParams {
    /// A plausible passenger-car tread for `spec` at `depth_mm`: four 9.5 mm
    /// grooves, 32 mm pitch, six 12 mm TWIs of nominal height.
    pub fn passenger(spec: &TireSpec, depth_mm: f64) -> Self {
        let tread_width_mm = 0.8 * spec.section_width_mm;
        let q = tread_width_mm / 2.0;
        let centres_mm = vec![-0.62 * q, -0.21 * q, 0.21 * q, 0.62 * q];
        let heights_mm = vec![vec![TWI_HEIGHT_MM; 6]; centres_mm.len()];
        Self {
            new_depth_mm: NEW_TREAD_DEPTH_MM,
            depth_mm,
            tread_width_mm,
            crown_drop_mm: 3.0,
            shoulder_radius_mm: 12.0,
            grooves: GrooveParams {
                centres_mm,
                width_mm: 9.5,
                draft_deg: 8.0,
                fillet_mm: 1.2,
            },
            pitch_mm: 32.0,
            lateral: LateralParams {
                width_mm: 5.0,
                depth_mm: 6.5,
                ribs: LateralRibs::Shoulders,
            },
            sipes: SipeParams {
                per_pitch: 1,
                width_mm: 0.4,
                depth_mm: 5.0,
            },
            twi: TwiParams {
                count: 6,
                length_mm: 12.0,
                ramp_mm: 2.5,
                phase_deg: 0.0,
                nominal_height_mm: TWI_HEIGHT_MM,
                heights_mm,
            },
            wear_gradient_mm: 0.0,
            wear_reference_y_mm: 0.0,
        }
    }
}

/// How TWIs enter the radius function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TwiMode {
    /// The TWIs as built.
    On,
    /// No TWIs (the bare groove floor).
    Off,
    /// No TWIs, but the floor of `groove` raised everywhere by `height_mm`
    /// (the outline a TWI plateau gives when it covers the grazing point).
    Raised {
        /// Groove index.
        groove: usize,
        /// Raise above the floor, mm.
        height_mm: f64,
    },
}

/// Derived shape of one main groove.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Groove {
    /// Centre across the width, mm.
    pub centre_mm: f64,
    /// Floor radius (fixed by the new tread), mm.
    pub floor_radius_mm: f64,
    /// Half width of the floor where the walls' lines meet it, mm.
    pub floor_half_mm: f64,
    /// Offset of the fillet's tangent point on the floor from the centre, mm.
    pub fillet_start_mm: f64,
    /// Offset of the fillet's tangent point on the wall, mm.
    pub fillet_end_mm: f64,
    /// Height of that point above the floor, mm.
    pub fillet_end_height_mm: f64,
    /// Left and right wall tops (y where the wall meets the worn surface), mm.
    pub wall_tops_mm: [f64; 2],
}

/// One TWI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Twi {
    /// Groove index.
    pub groove: usize,
    /// Index within the groove.
    pub index: usize,
    /// Tire-frame angle ψ of its centre, radians.
    pub angle_rad: f64,
    /// Length at the floor, ramps included, mm.
    pub length_mm: f64,
    /// Ramp length, mm.
    pub ramp_mm: f64,
    /// Height above the groove floor, mm.
    pub height_mm: f64,
}

/// A stretch of a main groove filled with snow or mud: a flat top
/// `height_mm` above the floor between the walls over `length_mm` of the
/// floor's arc (ramps included), linear ramps of `ramp_mm` at both ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GrooveFill {
    /// Groove index.
    pub groove: usize,
    /// Tire-frame angle ψ of the stretch's centre, radians.
    pub angle_rad: f64,
    /// Length at the floor, ramps included, mm.
    pub length_mm: f64,
    /// Ramp length at each end, mm.
    pub ramp_mm: f64,
    /// Height of the flat top above the floor, mm.
    pub height_mm: f64,
}

/// Height of a plateau with linear ramps at arc distance `s_mm` from its
/// centre (TWIs and fills share the shape), mm.
fn ramped_height(s_mm: f64, length_mm: f64, ramp_mm: f64, height_mm: f64) -> f64 {
    let half = 0.5 * length_mm;
    if s_mm >= half {
        return 0.0;
    }
    if s_mm <= half - ramp_mm {
        height_mm
    } else {
        height_mm * (half - s_mm) / ramp_mm
    }
}

/// A validated tire: spec, tread parameters and derived features.
#[derive(Debug, Clone, PartialEq)]
pub struct TireGeometry {
    /// ISO size.
    pub spec: TireSpec,
    /// Tread parameters.
    pub params: TreadParams,
    grooves: Vec<Groove>,
    twis: Vec<Twi>,
    pitch_count: usize,
    /// tan(draft), cached for the radius function's inner loop.
    tan_draft: f64,
    /// Uneven-wear slope `g / (y_last − y_first)` (0 with even wear).
    wear_slope: f64,
    /// y of the worn crown's highest point (the wheel rests on it), mm.
    crown_y_mm: f64,
    /// Snow or mud in the grooves (not rubber).
    fills: Vec<GrooveFill>,
}

fn geometry_err(key: &str, message: String) -> SimError {
    SimError::Geometry {
        key: key.to_string(),
        message,
    }
}

/// Slope of the uneven wear, `g / (y_last − y_first)` (module doc), after
/// checking that the worn surface stays at or below the new one across the
/// tread and every groove keeps a positive depth.
fn uneven_wear_slope(p: &TreadParams) -> Result<f64, SimError> {
    const KEY: &str = "tire.wear_gradient_mm";
    let g = p.wear_gradient_mm;
    if !g.is_finite() {
        return Err(geometry_err(KEY, format!("must be finite, got {g}")));
    }
    if g == 0.0 {
        return Ok(0.0);
    }
    let c = &p.grooves.centres_mm;
    let (first, last) = match (c.first(), c.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        _ => {
            return Err(geometry_err(
                KEY,
                format!("{g} mm needs at least two grooves to define the width it spans"),
            ));
        }
    };
    let slope = g / (last - first);
    let half = 0.5 * p.tread_width_mm;
    for y in [-half, half] {
        let wear = p.new_depth_mm - p.depth_mm - slope * (y - p.wear_reference_y_mm);
        if wear < 0.0 {
            return Err(geometry_err(
                KEY,
                format!(
                    "{g} mm with depth {} mm at y = {} mm puts the worn surface {:.3} mm above the new tread at y = {y} mm",
                    p.depth_mm, p.wear_reference_y_mm, -wear
                ),
            ));
        }
    }
    for (i, &y) in c.iter().enumerate() {
        let d = p.depth_mm + slope * (y - p.wear_reference_y_mm);
        if d <= 0.0 {
            return Err(geometry_err(
                KEY,
                format!("{g} mm leaves groove {i} (y = {y} mm) {d:.3} mm deep"),
            ));
        }
    }
    Ok(slope)
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

impl TireGeometry {
    /// Validates the parameters and derives the groove and TWI features.
    /// Impossible geometry is a [`SimError::Geometry`] naming the parameter
    /// by its scenario key (`tire.grooves.width_mm`, …).
    pub fn new(spec: TireSpec, params: TreadParams) -> Result<Self, SimError> {
        let p = &params;
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(geometry_err(key, format!("must be positive, got {v}")))
            }
        };
        positive("tire.new_depth_mm", p.new_depth_mm)?;
        if p.new_depth_mm > 0.5 * spec.sidewall_mm() {
            return Err(geometry_err(
                "tire.new_depth_mm",
                format!("{} exceeds half the sidewall", p.new_depth_mm),
            ));
        }
        positive("tire.depth_mm", p.depth_mm)?;
        if p.depth_mm > p.new_depth_mm {
            return Err(geometry_err(
                "tire.depth_mm",
                format!(
                    "{} mm is beyond the new tread depth {} mm",
                    p.depth_mm, p.new_depth_mm
                ),
            ));
        }
        positive("tire.tread_width_mm", p.tread_width_mm)?;
        if p.tread_width_mm + 2.0 * p.shoulder_radius_mm >= spec.section_width_mm {
            return Err(geometry_err(
                "tire.tread_width_mm",
                format!(
                    "{} mm plus two shoulders of {} mm does not fit the section width {} mm",
                    p.tread_width_mm, p.shoulder_radius_mm, spec.section_width_mm
                ),
            ));
        }
        if !(0.0..=10.0).contains(&p.crown_drop_mm) {
            return Err(geometry_err(
                "tire.crown_drop_mm",
                format!("must be in [0, 10] mm, got {}", p.crown_drop_mm),
            ));
        }
        positive("tire.shoulder_radius_mm", p.shoulder_radius_mm)?;
        let g = &p.grooves;
        if g.centres_mm.is_empty() || g.centres_mm.len() > 6 {
            return Err(geometry_err(
                "tire.grooves.centres_mm",
                format!("needs 1 to 6 grooves, got {}", g.centres_mm.len()),
            ));
        }
        positive("tire.grooves.width_mm", g.width_mm)?;
        if !(0.0..30.0).contains(&g.draft_deg) {
            return Err(geometry_err(
                "tire.grooves.draft_deg",
                format!("must be in [0, 30) degrees, got {}", g.draft_deg),
            ));
        }
        positive("tire.grooves.fillet_mm", g.fillet_mm)?;
        let half_w = p.tread_width_mm / 2.0;
        for (i, &c) in g.centres_mm.iter().enumerate() {
            if c.abs() + g.width_mm / 2.0 >= half_w {
                return Err(geometry_err(
                    "tire.grooves.centres_mm",
                    format!(
                        "groove {i} at {c} mm, {} mm wide, reaches beyond the tread edge ±{half_w} mm",
                        g.width_mm
                    ),
                ));
            }
            if i > 0 {
                let spacing = c - g.centres_mm[i - 1];
                if spacing <= g.width_mm {
                    return Err(geometry_err(
                        "tire.grooves.width_mm",
                        format!(
                            "{} mm is not narrower than the rib pitch {spacing} mm between grooves {} and {i} (centres must ascend)",
                            g.width_mm,
                            i - 1
                        ),
                    ));
                }
            }
        }
        let wear_slope = uneven_wear_slope(p)?;
        // Shallowest groove under uneven wear (the fillet must fit it).
        let min_depth_mm = g
            .centres_mm
            .iter()
            .map(|&c| p.depth_mm + wear_slope * (c - p.wear_reference_y_mm))
            .fold(f64::INFINITY, f64::min);
        let tan_d = g.draft_deg.to_radians().tan();
        let floor_half = g.width_mm / 2.0 - p.new_depth_mm * tan_d;
        let (sin_d, cos_d) = g.draft_deg.to_radians().sin_cos();
        let rho = g.fillet_mm;
        let fillet_start = floor_half + rho * tan_d - rho / cos_d;
        if fillet_start < 0.0 {
            return Err(geometry_err(
                "tire.grooves.fillet_mm",
                format!(
                    "{rho} mm fillet does not fit the groove floor ({:.3} mm wide)",
                    2.0 * floor_half
                ),
            ));
        }
        let fillet_end_height = rho * (1.0 - sin_d);
        if fillet_end_height >= min_depth_mm {
            return Err(geometry_err(
                "tire.grooves.fillet_mm",
                format!("{rho} mm fillet is taller than the groove depth {min_depth_mm} mm"),
            ));
        }
        positive("tire.pitch_mm", p.pitch_mm)?;
        let circumference = TAU * spec.outer_radius_mm();
        let pitch_count = (circumference / p.pitch_mm).round() as usize;
        if pitch_count < 8 {
            return Err(geometry_err(
                "tire.pitch_mm",
                format!("{} mm gives fewer than 8 pitches", p.pitch_mm),
            ));
        }
        let pitch = circumference / pitch_count as f64;
        let l = &p.lateral;
        let s = &p.sipes;
        if l.ribs != LateralRibs::None {
            positive("tire.lateral.width_mm", l.width_mm)?;
            positive("tire.lateral.depth_mm", l.depth_mm)?;
            if l.depth_mm > p.new_depth_mm {
                return Err(geometry_err(
                    "tire.lateral.depth_mm",
                    format!(
                        "{} mm is beyond the new tread depth {} mm",
                        l.depth_mm, p.new_depth_mm
                    ),
                ));
            }
        }
        if s.per_pitch > 0 {
            positive("tire.sipes.width_mm", s.width_mm)?;
            positive("tire.sipes.depth_mm", s.depth_mm)?;
            if s.depth_mm > p.new_depth_mm {
                return Err(geometry_err(
                    "tire.sipes.depth_mm",
                    format!(
                        "{} mm is beyond the new tread depth {} mm",
                        s.depth_mm, p.new_depth_mm
                    ),
                ));
            }
        }
        let lat_w = if l.ribs == LateralRibs::None {
            0.0
        } else {
            l.width_mm
        };
        let slot = pitch / f64::from(s.per_pitch + 1);
        if lat_w >= slot || (s.per_pitch > 0 && s.width_mm >= slot - lat_w / 2.0) {
            return Err(geometry_err(
                "tire.pitch_mm",
                format!(
                    "{pitch:.2} mm pitch is too short for a {lat_w} mm lateral groove and {} sipes",
                    s.per_pitch
                ),
            ));
        }
        let t = &p.twi;
        if t.count == 0 || t.count > 12 {
            return Err(geometry_err(
                "tire.twi.count",
                format!("must be 1 to 12, got {}", t.count),
            ));
        }
        positive("tire.twi.length_mm", t.length_mm)?;
        if !(t.ramp_mm >= 0.0 && 2.0 * t.ramp_mm < t.length_mm) {
            return Err(geometry_err(
                "tire.twi.ramp_mm",
                format!(
                    "{} mm ramps leave no plateau on a {} mm TWI",
                    t.ramp_mm, t.length_mm
                ),
            ));
        }
        positive("tire.twi.height_mm", t.nominal_height_mm)?;
        if t.heights_mm.len() != g.centres_mm.len()
            || t.heights_mm.iter().any(|h| h.len() != t.count as usize)
        {
            return Err(geometry_err(
                "tire.twi",
                "heights must be given per groove and per TWI".into(),
            ));
        }
        let mut grooves = Vec::with_capacity(g.centres_mm.len());
        for &c in &g.centres_mm {
            let floor_radius_mm = spec.outer_radius_mm()
                - p.crown_drop_mm * (2.0 * c / p.tread_width_mm).powi(2)
                - p.new_depth_mm;
            let floor_half_mm = floor_half;
            if t.length_mm * f64::from(t.count) >= TAU * floor_radius_mm {
                return Err(geometry_err(
                    "tire.twi.length_mm",
                    format!("{} TWIs of {} mm overlap", t.count, t.length_mm),
                ));
            }
            grooves.push(Groove {
                centre_mm: c,
                floor_radius_mm,
                floor_half_mm,
                fillet_start_mm: fillet_start,
                fillet_end_mm: fillet_start + rho * cos_d,
                fillet_end_height_mm: fillet_end_height,
                wall_tops_mm: [c, c],
            });
        }
        let mut twis = Vec::new();
        for (gi, hs) in t.heights_mm.iter().enumerate() {
            for (k, &h) in hs.iter().enumerate() {
                if !(h.is_finite() && h > 0.0 && h <= p.new_depth_mm) {
                    return Err(geometry_err(
                        "tire.twi.height_mm",
                        format!("TWI {k} of groove {gi}: height {h} mm outside (0, new depth]"),
                    ));
                }
                twis.push(Twi {
                    groove: gi,
                    index: k,
                    angle_rad: wrap_angle(
                        t.phase_deg.to_radians() + TAU * k as f64 / f64::from(t.count),
                    ),
                    length_mm: t.length_mm,
                    ramp_mm: t.ramp_mm,
                    height_mm: h,
                });
            }
        }
        let mut geom = Self {
            spec,
            params,
            grooves,
            twis,
            pitch_count,
            tan_draft: tan_d,
            wear_slope,
            crown_y_mm: 0.0,
            fills: Vec::new(),
        };
        geom.crown_y_mm = geom.highest_crown_y();
        for gi in 0..geom.grooves.len() {
            let tops = [geom.wall_top(gi, -1.0), geom.wall_top(gi, 1.0)];
            geom.grooves[gi].wall_tops_mm = tops;
        }
        // Ribs must keep a top between neighbouring grooves at this wear.
        for gi in 1..geom.grooves.len() {
            if geom.grooves[gi].wall_tops_mm[0] <= geom.grooves[gi - 1].wall_tops_mm[1] {
                return Err(geometry_err(
                    "tire.grooves.width_mm",
                    format!("grooves {} and {gi} leave no rib", gi - 1),
                ));
            }
        }
        Ok(geom)
    }

    /// Derived main grooves, ascending y.
    pub fn grooves(&self) -> &[Groove] {
        &self.grooves
    }

    /// The same tire with snow or mud in its grooves. Errors (naming the
    /// `effects.fill` key) on a groove index beyond the tire, or a stretch
    /// whose ramps leave no plateau, that is longer than the floor's
    /// circumference or whose height is not in (0, new depth].
    pub fn with_fills(mut self, fills: Vec<GrooveFill>) -> Result<Self, SimError> {
        for (i, f) in fills.iter().enumerate() {
            let Some(g) = self.grooves.get(f.groove) else {
                return Err(geometry_err(
                    "effects.fill",
                    format!(
                        "stretch {i} in groove {} of {}",
                        f.groove,
                        self.grooves.len()
                    ),
                ));
            };
            if !(f.height_mm > 0.0 && f.height_mm <= self.params.new_depth_mm) {
                return Err(geometry_err(
                    "effects.fill.height_mm",
                    format!(
                        "{} mm is outside (0, new depth {} mm]",
                        f.height_mm, self.params.new_depth_mm
                    ),
                ));
            }
            if !(f.ramp_mm >= 0.0
                && 2.0 * f.ramp_mm < f.length_mm
                && f.length_mm < TAU * g.floor_radius_mm
                && f.angle_rad.is_finite())
            {
                return Err(geometry_err(
                    "effects.fill.length_min_mm",
                    format!(
                        "stretch {i}: {} mm with {} mm ramps does not fit the groove",
                        f.length_mm, f.ramp_mm
                    ),
                ));
            }
        }
        self.fills = fills;
        Ok(self)
    }

    /// Snow or mud in the grooves.
    pub fn fills(&self) -> &[GrooveFill] {
        &self.fills
    }

    /// All TWIs, groove by groove.
    pub fn twis(&self) -> &[Twi] {
        &self.twis
    }

    /// TWIs of one groove.
    pub fn groove_twis(&self, groove: usize) -> impl Iterator<Item = &Twi> {
        // TWIs are stored groove by groove, `count` each.
        let n = self.params.twi.count as usize;
        self.twis
            .get(groove * n..(groove + 1) * n)
            .unwrap_or(&[])
            .iter()
    }

    /// Number of lateral-pattern pitches around the circumference.
    pub fn pitch_count(&self) -> usize {
        self.pitch_count
    }

    /// New-tread surface radius at `y` (crown curvature), mm.
    pub fn new_surface_radius(&self, y: f64) -> f64 {
        let p = &self.params;
        self.spec.outer_radius_mm() - p.crown_drop_mm * (2.0 * y / p.tread_width_mm).powi(2)
    }

    /// Wear at `y`: how far the worn surface lies below the new one, mm
    /// (module doc: uniform plus the linear uneven part).
    pub fn wear_mm(&self, y: f64) -> f64 {
        let p = &self.params;
        p.new_depth_mm - p.depth_mm - self.wear_slope * (y - p.wear_reference_y_mm)
    }

    /// Worn tread surface radius at `y` (the crown continued across the
    /// grooves), mm.
    pub fn surface_radius(&self, y: f64) -> f64 {
        self.new_surface_radius(y) - self.wear_mm(y)
    }

    /// y of the worn crown's highest point: the vertex of
    /// `−crown_drop·(2y/W)² + slope·y`, i.e. `slope·W²/(8·crown_drop)`,
    /// clamped to the tread (0 with even wear).
    fn highest_crown_y(&self) -> f64 {
        let p = &self.params;
        let half = 0.5 * p.tread_width_mm;
        if self.wear_slope == 0.0 {
            return 0.0;
        }
        if p.crown_drop_mm <= 0.0 {
            return half * self.wear_slope.signum();
        }
        (self.wear_slope * p.tread_width_mm * p.tread_width_mm / (8.0 * p.crown_drop_mm))
            .clamp(-half, half)
    }

    /// Largest radius of the tire (the worn crown's highest point: the crown
    /// centre with even wear) = wheel-centre height above the road, mm.
    pub fn max_radius_mm(&self) -> f64 {
        self.surface_radius(self.crown_y_mm)
    }

    /// True depth of a groove: surface above its centre minus floor, mm.
    pub fn groove_depth_mm(&self, groove: usize) -> f64 {
        let g = &self.grooves[groove];
        self.surface_radius(g.centre_mm) - g.floor_radius_mm
    }

    /// Height of the groove cut above its floor at lateral offset `s` from the
    /// centre (floor, fillet, wall; infinite beyond a vertical wall), mm.
    fn cut_height(&self, g: &Groove, s: f64) -> f64 {
        let s = s.abs();
        if s <= g.fillet_start_mm {
            return 0.0;
        }
        let rho = self.params.grooves.fillet_mm;
        if s < g.fillet_end_mm {
            let d = s - g.fillet_start_mm;
            return rho - (rho * rho - d * d).max(0.0).sqrt();
        }
        let tan_d = self.tan_draft;
        if tan_d <= 0.0 {
            return f64::INFINITY;
        }
        g.fillet_end_height_mm + (s - g.fillet_end_mm) / tan_d
    }

    /// y of the wall top on one side (`side` −1 left, +1 right): where the
    /// wall meets the worn surface.
    fn wall_top(&self, gi: usize, side: f64) -> f64 {
        let g = self.grooves[gi];
        let tan_d = self.params.grooves.draft_deg.to_radians().tan();
        if tan_d <= 0.0 {
            return g.centre_mm + side * g.fillet_end_mm;
        }
        let f = |s: f64| {
            g.floor_radius_mm + self.cut_height(&g, s) - self.surface_radius(g.centre_mm + side * s)
        };
        let (mut lo, mut hi) = (
            g.fillet_end_mm,
            g.fillet_end_mm + 2.0 * self.params.new_depth_mm * tan_d + 1.0,
        );
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.0 { lo = mid } else { hi = mid }
        }
        g.centre_mm + side * 0.5 * (lo + hi)
    }

    /// Height of groove `gi`'s TWIs above its floor at angle `psi` (0 off a
    /// TWI), mm.
    pub fn twi_height(&self, gi: usize, psi: f64) -> f64 {
        let floor_r = self.grooves[gi].floor_radius_mm;
        let mut h = 0.0_f64;
        for t in self.groove_twis(gi) {
            let s = wrap_angle(psi - t.angle_rad).abs() * floor_r;
            h = h.max(ramped_height(s, t.length_mm, t.ramp_mm, t.height_mm));
        }
        h
    }

    /// Height of the snow or mud in groove `gi` above its floor at angle
    /// `psi` (0 where there is none), mm.
    pub fn fill_height(&self, gi: usize, psi: f64) -> f64 {
        let mut h = 0.0_f64;
        for f in self.fills.iter().filter(|f| f.groove == gi) {
            let s = wrap_angle(psi - f.angle_rad).abs() * self.grooves[gi].floor_radius_mm;
            h = h.max(ramped_height(s, f.length_mm, f.ramp_mm, f.height_mm));
        }
        h
    }

    /// Index of the rib zone at `y`: the number of groove centres left of it
    /// (0 and `grooves` are the shoulder ribs).
    fn zone(&self, y: f64) -> usize {
        self.grooves.iter().filter(|g| g.centre_mm < y).count()
    }

    /// Angular position within the pitch, in mm of arc at the outer radius,
    /// measured from the lateral groove's centre, in [−pitch/2, pitch/2).
    fn pitch_offset_mm(&self, psi: f64) -> (f64, f64) {
        let pitch_rad = TAU / self.pitch_count as f64;
        let r = self.spec.outer_radius_mm();
        let phase = (psi / pitch_rad + 0.5).rem_euclid(1.0) - 0.5;
        (phase * pitch_rad * r, pitch_rad * r)
    }

    /// Lateral-cut floor radius at (ψ, y) from lateral grooves and sipes, if
    /// the point lies in one.
    fn lateral_floor(&self, psi: f64, y: f64) -> Option<f64> {
        let (off, pitch) = self.pitch_offset_mm(psi);
        let zone = self.zone(y);
        let shoulders = zone == 0 || zone == self.grooves.len();
        let l = &self.params.lateral;
        let lateral_here = match l.ribs {
            LateralRibs::All => true,
            LateralRibs::Shoulders => shoulders,
            LateralRibs::None => false,
        };
        let mut floor: Option<f64> = None;
        if lateral_here && off.abs() < 0.5 * l.width_mm {
            floor = Some(self.new_surface_radius(y) - l.depth_mm);
        }
        let s = &self.params.sipes;
        for j in 0..s.per_pitch {
            let centre = pitch * (f64::from(j + 1) / f64::from(s.per_pitch + 1) - 0.5);
            let d = (off - centre + 0.5 * pitch).rem_euclid(pitch) - 0.5 * pitch;
            if d.abs() < 0.5 * s.width_mm {
                let f = self.new_surface_radius(y) - s.depth_mm;
                floor = Some(floor.map_or(f, |x| x.min(f)));
            }
        }
        floor
    }

    /// The tread radius function `r(ψ, y)` for `|y| ≤ tread_width/2`, mm, and
    /// the material of that point: the rubber (snow and mud ignored).
    pub fn tread_radius(&self, psi: f64, y: f64, twi: TwiMode) -> (f64, MaterialId) {
        self.radius_impl(psi, y, twi, false)
    }

    /// The visible surface's radius: [`Self::tread_radius`] with the grooves'
    /// snow or mud on top ([`MaterialId::Fill`] where it shows).
    pub fn visible_radius(&self, psi: f64, y: f64, twi: TwiMode) -> (f64, MaterialId) {
        self.radius_impl(psi, y, twi, !self.fills.is_empty())
    }

    fn radius_impl(&self, psi: f64, y: f64, twi: TwiMode, with_fill: bool) -> (f64, MaterialId) {
        let mut r = self.surface_radius(y);
        let mut mat = MaterialId::Tread;
        // Lateral grooves and sipes open into the main grooves' walls but
        // never cut their floor, fillets or TWIs.
        let on_floor = self
            .grooves
            .iter()
            .any(|g| (y - g.centre_mm).abs() < g.fillet_end_mm);
        if !on_floor && let Some(f) = self.lateral_floor(psi, y) {
            r = r.min(f);
        }
        let reach = 0.5 * self.params.grooves.width_mm + 1.0;
        for (gi, g) in self.grooves.iter().enumerate() {
            let s = y - g.centre_mm;
            if s.abs() > reach {
                continue;
            }
            let cut = self.cut_height(g, s);
            let raise = match twi {
                TwiMode::On => self.twi_height(gi, psi),
                TwiMode::Off => 0.0,
                TwiMode::Raised { groove, height_mm } if groove == gi => height_mm,
                TwiMode::Raised { .. } => 0.0,
            };
            let fill = if with_fill {
                self.fill_height(gi, psi)
            } else {
                0.0
            };
            let (h, m) = if fill > cut && fill >= raise {
                (fill, MaterialId::Fill)
            } else if raise > cut {
                (raise, MaterialId::Twi)
            } else {
                (cut, MaterialId::Groove)
            };
            let rg = g.floor_radius_mm + h;
            if rg < r {
                r = rg;
                mat = m;
            }
        }
        (r, mat)
    }

    /// Profile rows from the left rim over the tread to the right rim.
    fn profile_rows(&self) -> Vec<Row> {
        let p = &self.params;
        let half = p.tread_width_mm / 2.0;
        // Tread feature points (y, copies).
        let mut feats: Vec<(f64, u8)> = vec![(-half, 1), (half, 1)];
        let steps_at_walls = p.grooves.draft_deg <= 0.0;
        let rho = p.grooves.fillet_mm;
        let draft = p.grooves.draft_deg.to_radians();
        let lat_ribs = p.lateral.ribs;
        for (gi, g) in self.grooves.iter().enumerate() {
            let c = g.centre_mm;
            for (k, side) in [-1.0_f64, 1.0].into_iter().enumerate() {
                feats.push((g.wall_tops_mm[k], if steps_at_walls { 4 } else { 2 }));
                feats.push((c + side * g.fillet_start_mm, 1));
                if !steps_at_walls {
                    feats.push((c + side * g.fillet_end_mm, 1));
                }
                let arc = 0.5 * PI - draft;
                for j in 1..FILLET_SEGMENTS {
                    let a = arc * j as f64 / FILLET_SEGMENTS as f64;
                    feats.push((c + side * (g.fillet_start_mm + rho * a.sin()), 1));
                }
                // Kinks on the wall where the TWI tops and lateral floors meet it.
                let mut heights = vec![p.twi.nominal_height_mm];
                heights.extend(
                    self.fills
                        .iter()
                        .filter(|f| f.groove == gi)
                        .map(|f| f.height_mm),
                );
                let outer_wall =
                    (gi == 0 && side < 0.0) || (gi + 1 == self.grooves.len() && side > 0.0);
                if lat_ribs == LateralRibs::All
                    || (lat_ribs == LateralRibs::Shoulders && outer_wall)
                {
                    // The lateral floor lies `new_depth − lateral depth` above the groove floor.
                    heights.push(p.new_depth_mm - p.lateral.depth_mm);
                }
                for h in heights {
                    if let Some(s) = self.wall_offset_at_height(g, h) {
                        feats.push((c + side * s, 2));
                    }
                }
            }
            feats.push((c, 1));
        }
        feats.retain(|&(y, _)| y.abs() <= half);
        feats.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Fill long gaps (ribs) with single samples.
        let mut ys: Vec<(f64, u8)> = Vec::new();
        for (i, &(y, n)) in feats.iter().enumerate() {
            if let Some(&(prev, _)) = ys.last() {
                let gap: f64 = y - prev;
                let extra = (gap / RIB_ROW_SPACING_MM).ceil() as usize;
                for j in 1..extra {
                    ys.push((prev + gap * j as f64 / extra as f64, 1));
                }
                if gap <= 0.0 && i > 0 {
                    // Coincident features: keep the larger copy count.
                    if let Some(last) = ys.last_mut() {
                        last.1 = last.1.max(n);
                    }
                    continue;
                }
            }
            ys.push((y, n));
        }
        let mut rows = Vec::new();
        // Left sidewall and shoulder (y mirrored below).
        let fixed = self.fixed_profile();
        for &(y, r) in fixed.iter().rev() {
            rows.push(Row::Fixed { y: -y, r });
        }
        for (y, n) in ys {
            let sides: &[f64] = match n {
                1 => &[0.0],
                2 => &[-1.0, 1.0],
                _ => &[-1.0, -1.0, 1.0, 1.0],
            };
            for &side in sides {
                // The tread edges are evaluated inside the tread.
                let side = if y <= -half {
                    1.0
                } else if y >= half {
                    -1.0
                } else {
                    side
                };
                rows.push(Row::Tread { y, side });
            }
        }
        for &(y, r) in &fixed {
            rows.push(Row::Fixed { y, r });
        }
        rows
    }

    /// Lateral offset from a groove's centre where its wall is `h` above the
    /// floor, if the wall (not the vertical part) reaches that height.
    fn wall_offset_at_height(&self, g: &Groove, h: f64) -> Option<f64> {
        let tan_d = self.params.grooves.draft_deg.to_radians().tan();
        if tan_d <= 0.0
            || h <= g.fillet_end_height_mm
            || g.floor_radius_mm + h >= self.surface_radius(g.centre_mm)
        {
            return None;
        }
        Some(g.fillet_end_mm + (h - g.fillet_end_height_mm) * tan_d)
    }

    /// Right shoulder and sidewall as (y, r) from the tread edge to the rim
    /// flange (the left side is the mirror image).
    fn fixed_profile(&self) -> Vec<(f64, f64)> {
        let p = &self.params;
        let half = p.tread_width_mm / 2.0;
        let rho = p.shoulder_radius_mm;
        let r_edge = self.surface_radius(half);
        let mut pts = Vec::new();
        for j in 0..=SHOULDER_SEGMENTS {
            let a = 0.5 * PI * j as f64 / SHOULDER_SEGMENTS as f64;
            pts.push((half + rho * a.sin(), r_edge - rho + rho * a.cos()));
        }
        let (y_top, r_top) = (half + rho, r_edge - rho);
        let r_rim = self.spec.rim_radius_mm() + RIM_FLANGE_MM;
        let y_rim = 0.45 * self.spec.section_width_mm;
        // Bulge so the widest point reaches the section width.
        let bulge = (0.5 * self.spec.section_width_mm - 0.5 * (y_top + y_rim)).max(0.0);
        for j in 1..=SIDEWALL_SEGMENTS {
            let s = j as f64 / SIDEWALL_SEGMENTS as f64;
            pts.push((
                y_top + (y_rim - y_top) * s + bulge * (PI * s).sin(),
                r_top + (r_rim - r_top) * s,
            ));
        }
        pts
    }

    /// Angular columns (ψ, side) over [0, 2π).
    fn columns(&self) -> Vec<(f64, f64)> {
        let mut feats: Vec<(f64, u8)> = Vec::new();
        let pitch_rad = TAU / self.pitch_count as f64;
        let r_out = self.spec.outer_radius_mm();
        let l = &self.params.lateral;
        let s = &self.params.sipes;
        for k in 0..self.pitch_count {
            let c = k as f64 * pitch_rad;
            if l.ribs != LateralRibs::None {
                let hw = 0.5 * l.width_mm / r_out;
                feats.push((c - hw, 4));
                feats.push((c + hw, 4));
            }
            for j in 0..s.per_pitch {
                let sc = c + pitch_rad * f64::from(j + 1) / f64::from(s.per_pitch + 1);
                let hw = 0.5 * s.width_mm / r_out;
                feats.push((sc - hw, 2));
                feats.push((sc + hw, 2));
            }
        }
        let ramped = self
            .twis
            .iter()
            .map(|t| (t.groove, t.angle_rad, t.length_mm, t.ramp_mm))
            .chain(
                self.fills
                    .iter()
                    .map(|f| (f.groove, f.angle_rad, f.length_mm, f.ramp_mm)),
            );
        for (gi, angle, length, ramp) in ramped {
            let fr = self.grooves[gi].floor_radius_mm;
            let half = 0.5 * length / fr;
            let plateau = (0.5 * length - ramp) / fr;
            for d in [-half, -plateau, plateau, half] {
                feats.push((angle + d, 2));
            }
        }
        let mut feats: Vec<(f64, u8)> = feats
            .into_iter()
            .map(|(a, n)| (a.rem_euclid(TAU), n))
            .collect();
        feats.sort_by(|a, b| a.0.total_cmp(&b.0));
        feats.dedup_by(|b, a| {
            if (b.0 - a.0).abs() < 1e-15 {
                a.1 = a.1.max(b.1);
                true
            } else {
                false
            }
        });
        let max_step = self.max_column_step_rad();
        let mut cols: Vec<(f64, u8)> = Vec::new();
        if feats.is_empty() {
            feats.push((0.0, 1));
        }
        let n = feats.len();
        for i in 0..n {
            let (a, c) = feats[i];
            cols.push((a, c));
            let next = if i + 1 < n {
                feats[i + 1].0
            } else {
                feats[0].0 + TAU
            };
            let gap = next - a;
            let extra = (gap / max_step).ceil() as usize;
            for j in 1..extra {
                cols.push((a + gap * j as f64 / extra as f64, 1));
            }
        }
        let mut out = Vec::new();
        for (a, n) in cols {
            let sides: &[f64] = match n {
                1 => &[0.0],
                2 => &[-1.0, 1.0],
                _ => &[-1.0, -1.0, 1.0, 1.0],
            };
            for &side in sides {
                out.push((a, side));
            }
        }
        out
    }

    /// Largest angular column spacing allowed by the silhouette tolerance:
    /// `R_max·(1 − cos(Δψ/2)) = 0.004 mm`.
    pub fn max_column_step_rad(&self) -> f64 {
        2.0 * (1.0 - SAGITTA_TARGET_MM / self.spec.outer_radius_mm()).acos()
    }

    /// Largest silhouette error of the mesh's angular sampling: the sagitta
    /// `R_max·(1 − cos(Δψ/2))` of the widest gap between columns, mm.
    pub fn max_silhouette_error_mm(&self) -> f64 {
        let cols = self.columns();
        let mut max_gap = 0.0_f64;
        for i in 0..cols.len() {
            let next = if i + 1 < cols.len() {
                cols[i + 1].0
            } else {
                cols[0].0 + TAU
            };
            max_gap = max_gap.max(next - cols[i].0);
        }
        self.spec.outer_radius_mm() * (1.0 - (0.5 * max_gap).cos())
    }

    /// Triangle mesh of the whole tire in the tire frame (mm), counter-
    /// clockwise outward faces, area-weighted vertex normals, per-vertex
    /// materials.
    pub fn mesh(&self) -> Mesh {
        let rows = self.profile_rows();
        let cols = self.columns();
        let (nr, nc) = (rows.len(), cols.len());
        let mut pos: Vec<[f64; 3]> = Vec::with_capacity(nr * nc);
        let mut mesh = Mesh::default();
        mesh.materials.reserve(nr * nc);
        for &(psi, cside) in &cols {
            let (sin_p, cos_p) = psi.sin_cos();
            let psi_eval = psi + cside * EDGE_EPS_RAD;
            for row in &rows {
                let (y, r, m) = match *row {
                    Row::Fixed { y, r } => (y, r, MaterialId::Sidewall),
                    Row::Tread { y, side } => {
                        let (r, m) =
                            self.visible_radius(psi_eval, y + side * EDGE_EPS_MM, TwiMode::On);
                        (y, r, m)
                    }
                };
                pos.push([r * cos_p, y, r * sin_p]);
                mesh.materials.push(m as u8);
            }
        }
        let idx = |c: usize, r: usize| (c * nr + r) as u32;
        let mut normals = vec![[0.0_f64; 3]; pos.len()];
        let mut tri = |a: u32, b: u32, c: u32, mesh: &mut Mesh| {
            let (pa, pb, pc) = (pos[a as usize], pos[b as usize], pos[c as usize]);
            let u = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
            let v = [pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]];
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let area2 = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if area2 < DEGENERATE_AREA2_MM2 {
                return;
            }
            for &i in &[a, b, c] {
                for k in 0..3 {
                    normals[i as usize][k] += n[k];
                }
            }
            mesh.indices.extend_from_slice(&[a, b, c]);
        };
        for ci in 0..nc {
            let cn = (ci + 1) % nc;
            for ri in 0..nr - 1 {
                // ∂row × ∂ψ points outward (module doc), hence this order.
                let (a, b, c, d) = (idx(ci, ri), idx(ci, ri + 1), idx(cn, ri), idx(cn, ri + 1));
                tri(a, b, c, &mut mesh);
                tri(c, b, d, &mut mesh);
            }
        }
        mesh.positions = pos
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect();
        mesh.normals = normals
            .iter()
            .zip(&pos)
            .map(|(n, p)| {
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if len > 0.0 {
                    [
                        (n[0] / len) as f32,
                        (n[1] / len) as f32,
                        (n[2] / len) as f32,
                    ]
                } else {
                    // Only in degenerate triangles: use the radial direction.
                    let rl = (p[0] * p[0] + p[2] * p[2]).sqrt().max(f64::MIN_POSITIVE);
                    [(p[0] / rl) as f32, 0.0, (p[2] / rl) as f32]
                }
            })
            .collect();
        mesh
    }
}

/// One profile row of the mesh grid.
#[derive(Debug, Clone, Copy)]
enum Row {
    /// Tread row evaluated through the radius function, one-sided by `side`.
    Tread { y: f64, side: f64 },
    /// Shoulder or sidewall point independent of ψ.
    Fixed { y: f64, r: f64 },
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;

    fn setup_i() -> TireGeometry {
        let spec = TireSpec::parse("205/50 R17").unwrap();
        let params = TreadParams::passenger(&spec, 6.0);
        TireGeometry::new(spec, params).unwrap()
    }

    #[test]
    fn iso_size_maths() {
        let s = TireSpec::parse("205/50 R17").unwrap();
        assert_eq!(
            (s.section_width_mm, s.aspect_ratio, s.rim_in),
            (205.0, 50.0, 17.0)
        );
        assert!((s.sidewall_mm() - 102.5).abs() < 1e-12);
        assert!((s.outer_diameter_mm() - 636.8).abs() < 1e-9);
        let m = TireSpec::parse("185/60R14").unwrap();
        assert!((m.outer_diameter_mm() - (2.0 * 111.0 + 355.6)).abs() < 1e-9);
        let z = TireSpec::parse(" 225/50 ZR17 ").unwrap();
        assert!((z.outer_radius_mm() - 328.4).abs() < 1e-9);
    }

    #[test]
    fn malformed_sizes_name_the_value() {
        for bad in [
            "205-50 R17",
            "205/50 17",
            "abc/50 R17",
            "205/ R17",
            "205/50 R",
            "20/50 R17",
            "205/50 R17x",
        ] {
            let e = TireSpec::parse(bad).unwrap_err();
            assert!(matches!(e, SimError::TireSize { .. }), "{bad}");
            assert!(e.to_string().contains(bad), "{e}");
        }
    }

    #[test]
    fn groove_depth_and_twi_placement() {
        let g = setup_i();
        assert_eq!(g.grooves().len(), 4);
        for gi in 0..4 {
            assert!((g.groove_depth_mm(gi) - 6.0).abs() < 1e-9);
            let c = g.grooves()[gi].centre_mm;
            // Floor at the centre off a TWI, surface on the rib beside.
            let (r, m) = g.tread_radius(0.3, c, TwiMode::On);
            assert!((r - g.grooves()[gi].floor_radius_mm).abs() < 1e-12);
            assert_eq!(m, MaterialId::Groove);
            let twis: Vec<_> = g.groove_twis(gi).collect();
            assert_eq!(twis.len(), 6);
            for (k, t) in twis.iter().enumerate() {
                // Equally spaced.
                let expected = wrap_angle(TAU * k as f64 / 6.0);
                assert!((t.angle_rad - expected).abs() < 1e-12);
                let (r, m) = g.tread_radius(t.angle_rad, c, TwiMode::On);
                assert!((r - g.grooves()[gi].floor_radius_mm - 1.6).abs() < 1e-12);
                assert_eq!(m, MaterialId::Twi);
                // Half-way up the ramp, and zero beyond the TWI's length.
                let fr = g.grooves()[gi].floor_radius_mm;
                let mid_ramp = t.angle_rad + (6.0 - 1.25) / fr;
                assert!((g.twi_height(gi, mid_ramp) - 0.8).abs() < 1e-9);
                assert_eq!(g.twi_height(gi, t.angle_rad + 6.001 / fr), 0.0);
            }
        }
    }

    #[test]
    fn twis_are_flush_at_the_legal_minimum() {
        let spec = TireSpec::parse("205/50 R17").unwrap();
        let mut params = TreadParams::passenger(&spec, 1.6);
        params.twi.heights_mm[1][0] = 1.65;
        let g = TireGeometry::new(spec, params).unwrap();
        let c = g.grooves()[1].centre_mm;
        let (r, _) = g.tread_radius(0.0, c, TwiMode::On);
        assert!(
            (r - g.surface_radius(c)).abs() < 1e-9,
            "TWI must not stand above the worn surface"
        );
    }

    #[test]
    fn impossible_geometry_is_rejected() {
        let spec = TireSpec::parse("205/50 R17").unwrap();
        let deep = TreadParams::passenger(&spec, 9.0);
        let e = TireGeometry::new(spec.clone(), deep).unwrap_err();
        assert!(e.to_string().contains("tire.depth_mm"), "{e}");
        let mut wide = TreadParams::passenger(&spec, 6.0);
        wide.grooves.width_mm = 40.0;
        let e = TireGeometry::new(spec.clone(), wide).unwrap_err();
        assert!(e.to_string().contains("tire.grooves.width_mm"), "{e}");
        let mut fillet = TreadParams::passenger(&spec, 6.0);
        fillet.grooves.fillet_mm = 5.0;
        assert!(TireGeometry::new(spec, fillet).is_err());
    }

    #[test]
    fn uneven_wear_tilts_the_groove_depths_linearly() {
        let spec = TireSpec::parse("205/50 R17").unwrap();
        let mut p = TreadParams::passenger(&spec, 6.0);
        p.wear_gradient_mm = 0.8;
        p.wear_reference_y_mm = p.grooves.centres_mm[1];
        let g = TireGeometry::new(spec.clone(), p.clone()).unwrap();
        let c: Vec<f64> = g.grooves().iter().map(|gr| gr.centre_mm).collect();
        let d: Vec<f64> = (0..4).map(|i| g.groove_depth_mm(i)).collect();
        // The reference (centred) groove keeps depth_mm, the last is 0.8 mm
        // deeper than the first, and depth is linear in the centre's y.
        assert!((d[1] - 6.0).abs() < 1e-12, "{d:?}");
        assert!((d[3] - d[0] - 0.8).abs() < 1e-12, "{d:?}");
        for i in 0..4 {
            let lin = 6.0 + 0.8 * (c[i] - c[1]) / (c[3] - c[0]);
            assert!((d[i] - lin).abs() < 1e-12, "groove {i}: {} vs {lin}", d[i]);
            // The floor stays where the new tread put it; the radius function
            // has it at the centre and the worn surface on the rib beside.
            let (r, m) = g.tread_radius(0.3, c[i], TwiMode::On);
            assert!((r - g.grooves()[i].floor_radius_mm).abs() < 1e-12);
            assert_eq!(m, MaterialId::Groove);
            // (Inner ribs: the shoulder ribs carry lateral grooves.)
            if i < 3 {
                let rib = g.grooves()[i].wall_tops_mm[1] + 1.0;
                let r = g.tread_radius(0.3, rib, TwiMode::Off).0;
                assert!(
                    (r - g.surface_radius(rib)).abs() < 1e-12,
                    "rib right of {i}: {r}"
                );
            }
        }
        // The wheel rests on the worn crown's highest point.
        let half = 0.5 * p.tread_width_mm;
        let sampled = (0..=2000)
            .map(|k| g.surface_radius(-half + p.tread_width_mm * f64::from(k) / 2000.0))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(g.max_radius_mm() >= sampled - 1e-12);
        assert!(g.max_radius_mm() - sampled < 1e-6);
        assert!(g.max_radius_mm() > g.surface_radius(0.0));
        // TWIs are still flush at 1.6 mm where the groove wears down to it.
        let mut flush = TreadParams::passenger(&spec, 1.7);
        flush.wear_gradient_mm = -0.3;
        flush.wear_reference_y_mm = flush.grooves.centres_mm[0];
        let gf = TireGeometry::new(spec.clone(), flush).unwrap();
        assert!(gf.groove_depth_mm(3) < 1.6);
        let c3 = gf.grooves()[3].centre_mm;
        let (r, _) = gf.tread_radius(0.0, c3, TwiMode::On);
        assert!((r - gf.surface_radius(c3)).abs() < 1e-12);
        check_mesh_exact(&g);
        // Impossible: the worn surface above the new tread, or one groove.
        let mut high = p.clone();
        high.wear_gradient_mm = 5.0;
        let e = TireGeometry::new(spec.clone(), high).unwrap_err();
        assert!(e.to_string().contains("tire.wear_gradient_mm"), "{e}");
        let mut one = p;
        one.grooves.centres_mm = vec![0.0];
        one.twi.heights_mm = vec![vec![1.6; 6]];
        let e = TireGeometry::new(spec, one).unwrap_err();
        assert!(e.to_string().contains("two grooves"), "{e}");
    }

    #[test]
    fn fill_shows_in_the_visible_surface_and_mesh_but_not_in_the_rubber() {
        let g = setup_i();
        let gr = g.grooves()[1];
        let fill = GrooveFill {
            groove: 1,
            angle_rad: 0.5,
            length_mm: 40.0,
            ramp_mm: 3.0,
            height_mm: 2.0,
        };
        let g = g.with_fills(vec![fill]).unwrap();
        let c = gr.centre_mm;
        // On the plateau: the fill's top, material Fill; the rubber is the floor.
        let (r, m) = g.visible_radius(0.5, c, TwiMode::On);
        assert!((r - gr.floor_radius_mm - 2.0).abs() < 1e-12);
        assert_eq!(m, MaterialId::Fill);
        assert!((g.tread_radius(0.5, c, TwiMode::On).0 - gr.floor_radius_mm).abs() < 1e-12);
        assert!((g.groove_depth_mm(1) - 6.0).abs() < 1e-12);
        // Half-way up a ramp, beyond the stretch, and in another groove.
        let mid_ramp = 0.5 + (20.0 - 1.5) / gr.floor_radius_mm;
        assert!((g.fill_height(1, mid_ramp) - 1.0).abs() < 1e-9);
        assert_eq!(g.fill_height(1, 0.5 + 20.01 / gr.floor_radius_mm), 0.0);
        assert_eq!(g.fill_height(2, 0.5), 0.0);
        // Between the walls at the fill's height it spans the groove.
        let s = g.wall_offset_at_height(&gr, 2.0).unwrap();
        assert_eq!(
            g.visible_radius(0.5, c + 0.99 * s, TwiMode::On).1,
            MaterialId::Fill
        );
        let mesh = g.mesh();
        assert!(mesh.materials.contains(&(MaterialId::Fill as u8)));
        check_mesh_exact(&g);
        // A fill over a TWI covers it where it is higher.
        let over_twi = setup_i()
            .with_fills(vec![GrooveFill {
                angle_rad: 0.0,
                height_mm: 2.5,
                ..fill
            }])
            .unwrap();
        assert_eq!(
            over_twi.visible_radius(0.0, c, TwiMode::On).1,
            MaterialId::Fill
        );
        for bad in [
            GrooveFill { groove: 7, ..fill },
            GrooveFill {
                height_mm: 0.0,
                ..fill
            },
            GrooveFill {
                ramp_mm: 25.0,
                ..fill
            },
        ] {
            let e = setup_i().with_fills(vec![bad]).unwrap_err();
            assert!(e.to_string().contains("effects.fill"), "{e}");
        }
    }

    #[test]
    fn silhouette_error_below_tolerance() {
        let g = setup_i();
        let e = g.max_silhouette_error_mm();
        assert!(e < SILHOUETTE_TOLERANCE_MM, "sagitta {e} mm");
        // And the mesh really is that close: chord midpoints of the crown row.
        let mesh = g.mesh();
        let mut worst = 0.0_f64;
        // The tread row nearest the crown centre.
        let y_row = mesh
            .positions
            .iter()
            .map(|p| p[1])
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap();
        let mut crown: Vec<(f64, f64)> = mesh
            .positions
            .iter()
            .filter(|p| p[1] == y_row)
            .map(|p| {
                (
                    f64::from(p[2]).atan2(f64::from(p[0])),
                    f64::from(p[0]).hypot(f64::from(p[2])),
                )
            })
            .collect();
        crown.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(crown.len() > 600);
        let r_true = g.surface_radius(f64::from(y_row));
        for w in crown.windows(2) {
            if (w[0].1 - r_true).abs() > 1e-3 || (w[1].1 - r_true).abs() > 1e-3 {
                continue; // a sipe or groove column
            }
            let da = w[1].0 - w[0].0;
            let mid = 0.5 * (w[0].1 + w[1].1) * (0.5 * da).cos();
            worst = worst.max(r_true - mid);
        }
        assert!(
            worst < SILHOUETTE_TOLERANCE_MM && worst > 0.0,
            "mesh chord error {worst}"
        );
    }

    #[test]
    fn mesh_is_outward_and_reasonably_sized() {
        let g = setup_i();
        let mesh = g.mesh();
        let n = mesh.positions.len();
        assert!(n < 400_000, "{n} vertices");
        assert_eq!(mesh.normals.len(), n);
        assert_eq!(mesh.materials.len(), n);
        assert!(mesh.indices.iter().all(|&i| (i as usize) < n));
        // Crown vertices' normals point away from the axis, face winding agrees.
        let mut checked = 0;
        for t in mesh.indices.chunks(3).step_by(97) {
            let p: Vec<[f64; 3]> = t
                .iter()
                .map(|&i| mesh.positions[i as usize].map(f64::from))
                .collect();
            let u = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
            let v = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
            let nrm = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let all_tread = t
                .iter()
                .all(|&i| mesh.materials[i as usize] == MaterialId::Tread as u8);
            let radial = [p[0][0], 0.0, p[0][2]];
            let rlen = (radial[0] * radial[0] + radial[2] * radial[2]).sqrt();
            if all_tread
                && p.iter().all(|q| q[1].abs() < 10.0)
                && rlen > g.surface_radius(10.0) - 1e-3
            {
                let dot = nrm[0] * radial[0] + nrm[2] * radial[2];
                assert!(dot > 0.0, "inward face");
                let vn = mesh.normals[t[0] as usize];
                assert!(f64::from(vn[0]) * radial[0] + f64::from(vn[2]) * radial[2] > 0.0);
                checked += 1;
            }
        }
        assert!(checked > 10);
        for m in [
            MaterialId::Tread,
            MaterialId::Groove,
            MaterialId::Twi,
            MaterialId::Sidewall,
        ] {
            assert!(mesh.materials.contains(&(m as u8)), "{m:?} missing");
        }
    }

    #[test]
    fn mesh_is_exact_at_features() {
        let spec = TireSpec::parse("225/50 R17").unwrap();
        let mut vertical = TreadParams::passenger(&spec, 3.2);
        vertical.grooves.draft_deg = 0.0;
        vertical.lateral.ribs = LateralRibs::All;
        vertical.sipes.per_pitch = 2;
        for g in [setup_i(), TireGeometry::new(spec, vertical).unwrap()] {
            check_mesh_exact(&g);
        }
    }

    fn check_mesh_exact(g: &TireGeometry) {
        let mesh = g.mesh();
        assert!(g.max_silhouette_error_mm() < SILHOUETTE_TOLERANCE_MM);
        // Every vertex on a tread row lies on the radius function evaluated
        // at (or beside) its own coordinates.
        let half = g.params.tread_width_mm / 2.0;
        let mut on_twi_top = 0;
        for (p, &m) in mesh.positions.iter().zip(&mesh.materials).step_by(7) {
            let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            if y.abs() > half - 1e-3 || m == MaterialId::Sidewall as u8 {
                continue;
            }
            let psi = z.atan2(x);
            let r = x.hypot(z);
            // The vertex must lie between the surface's one-sided values
            // around its (f32-rounded) coordinates: on it where smooth, on
            // the wall where the surface steps.
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for dp in [-1e-7, 0.0, 1e-7] {
                for dy in [-1e-5, 0.0, 1e-5] {
                    let v = g.visible_radius(psi + dp, y + dy, TwiMode::On).0;
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
            let ok = r > lo - 2e-4 && r < hi + 2e-4;
            assert!(ok, "vertex {p:?} off the surface");
            if m == MaterialId::Twi as u8 && (r - g.grooves()[0].floor_radius_mm - 1.6).abs() < 1e-3
            {
                on_twi_top += 1;
            }
        }
        assert!(on_twi_top > 0);
        // Feature edges are vertices: each groove's wall tops on the worn
        // surface, and each TWI's plateau ends at plateau height.
        let has_vertex = |y: f64, psi: Option<f64>, r: f64| {
            mesh.positions.iter().any(|p| {
                let (x, py, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
                (py - y).abs() < 1e-4
                    && (x.hypot(z) - r).abs() < 1e-3
                    && psi.is_none_or(|a| wrap_angle(z.atan2(x) - a).abs() < 1e-6)
            })
        };
        for (gi, gr) in g.grooves().iter().enumerate() {
            for y in gr.wall_tops_mm {
                assert!(
                    has_vertex(y, None, g.surface_radius(y)),
                    "groove {gi} wall top {y}"
                );
            }
            for t in g.groove_twis(gi) {
                let plateau = (0.5 * t.length_mm - t.ramp_mm) / gr.floor_radius_mm;
                for a in [t.angle_rad - plateau, t.angle_rad + plateau] {
                    let top =
                        (gr.floor_radius_mm + t.height_mm).min(g.surface_radius(gr.centre_mm));
                    assert!(
                        has_vertex(gr.centre_mm, Some(a), top),
                        "TWI {} of groove {gi}",
                        t.index
                    );
                }
            }
        }
    }
}
