//! The scenario file as written (DESIGN.md "Scenario file"; the keys and
//! defaults in `docs/scenario.md`): serde structs with `deny_unknown_fields`
//! and a default for every key, read from the merged, swept tree by
//! [`super::de`]. Integers are read as `i64` and range-checked by
//! [`Document::check`], so a message names the accepted range. `[effects]`
//! is read per sequence by [`super::draw`], `[sweep]` and `extends` by the
//! loader.

use std::collections::BTreeMap;
use std::path::Path;

use serde::de::IgnoredAny;
use serde::ser::SerializeStruct;
use serde::{Deserialize, Serialize};

use super::param::{Param, Pick};
use super::params::{MotionMode, SpeedProfile, Surface};
use super::tree::Origin;
use crate::effects::tolerance::TwiLimit;
use crate::error::SimError;
use crate::tire::{LateralRibs, NEW_TREAD_DEPTH_MM, TWI_HEIGHT_MM, TireSpec};

/// Default scenario seed.
pub(super) const DEFAULT_SEED: i64 = 2022;
/// Default sequences per sweep cell.
const DEFAULT_SEQUENCES: i64 = 20;

/// A whole scenario file (one sweep cell of it).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct Document {
    pub name: Option<String>,
    pub description: String,
    pub seed: i64,
    pub sequences: i64,
    /// Read by the loader ([`super::extends`]).
    pub extends: IgnoredAny,
    /// Read by the loader ([`super::tree::flatten_sweep`]).
    pub sweep: IgnoredAny,
    pub tire: TireTable,
    pub camera: CameraTable,
    pub motion: MotionTable,
    pub light: LightTable,
    pub scene: SceneTable,
    pub render: RenderTable,
    /// Read per sequence ([`super::draw`]).
    pub effects: IgnoredAny,
}

impl Default for Document {
    fn default() -> Self {
        Self {
            name: None,
            description: String::new(),
            seed: DEFAULT_SEED,
            sequences: DEFAULT_SEQUENCES,
            extends: IgnoredAny,
            sweep: IgnoredAny,
            tire: TireTable::default(),
            camera: CameraTable::default(),
            motion: MotionTable::default(),
            light: LightTable::default(),
            scene: SceneTable::default(),
            render: RenderTable::default(),
            effects: IgnoredAny,
        }
    }
}

/// `[tire]` with its sub-tables.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct TireTable {
    pub size: String,
    pub depth_mm: Param,
    pub new_depth_mm: Param,
    /// Default: the size's passenger tread width.
    pub tread_width_mm: Option<Param>,
    pub crown_drop_mm: Param,
    pub shoulder_radius_mm: Param,
    pub pitch_mm: Param,
    pub wear_gradient_mm: Param,
    pub grooves: GroovesTable,
    pub lateral: LateralTable,
    pub sipes: SipesTable,
    pub twi: TwiTable,
}

impl Default for TireTable {
    fn default() -> Self {
        Self {
            size: "205/50 R17".into(),
            depth_mm: Param::fixed(6.0),
            new_depth_mm: Param::fixed(NEW_TREAD_DEPTH_MM),
            tread_width_mm: None,
            crown_drop_mm: Param::fixed(3.0),
            shoulder_radius_mm: Param::fixed(12.0),
            pitch_mm: Param::fixed(32.0),
            wear_gradient_mm: Param::fixed(0.0),
            grooves: GroovesTable::default(),
            lateral: LateralTable::default(),
            sipes: SipesTable::default(),
            twi: TwiTable::default(),
        }
    }
}

/// `[tire.grooves]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct GroovesTable {
    /// Default: the passenger layout scaled to the tread width.
    pub centres_mm: Option<Vec<Param>>,
    pub width_mm: Param,
    pub draft_deg: Param,
    pub fillet_mm: Param,
}

