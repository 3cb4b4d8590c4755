//! Scenario files (TOML, DESIGN.md "Scenario file"; the keys, defaults,
//! `extends` and `[sweep]` in `docs/scenario.md`) and their resolution into
//! per-sequence parameters.
//!
//! Loading runs in stages, each in its own module:
//!
//! 1. [`tree`]: `toml` parses each file into a tree whose values remember
//!    their file and line; [`extends`] merges a file over the chain of files
//!    it extends.
//! 2. `[sweep]` ([`tree::flatten_sweep`]) makes a grid of cells, keys in
//!    lexicographic order with the last key varying fastest; each cell sets
//!    its values in a copy of the tree.
//! 3. [`schema`]: serde reads each cell's tree ([`de`], errors mapped by
//!    [`error`]) into the written parameters ([`param`]: a value or a
//!    distribution drawn once per sequence).
//! 4. [`resolve`] (and [`draw`] for `[effects]`): sequence `i` of cell `c`
//!    (global index `c · sequences + i`) draws its values from its own seed
//!    ([`crate::seed`]) into a [`SequenceParams`].
//!
//! Unknown keys, wrong types, out-of-range values and impossible geometry are
//! errors naming the file, the dotted key, the line and what was expected.
//! All sequences are resolved and validated at load time, so a scenario that
//! loads renders.

mod de;
mod draw;
mod error;
mod extends;
mod param;
mod resolve;
mod schema;
#[cfg(test)]
mod tests;
mod tree;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use self::param::{Dist, Param, Pick};
use self::schema::Document;
use self::tree::{Node, Origin, Table};
use crate::effects::EffectsParams;
use crate::error::SimError;
pub use crate::seed::{section_rng, sequence_seed, splitmix64};
use crate::tire::{TireGeometry, TireSpec, TreadParams};

/// Largest wheel advance per frame that still catches a TWI's plateau:
/// DESIGN.md's "≤ 1 km/h at 30 fps" = 9.26 mm per frame; faster gets a
/// warning, not an error (the paper's positive outliers are worth studying).
const MAX_TWI_CAPTURE_MM_PER_FRAME: f64 = 1e6 / 3600.0 / 30.0 + 1e-9;

// ---------------------------------------------------------------------------
// Resolved parameters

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
        let v0 = self.speed_kmh * 1e6 / 3600.0;
        let a = self.accel_mps2 * 1000.0;
        if self.profile == SpeedProfile::Constant || a <= 0.0 {
            return None;
        }
        Some((v0, a, self.profile_at * self.duration_s()))
    }

    /// Wheel surface speed at `t_s`, mm/s.
    pub fn speed_mm_s(&self, t_s: f64) -> f64 {
        let v0 = self.speed_kmh * 1e6 / 3600.0;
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
        let v0 = self.speed_kmh * 1e6 / 3600.0;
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
    /// The sequence's seed ([`sequence_seed`]).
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

/// One sweep cell as read: its parameters, its `[effects]` tree (drawn per
/// sequence) and where each key was written.
#[derive(Debug, Clone)]
struct Cell {
    info: SweepCell,
    doc: Document,
    effects: Option<Node>,
    origins: BTreeMap<String, Origin>,
}

/// A loaded, validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    file: PathBuf,
    name: String,
    seed: u64,
    sequences_per_cell: usize,
    cells: Vec<Cell>,
    warnings: Vec<String>,
}

/// Reads one cell's tree through the schema and checks it, drawing its
/// `[effects]` once so that their type and key errors surface at load time.
fn read_cell(file: &Path, table: &Table, info: SweepCell) -> Result<Cell, SimError> {
    let doc: Document = de::from_table(table, "", None).map_err(|e| e.into_sim(file))?;
    let mut origins = BTreeMap::new();
    tree::collect_origins("", table, &mut origins);
    doc.check(file, &origins)?;
    let effects = tree::get(table, "effects").cloned();
    draw::draw_effects(file, effects.as_ref(), 0)?;
    Ok(Cell {
        info,
        doc,
        effects,
        origins,
    })
}

impl Scenario {
    /// Loads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            action: "cannot read scenario",
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses scenario text; `file` names it in messages and anchors the
    /// path of `extends`.
    pub fn parse(text: &str, file: &Path) -> Result<Self, SimError> {
        let mut root = extends::load(text, file)?;
        let sweep = match tree::take(&mut root, "sweep") {
            Some(n) => tree::flatten_sweep(file, &n)?,
            None => Vec::new(),
        };
        let top = read_cell(file, &root, SweepCell::default())?;
        let name = top.doc.name.clone().unwrap_or_else(|| {
            file.file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("scenario")
                .to_string()
        });
        // Grid over the sweep keys, last key fastest.
        let mut combos: Vec<Vec<usize>> = vec![Vec::new()];
        for k in &sweep {
            combos = combos
                .into_iter()
                .flat_map(|c| (0..k.values.len()).map(move |i| [c.clone(), vec![i]].concat()))
                .collect();
        }
        let mut cells = Vec::with_capacity(combos.len());
        for (index, combo) in combos.iter().enumerate() {
            let mut doc = root.clone();
            let mut assignments = Vec::new();
            for (k, &i) in sweep.iter().zip(combo) {
                let parts: Vec<&str> = k.key.split('.').collect();
                tree::set_path(&mut doc, &parts, k.values[i].clone());
                assignments.push((k.key.clone(), tree::to_json(&k.values[i])));
            }
            let label = assignments
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(", ");
            let info = SweepCell {
                index,
                assignments,
                label,
            };
            cells.push(read_cell(file, &doc, info)?);
        }
        let mut s = Self {
            file: file.to_path_buf(),
            name,
            seed: top.doc.seed as u64,
            sequences_per_cell: top.doc.sequences as usize,
            cells,
            warnings: Vec::new(),
        };
        s.validate()?;
        Ok(s)
    }

