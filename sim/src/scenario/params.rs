//! The resolved parameters of one sequence, all draws made
//! ([`SequenceParams`]): what `truth.json` and the manifest record and what
//! the scene, the renderer and the truth solver read. Plain data; the
//! loader's other modules fill it, none of them is needed to use it.

use serde::{Deserialize, Serialize};

use crate::effects::EffectsParams;
use crate::tire::TreadParams;

/// How the wheel moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionMode {
    /// The wheel turns in place; the road is fixed (setup I's rig).
    TurnInPlace,
    /// The wheel rolls; the road moves under it.
    Roll,
}

/// Road surface texture family (the renderer's road kinds).
pub use crate::road::RoadKind as Surface;

/// Mounting tilts, degrees (camera axes, see [`crate::camera::Tilt`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TiltDeg {
    /// About the camera x axis.
    pub pitch: f64,
    /// About the camera y axis.
    pub yaw: f64,
    /// About the optical axis.
    pub roll: f64,
}

/// Resolved camera parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraParams {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Brown–Conrady `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
    /// Height of the camera centre above the grazing point, mm.
    pub height_mm: f64,
    /// Index of the groove centred in the image (ascending tire-frame y).
    pub groove: usize,
    /// Mounting tilts.
    pub tilt_deg: TiltDeg,
}

/// Resolved motion parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionParams {
    /// Turn in place or roll.
    pub mode: MotionMode,
    /// Wheel surface speed, km/h.
    pub speed_kmh: f64,
    /// Frames per second.
    pub fps: f64,
    /// Frames in the sequence.
    pub frames: usize,
    /// Fraction of the sequence's duration at which the passing TWI's centre
    /// is at the grazing point (0 = first frame, 1 = last).
    pub twi_pass_at: f64,
    /// Which TWI (index in the centred groove) passes.
    pub passing_twi: usize,
    /// Steering angle, degrees (flagged per frame: the paper's measurement is
    /// only valid at zero steer): the rendered wheel turns about the vertical
    /// through its centre, positive towards +y (left), and the truth follows.
    #[serde(default)]
    pub steer_deg: f64,
    /// Speed over time.
    #[serde(default)]
    pub profile: SpeedProfile,
    /// Fraction of the sequence's duration at which a `set_off` or `stop`
    /// profile starts changing speed.
    #[serde(default)]
    pub profile_at: f64,
    /// Acceleration (set off) or deceleration (stop), m/s².
    #[serde(default)]
    pub accel_mps2: f64,
    /// A camera triggered in this many windows of `frames / twi_windows`
    /// consecutive frames, window `k` around the `k`-th TWI crossing after
    /// the first (a whole revolution's TWIs without the frames between
    /// them); 0: one continuous run of frames. Needs a constant speed.
    #[serde(default)]
    pub twi_windows: usize,
}

/// Speed over a sequence (setting off, stopping).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedProfile {
    /// `speed_kmh` throughout.
    #[default]
    Constant,
    /// At rest until `profile_at`, then accelerating at `accel_mps2` up to
    /// `speed_kmh`.
    SetOff,
    /// At `speed_kmh` until `profile_at`, then braking at `accel_mps2` to a
    /// stop.
    Stop,
}

/// Millimetres a second in one km/h.
pub(crate) const KMH_TO_MM_PER_S: f64 = 1e6 / 3600.0;

impl MotionParams {
    /// Duration from the first to the last frame, s (of one trigger
    /// window with `twi_windows`).
    pub fn duration_s(&self) -> f64 {
        self.window_frames().saturating_sub(1) as f64 / self.fps
    }

    /// Frames per trigger window (all frames without windows).
    pub fn window_frames(&self) -> usize {
        self.frames
            .checked_div(self.twi_windows)
            .unwrap_or(self.frames)
    }

    fn profile_terms(&self) -> Option<(f64, f64, f64)> {
        let v0 = self.speed_kmh * KMH_TO_MM_PER_S;
        let a = self.accel_mps2 * 1000.0;
        if self.profile == SpeedProfile::Constant || a <= 0.0 {
            return None;
        }
        Some((v0, a, self.profile_at * self.duration_s()))
    }