impl Default for GroovesTable {
    fn default() -> Self {
        Self {
            centres_mm: None,
            width_mm: Param::fixed(9.5),
            draft_deg: Param::fixed(8.0),
            fillet_mm: Param::fixed(1.2),
        }
    }
}

/// `[tire.lateral]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct LateralTable {
    pub width_mm: Param,
    pub depth_mm: Param,
    pub ribs: Pick<LateralRibs>,
}

impl Default for LateralTable {
    fn default() -> Self {
        Self {
            width_mm: Param::fixed(5.0),
            depth_mm: Param::fixed(6.5),
            ribs: Pick::Fixed(LateralRibs::Shoulders),
        }
    }
}

/// `[tire.sipes]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct SipesTable {
    pub per_pitch: i64,
    pub width_mm: Param,
    pub depth_mm: Param,
}

impl Default for SipesTable {
    fn default() -> Self {
        Self {
            per_pitch: 1,
            width_mm: Param::fixed(0.4),
            depth_mm: Param::fixed(5.0),
        }
    }
}

/// `[tire.twi]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct TwiTable {
    pub count: i64,
    pub length_mm: Param,
    pub ramp_mm: Param,
    pub height_mm: Param,
    pub deviation_mean_mm: Param,
    pub deviation_sd_mm: Param,
    pub limit: Pick<TwiLimit>,
    pub phase_deg: Param,
}

impl Default for TwiTable {
    fn default() -> Self {
        Self {
            count: 6,
            length_mm: Param::fixed(12.0),
            ramp_mm: Param::fixed(2.5),
            height_mm: Param::fixed(TWI_HEIGHT_MM),
            deviation_mean_mm: Param::fixed(0.0),
            deviation_sd_mm: Param::fixed(0.025),
            limit: Pick::Fixed(TwiLimit::None),
            phase_deg: Param::fixed(0.0),
        }
    }
}

/// `[camera]` with `[camera.tilt_deg]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct CameraTable {
    pub width: i64,
    pub height: i64,
    pub hfov_deg: Param,
    /// Brown–Conrady `[k1, k2, p1, p2, k3]`.
    pub dist: Vec<Param>,
    pub height_mm: Param,
    pub groove: i64,
    pub tilt_deg: TiltTable,
}

impl Default for CameraTable {
    fn default() -> Self {
        Self {
            width: 1920,
            height: 1080,
            hfov_deg: Param::fixed(65.0),
            dist: vec![Param::fixed(0.0); 5],
            height_mm: Param::fixed(200.0),
            groove: 1,
            tilt_deg: TiltTable::default(),
        }
    }
}

/// `[camera.tilt_deg]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct TiltTable {
    pub pitch: Param,
    pub yaw: Param,
    pub roll: Param,
}

impl Default for TiltTable {
    fn default() -> Self {
        Self {
            pitch: Param::fixed(0.0),
            yaw: Param::fixed(0.0),
            roll: Param::fixed(0.0),
        }
    }
}

/// `[motion]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct MotionTable {
    pub mode: Pick<MotionMode>,
    pub speed_kmh: Param,
    pub fps: Param,
    pub frames: i64,
    pub twi_pass_at: Param,
    pub passing_twi: i64,
    pub steer_deg: Param,
    pub profile: Pick<SpeedProfile>,
    pub profile_at: Param,
    pub accel_mps2: Param,
    pub twi_windows: i64,
    /// Left out of the manifest while 0, so that a dataset rendered before
    /// the key existed still resumes.
    #[serde(skip_serializing_if = "Param::is_zero")]
    pub twi_window_mm: Param,
}

impl Default for MotionTable {
    fn default() -> Self {
        Self {
            mode: Pick::Fixed(MotionMode::TurnInPlace),
            speed_kmh: Param::fixed(0.5),
            fps: Param::fixed(30.0),
            frames: 48,
            twi_pass_at: Param::fixed(0.5),
            passing_twi: 0,
            steer_deg: Param::fixed(0.0),
            profile: Pick::Fixed(SpeedProfile::Constant),
            profile_at: Param::fixed(0.3),
            accel_mps2: Param::fixed(1.0),
            twi_windows: 0,
            twi_window_mm: Param::fixed(0.0),
        }
    }
}

