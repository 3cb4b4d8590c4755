//! The validated tire and its exact radius function `r(ψ, y)` (module doc
//! of [`crate::tire`]): grooves, TWIs, lateral grooves, sipes, fills, wear.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::scene::MaterialId;

use super::*;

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
pub(super) fn ramped_height(s_mm: f64, length_mm: f64, ramp_mm: f64, height_mm: f64) -> f64 {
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
    pub(super) grooves: Vec<Groove>,
    pub(super) twis: Vec<Twi>,
    pub(super) pitch_count: usize,
    /// tan(draft), cached for the radius function's inner loop.
    pub(super) tan_draft: f64,
    /// Uneven-wear slope `g / (y_last − y_first)` (0 with even wear).
    pub(super) wear_slope: f64,
    /// y of the worn crown's highest point (the wheel rests on it), mm.
    pub(super) crown_y_mm: f64,
    /// Snow or mud in the grooves (not rubber).
    pub(super) fills: Vec<GrooveFill>,
}

pub(super) fn geometry_err(key: &str, message: String) -> SimError {
    SimError::Geometry {
        key: key.to_string(),
        message,
    }
}

/// Slope of the uneven wear, `g / (y_last − y_first)` (module doc), after
/// checking that the worn surface stays at or below the new one across the
/// tread and every groove keeps a positive depth.
pub(super) fn uneven_wear_slope(p: &TreadParams) -> Result<f64, SimError> {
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
    pub(super) fn highest_crown_y(&self) -> f64 {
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
    pub(super) fn cut_height(&self, g: &Groove, s: f64) -> f64 {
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
    pub(super) fn wall_top(&self, gi: usize, side: f64) -> f64 {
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
    pub(super) fn zone(&self, y: f64) -> usize {
        self.grooves.iter().filter(|g| g.centre_mm < y).count()
    }

    /// Angular position within the pitch, in mm of arc at the outer radius,
    /// measured from the lateral groove's centre, in [−pitch/2, pitch/2).
    pub(super) fn pitch_offset_mm(&self, psi: f64) -> (f64, f64) {
        let pitch_rad = TAU / self.pitch_count as f64;
        let r = self.spec.outer_radius_mm();
        let phase = (psi / pitch_rad + 0.5).rem_euclid(1.0) - 0.5;
        (phase * pitch_rad * r, pitch_rad * r)
    }

    /// Lateral-cut floor radius at (ψ, y) from lateral grooves and sipes, if
    /// the point lies in one.
    pub(super) fn lateral_floor(&self, psi: f64, y: f64) -> Option<f64> {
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

    pub(super) fn radius_impl(
        &self,
        psi: f64,
        y: f64,
        twi: TwiMode,
        with_fill: bool,
    ) -> (f64, MaterialId) {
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
}