    /// Resolves every sequence once (so errors surface at load time) and
    /// collects warnings.
    fn validate(&mut self) -> Result<(), SimError> {
        let mut warnings = Vec::new();
        for i in 0..self.sequence_count() {
            let p = self.sequence(i)?;
            let mm_per_frame = p.motion.speed_kmh / 3.6 * 1000.0 / p.motion.fps;
            if mm_per_frame > MAX_TWI_CAPTURE_MM_PER_FRAME {
                let w = format!(
                    "{}: sweep cell {} (`motion.speed_kmh` {:.2} at {} fps) advances {mm_per_frame:.1} mm per frame, more than 1 km/h at 30 fps: frames may miss the TWI's plateau",
                    self.file.display(),
                    p.cell,
                    p.motion.speed_kmh,
                    p.motion.fps
                );
                if !warnings
                    .iter()
                    .any(|x: &String| x.starts_with(&w[..w.find(" (").unwrap_or(w.len())]))
                {
                    warnings.push(w);
                }
            }
        }
        self.warnings = warnings;
        Ok(())
    }

    /// Scenario name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The file it was loaded from.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Scenario seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Overrides the seed (`--seed`) and revalidates.
    pub fn set_seed(&mut self, seed: u64) -> Result<(), SimError> {
        self.seed = seed;
        self.validate()
    }

    /// Sequences per sweep cell.
    pub fn sequences_per_cell(&self) -> usize {
        self.sequences_per_cell
    }

    /// Overrides the sequences per cell (`--sequences`) and revalidates.
    pub fn set_sequences_per_cell(&mut self, n: usize) -> Result<(), SimError> {
        if n == 0 {
            return Err(SimError::InvalidValue {
                file: self.file.clone(),
                line: None,
                key: "sequences".into(),
                message: "must be at least 1".into(),
            });
        }
        self.sequences_per_cell = n;
        self.validate()
    }

    /// Total number of sequences: cells × sequences per cell.
    pub fn sequence_count(&self) -> usize {
        self.cells.len() * self.sequences_per_cell
    }

    /// The sweep cells (one without a sweep).
    pub fn cells(&self) -> Vec<&SweepCell> {
        self.cells.iter().map(|c| &c.info).collect()
    }

    /// Warnings for the CLI to print (e.g. speeds too high to catch a TWI).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The scenario with its distributions, per cell, as JSON (for the
    /// manifest).
    pub fn resolved_json(&self) -> serde_json::Value {
        serde_json::json!({
            "name": self.name,
            "file": self.file.display().to_string(),
            "seed": self.seed,
            "sequences_per_cell": self.sequences_per_cell,
            "cells": self.cells.iter().map(|c| serde_json::json!({
                "cell": c.info,
                "spec": schema::SpecJson { doc: &c.doc, effects: c.effects.as_ref().map_or_else(|| serde_json::json!({}), tree::to_json) },
            })).collect::<Vec<_>>(),
        })
    }

    /// Resolves sequence `index`: draws every distribution with the
    /// sequence's seed and validates the result.
    pub fn sequence(&self, index: usize) -> Result<SequenceParams, SimError> {
        let count = self.sequence_count();
        if index >= count {
            return Err(SimError::IndexOutOfRange {
                what: "sequence",
                index,
                count,
            });
        }
        let cell = &self.cells[index / self.sequences_per_cell];
        let seed = sequence_seed(self.seed, index);
        let err = |key: &str, message: String| {
            let origin = cell.origins.get(key);
            SimError::InvalidValue {
                file: origin
                    .map_or(self.file.as_path(), |o| &o.file)
                    .to_path_buf(),
                line: origin.map(|o| o.line),
                key: key.to_string(),
                message: format!("{message} (sequence {index})"),
            }
        };
        let p = resolve::resolve(cell, &self.file, &self.name, index, seed, &err)?;
        let spec = TireSpec::parse(&p.tire_size).map_err(|e| err("tire.size", e.to_string()))?;
        TireGeometry::new(spec, p.tread.clone()).map_err(|e| match e {
            SimError::Geometry { key, message } => err(&key, message),
            other => other,
        })?;
        Ok(p)
    }
}