/// `[light]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct LightTable {
    pub sun_elevation_deg: Param,
    pub sun_azimuth_deg: Param,
    pub sun_intensity: Param,
    pub ambient: Param,
    pub exposure: Param,
    pub illuminator: Param,
}

impl Default for LightTable {
    fn default() -> Self {
        Self {
            sun_elevation_deg: Param::fixed(45.0),
            sun_azimuth_deg: Param::fixed(0.0),
            sun_intensity: Param::fixed(0.0),
            ambient: Param::fixed(1.0),
            exposure: Param::fixed(1.0),
            illuminator: Param::fixed(0.0),
        }
    }
}

/// `[scene]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct SceneTable {
    pub surface: Pick<Surface>,
    pub arch: bool,
}

impl Default for SceneTable {
    fn default() -> Self {
        Self {
            surface: Pick::Fixed(Surface::Floor),
            arch: false,
        }
    }
}

/// `[render]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RenderTable {
    pub supersample: i64,
    pub write_depth: bool,
    pub write_mask: bool,
}

impl Default for RenderTable {
    fn default() -> Self {
        Self {
            supersample: 4,
            write_depth: false,
            write_mask: false,
        }
    }
}

/// Integer keys and their accepted ranges.
const INT_RANGES: &[(&str, i64, i64)] = &[
    ("seed", 0, i64::MAX),
    ("sequences", 1, 1_000_000),
    ("tire.sipes.per_pitch", 0, 4),
    ("tire.twi.count", 1, 12),
    ("camera.width", 16, 16384),
    ("camera.height", 16, 16384),
    ("camera.groove", 0, 5),
    ("motion.frames", 1, 1_000_000),
    ("motion.passing_twi", 0, 11),
    ("motion.twi_windows", 0, 64),
    ("render.supersample", 1, 16),
];

impl Document {
    fn int(&self, key: &str) -> i64 {
        match key {
            "seed" => self.seed,
            "sequences" => self.sequences,
            "tire.sipes.per_pitch" => self.tire.sipes.per_pitch,
            "tire.twi.count" => self.tire.twi.count,
            "camera.width" => self.camera.width,
            "camera.height" => self.camera.height,
            "camera.groove" => self.camera.groove,
            "motion.frames" => self.motion.frames,
            "motion.passing_twi" => self.motion.passing_twi,
            "motion.twi_windows" => self.motion.twi_windows,
            _ => self.render.supersample,
        }
    }

    /// The checks serde's types do not make: integer ranges, the tire size,
    /// five distortion coefficients. `origins` gives each key's file and
    /// line.
    pub fn check(&self, file: &Path, origins: &BTreeMap<String, Origin>) -> Result<(), SimError> {
        let invalid = |key: &str, message: String| {
            let o = origins.get(key);
            SimError::InvalidValue {
                file: o.map_or(file, |o| &o.file).to_path_buf(),
                line: o.map(|o| o.line),
                key: key.to_string(),
                message,
            }
        };
        TireSpec::parse(&self.tire.size).map_err(|e| invalid("tire.size", e.to_string()))?;
        for &(key, min, max) in INT_RANGES {
            let i = self.int(key);
            if !(min..=max).contains(&i) {
                return Err(invalid(key, format!("must be in {min}..={max}, got {i}")));
            }
        }
        if self.camera.dist.len() != 5 {
            return Err(invalid(
                "camera.dist",
                format!(
                    "needs 5 values [k1, k2, p1, p2, k3], got {}",
                    self.camera.dist.len()
                ),
            ));
        }
        Ok(())
    }
}