    /// Wheel surface speed at `t_s`, mm/s.
    pub fn speed_mm_s(&self, t_s: f64) -> f64 {
        let v0 = self.speed_kmh * KMH_TO_MM_PER_S;
        let Some((v0, a, t0)) = self.profile_terms() else {
            return v0;
        };
        let tau = (t_s - t0).max(0.0);
        match self.profile {
            SpeedProfile::SetOff => (a * tau).min(v0),
            SpeedProfile::Stop => (v0 - a * tau).max(0.0),
            SpeedProfile::Constant => v0,
        }
    }

    /// Tread travelled from `t = 0` to `t_s` (the integral of
    /// [`Self::speed_mm_s`]), mm.
    pub fn travelled_mm(&self, t_s: f64) -> f64 {
        let v0 = self.speed_kmh * KMH_TO_MM_PER_S;
        let Some((v0, a, t0)) = self.profile_terms() else {
            return v0 * t_s;
        };
        let ramp_s = v0 / a;
        match self.profile {
            SpeedProfile::SetOff => {
                let tau = (t_s - t0).max(0.0);
                if tau <= ramp_s {
                    0.5 * a * tau * tau
                } else {
                    0.5 * a * ramp_s * ramp_s + v0 * (tau - ramp_s)
                }
            }
            SpeedProfile::Stop => {
                if t_s <= t0 {
                    v0 * t_s
                } else {
                    let tau = (t_s - t0).min(ramp_s);
                    v0 * t0 + v0 * tau - 0.5 * a * tau * tau
                }
            }
            SpeedProfile::Constant => v0 * t_s,
        }
    }
}

/// Resolved light parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LightParams {
    /// Sun elevation above the road plane, degrees.
    pub sun_elevation_deg: f64,
    /// Sun azimuth from +x (forward) towards +y (left), degrees.
    pub sun_azimuth_deg: f64,
    /// Sun irradiance relative to full sun (0 = none).
    pub sun_intensity: f64,
    /// Ambient (sky / indoor) irradiance, same scale.
    pub ambient: f64,
    /// Exposure scale.
    pub exposure: f64,
    /// Irradiance of an illuminator at the camera (the paper's remedy for
    /// the dark: an IR lamp beside the lens), at 100 mm from it on a
    /// surface facing it, relative to full sun; it falls off with the
    /// inverse square of the distance and with the cosine of incidence.
    /// 0 = none.
    #[serde(default)]
    pub illuminator: f64,
}

/// Resolved render options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RenderParams {
    /// Supersampling factor per axis (the renderer's anti-aliasing).
    pub supersample: u32,
    /// Write `depth/NNNNNN.exr`.
    pub write_depth: bool,
    /// Write `mask/NNNNNN.png`.
    pub write_mask: bool,
}

/// Everything one sequence needs, all draws resolved. Goes into
/// `truth.json` and the manifest as it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceParams {
    /// Scenario name.
    pub scenario: String,
    /// Global sequence index.
    pub index: usize,
    /// Sweep cell index.
    pub cell: usize,
    /// Sweep cell label (`key=value, …`; empty without a sweep).
    pub cell_label: String,
    /// The sequence's seed ([`crate::seed::sequence_seed`]).
    pub seed: u64,
    /// ISO size string.
    pub tire_size: String,
    /// Tread parameters (TWI heights drawn per TWI).
    pub tread: TreadParams,
    /// Camera.
    pub camera: CameraParams,
    /// Motion.
    pub motion: MotionParams,
    /// Light.
    pub light: LightParams,
    /// Road surface.
    pub surface: Surface,
    /// Whether the wheel-arch shell is in the scene.
    pub arch: bool,
    /// Render options.
    pub render: RenderParams,
    /// The effects (all off without an `[effects]` section,
    /// except that `tire.twi` always draws the TWI heights).
    #[serde(default)]
    pub effects: EffectsParams,
}

/// One cell of the sweep grid.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SweepCell {
    /// Cell index.
    pub index: usize,
    /// `(dotted key, value)` pairs this cell sets.
    pub assignments: Vec<(String, serde_json::Value)>,
    /// `key=value, …`.
    pub label: String,
}
