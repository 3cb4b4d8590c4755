//! The ISO size and the tread parameters a scenario gives (module doc of
//! [`crate::tire`]).

use serde::{Deserialize, Serialize};

use crate::error::SimError;

use super::{NEW_TREAD_DEPTH_MM, TWI_HEIGHT_MM};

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