/// The manifest's record of one cell (`resolved_json`'s `spec`): the
/// sections as written, flat per section, and `[effects]` as JSON.
pub(super) struct SpecJson<'a> {
    pub doc: &'a Document,
    pub effects: serde_json::Value,
}

impl Serialize for SpecJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let d = self.doc;
        let mut m = s.serialize_struct("Spec", 7)?;
        m.serialize_field("tire", &TireJson(&d.tire))?;
        m.serialize_field("camera", &CameraJson(&d.camera))?;
        m.serialize_field("motion", &d.motion)?;
        m.serialize_field("light", &d.light)?;
        m.serialize_field("scene", &d.scene)?;
        m.serialize_field("render", &d.render)?;
        m.serialize_field("effects", &self.effects)?;
        m.end()
    }
}

struct TireJson<'a>(&'a TireTable);

impl Serialize for TireJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let t = self.0;
        let mut m = s.serialize_struct("TireSection", 26)?;
        m.serialize_field("size", &t.size)?;
        m.serialize_field("depth_mm", &t.depth_mm)?;
        m.serialize_field("new_depth_mm", &t.new_depth_mm)?;
        m.serialize_field("tread_width_mm", &t.tread_width_mm)?;
        m.serialize_field("crown_drop_mm", &t.crown_drop_mm)?;
        m.serialize_field("shoulder_radius_mm", &t.shoulder_radius_mm)?;
        m.serialize_field("pitch_mm", &t.pitch_mm)?;
        m.serialize_field("groove_centres_mm", &t.grooves.centres_mm)?;
        m.serialize_field("groove_width_mm", &t.grooves.width_mm)?;
        m.serialize_field("groove_draft_deg", &t.grooves.draft_deg)?;
        m.serialize_field("groove_fillet_mm", &t.grooves.fillet_mm)?;
        m.serialize_field("lateral_width_mm", &t.lateral.width_mm)?;
        m.serialize_field("lateral_depth_mm", &t.lateral.depth_mm)?;
        m.serialize_field("lateral_ribs", &t.lateral.ribs)?;
        m.serialize_field("sipes_per_pitch", &t.sipes.per_pitch)?;
        m.serialize_field("sipe_width_mm", &t.sipes.width_mm)?;
        m.serialize_field("sipe_depth_mm", &t.sipes.depth_mm)?;
        m.serialize_field("twi_count", &t.twi.count)?;
        m.serialize_field("twi_length_mm", &t.twi.length_mm)?;
        m.serialize_field("twi_ramp_mm", &t.twi.ramp_mm)?;
        m.serialize_field("twi_height_mm", &t.twi.height_mm)?;
        m.serialize_field("twi_deviation_mean_mm", &t.twi.deviation_mean_mm)?;
        m.serialize_field("twi_deviation_sd_mm", &t.twi.deviation_sd_mm)?;
        m.serialize_field("twi_limit", &t.twi.limit)?;
        m.serialize_field("twi_phase_deg", &t.twi.phase_deg)?;
        m.serialize_field("wear_gradient_mm", &t.wear_gradient_mm)?;
        m.end()
    }
}

struct CameraJson<'a>(&'a CameraTable);

impl Serialize for CameraJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let c = self.0;
        let mut m = s.serialize_struct("CameraSection", 9)?;
        m.serialize_field("width", &c.width)?;
        m.serialize_field("height", &c.height)?;
        m.serialize_field("hfov_deg", &c.hfov_deg)?;
        m.serialize_field("dist", &c.dist)?;
        m.serialize_field("height_mm", &c.height_mm)?;
        m.serialize_field("groove", &c.groove)?;
        m.serialize_field("tilt_pitch_deg", &c.tilt_deg.pitch)?;
        m.serialize_field("tilt_yaw_deg", &c.tilt_deg.yaw)?;
        m.serialize_field("tilt_roll_deg", &c.tilt_deg.roll)?;
        m.end()
    }
}
