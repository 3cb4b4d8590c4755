//! Scenario files (TOML, DESIGN.md "Scenario file") and their resolution into
//! per-sequence parameters.
//!
//! # Format
//! Top-level keys `name`, `description`, `seed`, `sequences` (per sweep
//! cell) and the sections `[tire]` (with `[tire.grooves]`, `[tire.lateral]`,
//! `[tire.sipes]`, `[tire.twi]`), `[camera]` (with `[camera.tilt_deg]`),
//! `[motion]`, `[light]`, `[scene]`, `[render]` and `[sweep]`. Every key is
//! optional and has a documented default (see `scenarios/setup-i.toml`, which
//! lists them all). A numeric value is a number or a distribution drawn once
//! per sequence: `{ uniform = [a, b] }`, `{ normal = [mean, sd] }`,
//! `{ choice = [x, y, …] }`; a string value is a string or
//! `{ choice = ["a", "b"] }`. Integers, booleans and `tire.size` are plain.
//!
//! `[sweep]` maps dotted keys (`"tire.depth_mm" = [2.0, 4.0, 6.0]`, or the
//! same as nested tables) to lists of values; the run is the grid over them,
//! keys in lexicographic order with the last key varying fastest. Each cell
//! holds `sequences` sequences; the global sequence index is
//! `cell · sequences + k`.
//!
//! Unknown keys, wrong types, out-of-range values and impossible geometry are
//! errors naming the file, the dotted key, the line and what was expected.
//! All sequences are resolved and validated at load time, so a scenario that
//! loads renders.
//!
//! # Seeds
//! Sequence `i`'s seed is `splitmix64(seed + i·0x9E3779B97F4A7C15)`, i.e. the
//! `(i+1)`-th output of a SplitMix64 stream started at the scenario seed
//! ([`sequence_seed`]). Each section draws from its own `ChaCha8Rng` seeded
//! with `splitmix64(sequence_seed ^ fnv1a64(section))`, so adding a section
//! (the effects) never changes the draws of the others.
//!
//! # Extending
//! Effects (vibration, sensor, dirt, debris, soiling, steer, wet
//! patches, speed profile) become new sections read by new `read_*`
//! functions and new fields of [`SequenceParams`]; until then their keys are
//! unknown keys (errors), never silently ignored.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use toml::de::{DeTable, DeValue};

use crate::effects::{self, EffectError, EffectsParams};
use crate::error::SimError;
use crate::tire::{
    GrooveParams, LateralParams, LateralRibs, NEW_TREAD_DEPTH_MM, SipeParams, TWI_HEIGHT_MM,
    TireGeometry, TireSpec, TreadParams, TwiParams,
};

/// SplitMix64's increment (the golden ratio in 64-bit fixed point).
const SPLITMIX_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;
/// Default scenario seed.
const DEFAULT_SEED: u64 = 2022;
/// Default sequences per sweep cell.
const DEFAULT_SEQUENCES: i64 = 20;
/// Largest wheel advance per frame that still catches a TWI's plateau:
/// DESIGN.md's "≤ 1 km/h at 30 fps" = 9.26 mm per frame; faster gets a
/// warning, not an error (the paper's positive outliers are worth studying).
const MAX_TWI_CAPTURE_MM_PER_FRAME: f64 = 1e6 / 3600.0 / 30.0 + 1e-9;
/// Largest accepted steering angle, degrees (a passenger car's lock).
const MAX_STEER_DEG: f64 = 45.0;
/// Largest accepted mounting tilt, degrees (beyond it the view no longer
/// grazes the tire).
const MAX_TILT_DEG: f64 = 10.0;

/// SplitMix64's output function applied to `state + γ`.
pub fn splitmix64(state: u64) -> u64 {
    let mut z = state.wrapping_add(SPLITMIX_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of sequence `index`: the `(index+1)`-th SplitMix64 output from the
/// scenario seed.
pub fn sequence_seed(scenario_seed: u64, index: usize) -> u64 {
    splitmix64(scenario_seed.wrapping_add((index as u64).wrapping_mul(SPLITMIX_GAMMA)))
}

/// FNV-1a 64-bit hash of a section name (stream separation).
fn fnv1a64(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The random stream of one section of one sequence.
pub fn section_rng(sequence_seed: u64, section: &str) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(splitmix64(sequence_seed ^ fnv1a64(section)))
}

// ---------------------------------------------------------------------------
// Parsed document with line numbers

#[derive(Debug, Clone)]
struct Node {
    v: V,
    line: Option<usize>,
}

#[derive(Debug, Clone)]
enum V {
    Int(i64),
    Float(f64),
    Str(String),
    Bool(bool),
    Array(Vec<Node>),
    Table(Vec<(String, Node)>),
    Datetime,
}

impl V {
    fn type_name(&self) -> &'static str {
        match self {
            V::Int(_) => "an integer",
            V::Float(_) => "a float",
            V::Str(_) => "a string",
            V::Bool(_) => "a boolean",
            V::Array(_) => "an array",
            V::Table(_) => "a table",
            V::Datetime => "a datetime",
        }
    }
}

fn line_of(src: &str, offset: usize) -> usize {
    src.as_bytes()[..offset.min(src.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

fn convert(src: &str, v: &DeValue<'_>, line: Option<usize>) -> Node {
    let v = match v {
        DeValue::String(s) => V::Str(s.to_string()),
        DeValue::Integer(i) => {
            let text: String = i.as_str().chars().filter(|&c| c != '_').collect();
            match i64::from_str_radix(&text, i.radix()) {
                Ok(n) => V::Int(n),
                Err(_) => V::Float(f64::NAN),
            }
        }
        DeValue::Float(f) => {
            let text: String = f.as_str().chars().filter(|&c| c != '_').collect();
            V::Float(text.parse().unwrap_or(f64::NAN))
        }
        DeValue::Boolean(b) => V::Bool(*b),
        DeValue::Datetime(_) => V::Datetime,
        DeValue::Array(a) => V::Array(
            a.iter()
                .map(|e| convert(src, e.get_ref(), Some(line_of(src, e.span().start))))
                .collect(),
        ),
        DeValue::Table(t) => V::Table(convert_table(src, t)),
    };
    Node { v, line }
}

fn convert_table(src: &str, t: &DeTable<'_>) -> Vec<(String, Node)> {
    t.iter()
        .map(|(k, v)| {
            (
                k.get_ref().to_string(),
                convert(src, v.get_ref(), Some(line_of(src, k.span().start))),
            )
        })
        .collect()
}

/// Sets `path` in a table tree, creating tables on the way.
fn set_path(table: &mut Vec<(String, Node)>, path: &[&str], value: Node) {
    let Some((first, rest)) = path.split_first() else {
        return;
    };
    let pos = table.iter().position(|(k, _)| k == first);
    if rest.is_empty() {
        match pos {
            Some(i) => table[i].1 = value,
            None => table.push(((*first).to_string(), value)),
        }
        return;
    }
    let i = match pos {
        Some(i) => i,
        None => {
            table.push((
                (*first).to_string(),
                Node {
                    v: V::Table(Vec::new()),
                    line: value.line,
                },
            ));
            table.len() - 1
        }
    };
    if !matches!(table[i].1.v, V::Table(_)) {
        table[i].1 = Node {
            v: V::Table(Vec::new()),
            line: value.line,
        };
    }
    if let V::Table(sub) = &mut table[i].1.v {
        set_path(sub, rest, value);
    }
}

// ---------------------------------------------------------------------------
// Parameters

/// A number or a distribution drawn once per sequence.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// A fixed value.
    Fixed(f64),
    /// Uniform on `[a, b]`.
    Uniform(f64, f64),
    /// Normal with mean and standard deviation.
    Normal(f64, f64),
    /// One of the listed values, equally likely.
    Choice(Vec<f64>),
}

impl Serialize for Dist {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match self {
            Dist::Fixed(x) => s.serialize_f64(*x),
            Dist::Uniform(a, b) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("uniform", &[a, b])?;
                m.end()
            }
            Dist::Normal(a, b) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("normal", &[a, b])?;
                m.end()
            }
            Dist::Choice(v) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("choice", v)?;
                m.end()
            }
        }
    }
}

/// A numeric scenario parameter with its key and line (for messages).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Param {
    /// The value or distribution.
    pub dist: Dist,
    /// Dotted key.
    #[serde(skip)]
    pub key: String,
    /// 1-based line in the file (None for defaults).
    #[serde(skip)]
    pub line: Option<usize>,
}

impl Param {
    fn fixed(key: &str, x: f64) -> Self {
        Self {
            dist: Dist::Fixed(x),
            key: key.to_string(),
            line: None,
        }
    }

    /// Draws the value.
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> f64 {
        match &self.dist {
            Dist::Fixed(x) => *x,
            Dist::Uniform(a, b) => a + (b - a) * rng.random::<f64>(),
            Dist::Normal(m, sd) => match Normal::new(*m, *sd) {
                Ok(n) => n.sample(rng),
                Err(_) => *m,
            },
            Dist::Choice(v) => v[rng.random_range(0..v.len())],
        }
    }
}

/// A string parameter: fixed or a choice.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum StrParam {
    /// A fixed string.
    Fixed(String),
    /// One of the listed strings, equally likely.
    Choice {
        /// The options.
        choice: Vec<String>,
    },
}

impl StrParam {
    fn draw(&self, rng: &mut ChaCha8Rng) -> String {
        match self {
            StrParam::Fixed(s) => s.clone(),
            StrParam::Choice { choice } => choice[rng.random_range(0..choice.len())].clone(),
        }
    }
}

// ---------------------------------------------------------------------------
// Reading tables

struct Tab<'a> {
    file: &'a Path,
    path: String,
    entries: &'a [(String, Node)],
    used: Vec<bool>,
    known: Vec<&'static str>,
}

impl<'a> Tab<'a> {
    fn new(file: &'a Path, path: String, entries: &'a [(String, Node)]) -> Self {
        Self {
            file,
            path,
            entries,
            used: vec![false; entries.len()],
            known: Vec::new(),
        }
    }

    fn key(&self, k: &str) -> String {
        if self.path.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", self.path)
        }
    }

    fn get(&mut self, k: &'static str) -> Option<&'a Node> {
        self.known.push(k);
        let i = self.entries.iter().position(|(key, _)| key == k)?;
        self.used[i] = true;
        Some(&self.entries[i].1)
    }

    fn wrong(&self, k: &str, node: &Node, expected: &str) -> SimError {
        SimError::WrongType {
            file: self.file.to_path_buf(),
            line: node.line,
            key: self.key(k),
            expected: expected.to_string(),
            found: node.v.type_name().to_string(),
        }
    }

    fn invalid(&self, k: &str, line: Option<usize>, message: String) -> SimError {
        SimError::InvalidValue {
            file: self.file.to_path_buf(),
            line,
            key: self.key(k),
            message,
        }
    }

    fn number_of(&self, k: &str, node: &Node, expected: &str) -> Result<f64, SimError> {
        let x = match node.v {
            V::Int(i) => i as f64,
            V::Float(f) => f,
            _ => return Err(self.wrong(k, node, expected)),
        };
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.invalid(k, node.line, format!("must be finite, got {x}")))
        }
    }

    fn dist_of(&self, k: &str, node: &Node) -> Result<Dist, SimError> {
        const EXPECTED: &str = "a number or a distribution { uniform = [a, b] } / { normal = [mean, sd] } / { choice = [x, …] }";
        match &node.v {
            V::Int(_) | V::Float(_) => Ok(Dist::Fixed(self.number_of(k, node, EXPECTED)?)),
            V::Table(t) if t.len() == 1 => {
                let (name, arg) = &t[0];
                let nums = |n: &Node| -> Result<Vec<f64>, SimError> {
                    match &n.v {
                        V::Array(a) => a
                            .iter()
                            .map(|e| self.number_of(k, e, "an array of numbers"))
                            .collect(),
                        _ => Err(self.wrong(k, n, &format!("an array of numbers after `{name}`"))),
                    }
                };
                match name.as_str() {
                    "uniform" | "normal" => {
                        let v = nums(arg)?;
                        if v.len() != 2 {
                            return Err(self.invalid(
                                k,
                                arg.line,
                                format!("`{name}` needs exactly 2 numbers, got {}", v.len()),
                            ));
                        }
                        if name == "uniform" {
                            if v[0] > v[1] {
                                return Err(self.invalid(
                                    k,
                                    arg.line,
                                    format!("uniform bounds [{}, {}] are reversed", v[0], v[1]),
                                ));
                            }
                            Ok(Dist::Uniform(v[0], v[1]))
                        } else {
                            if v[1] < 0.0 {
                                return Err(self.invalid(
                                    k,
                                    arg.line,
                                    format!("normal sd {} is negative", v[1]),
                                ));
                            }
                            Ok(Dist::Normal(v[0], v[1]))
                        }
                    }
                    "choice" => {
                        let v = nums(arg)?;
                        if v.is_empty() {
                            return Err(self.invalid(
                                k,
                                arg.line,
                                "`choice` needs at least one value".into(),
                            ));
                        }
                        Ok(Dist::Choice(v))
                    }
                    _ => Err(self.wrong(k, node, EXPECTED)),
                }
            }
            _ => Err(self.wrong(k, node, EXPECTED)),
        }
    }

    /// A numeric parameter (number or distribution).
    fn num(&mut self, k: &'static str, default: f64) -> Result<Param, SimError> {
        match self.get(k) {
            None => Ok(Param::fixed(&self.key(k), default)),
            Some(node) => Ok(Param {
                dist: self.dist_of(k, node)?,
                key: self.key(k),
                line: node.line,
            }),
        }
    }

    /// An optional numeric parameter.
    fn num_opt(&mut self, k: &'static str) -> Result<Option<Param>, SimError> {
        match self.get(k) {
            None => Ok(None),
            Some(node) => Ok(Some(Param {
                dist: self.dist_of(k, node)?,
                key: self.key(k),
                line: node.line,
            })),
        }
    }

    /// An array of numeric parameters.
    fn num_array(&mut self, k: &'static str) -> Result<Option<Vec<Param>>, SimError> {
        match self.get(k) {
            None => Ok(None),
            Some(node) => match &node.v {
                V::Array(a) => a
                    .iter()
                    .map(|e| {
                        Ok(Param {
                            dist: self.dist_of(k, e)?,
                            key: self.key(k),
                            line: e.line,
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()
                    .map(Some),
                _ => Err(self.wrong(k, node, "an array of numbers or distributions")),
            },
        }
    }

    fn int(&mut self, k: &'static str, default: i64, min: i64, max: i64) -> Result<i64, SimError> {
        match self.get(k) {
            None => Ok(default),
            Some(node) => match node.v {
                V::Int(i) if (min..=max).contains(&i) => Ok(i),
                V::Int(i) => {
                    Err(self.invalid(k, node.line, format!("must be in {min}..={max}, got {i}")))
                }
                _ => Err(self.wrong(k, node, "an integer")),
            },
        }
    }

    fn boolean(&mut self, k: &'static str, default: bool) -> Result<bool, SimError> {
        match self.get(k) {
            None => Ok(default),
            Some(node) => match node.v {
                V::Bool(b) => Ok(b),
                _ => Err(self.wrong(k, node, "a boolean (true or false)")),
            },
        }
    }

    fn plain_str(
        &mut self,
        k: &'static str,
        default: &str,
    ) -> Result<(String, Option<usize>), SimError> {
        match self.get(k) {
            None => Ok((default.to_string(), None)),
            Some(node) => match &node.v {
                V::Str(s) => Ok((s.clone(), node.line)),
                _ => Err(self.wrong(k, node, "a string")),
            },
        }
    }

    /// A string parameter from a fixed set of options.
    fn str_param(
        &mut self,
        k: &'static str,
        default: &str,
        allowed: &[&str],
    ) -> Result<StrParam, SimError> {
        let expected = format!("one of {allowed:?} or {{ choice = [...] }} of them");
        let Some(node) = self.get(k) else {
            return Ok(StrParam::Fixed(default.to_string()));
        };
        let check = |s: &str, line| {
            if allowed.contains(&s) {
                Ok(s.to_string())
            } else {
                Err(self.invalid(k, line, format!("{s:?} is not one of {allowed:?}")))
            }
        };
        match &node.v {
            V::Str(s) => Ok(StrParam::Fixed(check(s, node.line)?)),
            V::Table(t) if t.len() == 1 && t[0].0 == "choice" => match &t[0].1.v {
                V::Array(a) if !a.is_empty() => {
                    let choice = a
                        .iter()
                        .map(|e| match &e.v {
                            V::Str(s) => check(s, e.line),
                            _ => Err(self.wrong(k, e, &expected)),
                        })
                        .collect::<Result<Vec<_>, _>>()?;
                    Ok(StrParam::Choice { choice })
                }
                _ => Err(self.wrong(k, &t[0].1, "a non-empty array of strings")),
            },
            _ => Err(self.wrong(k, node, &expected)),
        }
    }

    fn table(&mut self, k: &'static str) -> Result<Tab<'a>, SimError> {
        let path = self.key(k);
        match self.get(k) {
            None => Ok(Tab::new(self.file, path, &[])),
            Some(node) => match &node.v {
                V::Table(t) => Ok(Tab::new(self.file, path, t)),
                _ => Err(self.wrong(k, node, "a table")),
            },
        }
    }

    /// Line of key `k` in this table (None when absent).
    fn line(&self, k: &str) -> Option<usize> {
        self.entries
            .iter()
            .find(|(key, _)| key == k)
            .and_then(|(_, n)| n.line)
    }

    /// Maps an effect's range check to an error naming this table's key.
    fn effect_check(&self, r: Result<(), EffectError>) -> Result<(), SimError> {
        r.map_err(|e| match e {
            EffectError::InvalidParameter {
                name,
                value,
                expected,
            } => self.invalid(name, self.line(name), format!("{value} is not {expected}")),
            other => self.invalid("", None, other.to_string()),
        })
    }

    /// A number or distribution drawn at once.
    fn draw(
        &mut self,
        k: &'static str,
        default: f64,
        rng: &mut ChaCha8Rng,
    ) -> Result<f64, SimError> {
        Ok(self.num(k, default)?.draw(rng))
    }

    /// A number or distribution drawn at once and rounded to an integer in
    /// `[min, max]`.
    fn draw_count(
        &mut self,
        k: &'static str,
        default: usize,
        max: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<usize, SimError> {
        let p = self.num(k, default as f64)?;
        let v = p.draw(rng).round();
        if v < 0.0 || v > max as f64 {
            return Err(self.invalid(k, p.line, format!("must be in 0..={max}, got {v}")));
        }
        Ok(v as usize)
    }

    /// Errors on the first key nobody read.
    fn finish(self) -> Result<(), SimError> {
        for (i, (k, node)) in self.entries.iter().enumerate() {
            if !self.used[i] {
                return Err(SimError::UnknownKey {
                    file: self.file.to_path_buf(),
                    line: node.line,
                    key: self.key(k),
                    known: self.known.join(", "),
                });
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Typed scenario (parameters before drawing)

#[derive(Debug, Clone, Serialize)]
struct TireSection {
    size: String,
    depth_mm: Param,
    new_depth_mm: Param,
    tread_width_mm: Option<Param>,
    crown_drop_mm: Param,
    shoulder_radius_mm: Param,
    pitch_mm: Param,
    groove_centres_mm: Option<Vec<Param>>,
    groove_width_mm: Param,
    groove_draft_deg: Param,
    groove_fillet_mm: Param,
    lateral_width_mm: Param,
    lateral_depth_mm: Param,
    lateral_ribs: StrParam,
    sipes_per_pitch: i64,
    sipe_width_mm: Param,
    sipe_depth_mm: Param,
    twi_count: i64,
    twi_length_mm: Param,
    twi_ramp_mm: Param,
    twi_height_mm: Param,
    twi_deviation_mean_mm: Param,
    twi_deviation_sd_mm: Param,
    twi_limit: StrParam,
    twi_phase_deg: Param,
    wear_gradient_mm: Param,
}

#[derive(Debug, Clone, Serialize)]
struct CameraSection {
    width: i64,
    height: i64,
    hfov_deg: Param,
    dist: Vec<Param>,
    height_mm: Param,
    groove: i64,
    tilt_pitch_deg: Param,
    tilt_yaw_deg: Param,
    tilt_roll_deg: Param,
}

#[derive(Debug, Clone, Serialize)]
struct MotionSection {
    mode: StrParam,
    speed_kmh: Param,
    fps: Param,
    frames: i64,
    twi_pass_at: Param,
    passing_twi: i64,
    steer_deg: Param,
    profile: StrParam,
    profile_at: Param,
    accel_mps2: Param,
    twi_windows: i64,
}

#[derive(Debug, Clone, Serialize)]
struct LightSection {
    sun_elevation_deg: Param,
    sun_azimuth_deg: Param,
    sun_intensity: Param,
    ambient: Param,
    exposure: Param,
    illuminator: Param,
}

#[derive(Debug, Clone, Serialize)]
struct SceneSection {
    surface: StrParam,
    arch: bool,
}

#[derive(Debug, Clone, Serialize)]
struct RenderSection {
    supersample: i64,
    write_depth: bool,
    write_mask: bool,
}

#[derive(Debug, Clone, Serialize)]
struct Spec {
    tire: TireSection,
    camera: CameraSection,
    motion: MotionSection,
    light: LightSection,
    scene: SceneSection,
    render: RenderSection,
    /// `[effects]` as written (drawn per sequence by [`read_effects`]).
    effects: serde_json::Value,
    #[serde(skip)]
    effects_nodes: Vec<(String, Node)>,
}

const SURFACES: &[&str] = &["floor", "asphalt", "concrete", "paving", "gravel"];
const MOTION_MODES: &[&str] = &["turn_in_place", "roll"];
const LATERAL_RIBS: &[&str] = &["shoulders", "all", "none"];
const TWI_LIMITS: &[&str] = &["none", "fold", "clamp"];
const SPEED_PROFILES: &[&str] = &["constant", "set_off", "stop"];
const TONE_CURVES: &[&str] = &["srgb", "gamma", "reinhard"];
const FILL_KINDS: &[&str] = &["mud", "snow"];

fn read_tire(t: &mut Tab<'_>) -> Result<TireSection, SimError> {
    let (size, size_line) = t.plain_str("size", "205/50 R17")?;
    TireSpec::parse(&size).map_err(|e| t.invalid("size", size_line, e.to_string()))?;
    let depth_mm = t.num("depth_mm", 6.0)?;
    let new_depth_mm = t.num("new_depth_mm", NEW_TREAD_DEPTH_MM)?;
    let tread_width_mm = t.num_opt("tread_width_mm")?;
    let crown_drop_mm = t.num("crown_drop_mm", 3.0)?;
    let shoulder_radius_mm = t.num("shoulder_radius_mm", 12.0)?;
    let pitch_mm = t.num("pitch_mm", 32.0)?;
    let wear_gradient_mm = t.num("wear_gradient_mm", 0.0)?;
    let mut g = t.table("grooves")?;
    let groove_centres_mm = g.num_array("centres_mm")?;
    let groove_width_mm = g.num("width_mm", 9.5)?;
    let groove_draft_deg = g.num("draft_deg", 8.0)?;
    let groove_fillet_mm = g.num("fillet_mm", 1.2)?;
    g.finish()?;
    let mut l = t.table("lateral")?;
    let lateral_width_mm = l.num("width_mm", 5.0)?;
    let lateral_depth_mm = l.num("depth_mm", 6.5)?;
    let lateral_ribs = l.str_param("ribs", "shoulders", LATERAL_RIBS)?;
    l.finish()?;
    let mut s = t.table("sipes")?;
    let sipes_per_pitch = s.int("per_pitch", 1, 0, 4)?;
    let sipe_width_mm = s.num("width_mm", 0.4)?;
    let sipe_depth_mm = s.num("depth_mm", 5.0)?;
    s.finish()?;
    let mut w = t.table("twi")?;
    let twi_count = w.int("count", 6, 1, 12)?;
    let twi_length_mm = w.num("length_mm", 12.0)?;
    let twi_ramp_mm = w.num("ramp_mm", 2.5)?;
    let twi_height_mm = w.num("height_mm", TWI_HEIGHT_MM)?;
    let twi_deviation_mean_mm = w.num("deviation_mean_mm", 0.0)?;
    let twi_deviation_sd_mm = w.num("deviation_sd_mm", 0.025)?;
    let twi_limit = w.str_param("limit", "none", TWI_LIMITS)?;
    let twi_phase_deg = w.num("phase_deg", 0.0)?;
    w.finish()?;
    Ok(TireSection {
        size,
        depth_mm,
        new_depth_mm,
        tread_width_mm,
        crown_drop_mm,
        shoulder_radius_mm,
        pitch_mm,
        groove_centres_mm,
        groove_width_mm,
        groove_draft_deg,
        groove_fillet_mm,
        lateral_width_mm,
        lateral_depth_mm,
        lateral_ribs,
        sipes_per_pitch,
        sipe_width_mm,
        sipe_depth_mm,
        twi_count,
        twi_length_mm,
        twi_ramp_mm,
        twi_height_mm,
        twi_deviation_mean_mm,
        twi_deviation_sd_mm,
        twi_limit,
        twi_phase_deg,
        wear_gradient_mm,
    })
}

fn read_camera(t: &mut Tab<'_>) -> Result<CameraSection, SimError> {
    let width = t.int("width", 1920, 16, 16384)?;
    let height = t.int("height", 1080, 16, 16384)?;
    let hfov_deg = t.num("hfov_deg", 65.0)?;
    let dist = match t.num_array("dist")? {
        None => (0..5).map(|_| Param::fixed(&t.key("dist"), 0.0)).collect(),
        Some(v) if v.len() == 5 => v,
        Some(v) => {
            let line = v.first().and_then(|p| p.line);
            return Err(t.invalid(
                "dist",
                line,
                format!("needs 5 values [k1, k2, p1, p2, k3], got {}", v.len()),
            ));
        }
    };
    let height_mm = t.num("height_mm", 200.0)?;
    let groove = t.int("groove", 1, 0, 5)?;
    let mut tilt = t.table("tilt_deg")?;
    let tilt_pitch_deg = tilt.num("pitch", 0.0)?;
    let tilt_yaw_deg = tilt.num("yaw", 0.0)?;
    let tilt_roll_deg = tilt.num("roll", 0.0)?;
    tilt.finish()?;
    Ok(CameraSection {
        width,
        height,
        hfov_deg,
        dist,
        height_mm,
        groove,
        tilt_pitch_deg,
        tilt_yaw_deg,
        tilt_roll_deg,
    })
}

/// Reads `[effects]` (DESIGN.md's figures per setup in
/// `scenarios/effects-presets.md`) and draws its distributions from the
/// sequence's seed, one stream per sub-table. Sub-tables: `vibration`
/// (`[[effects.vibration.components]]`), `exposure`, `motion_blur`,
/// `defocus`, `soiling`, `noise`, `tone`, `jpeg`, `dust`, `wet`, `stones`,
/// `fill` (snow/mud in the groove), `tread_debris` (blobs on the tread bar);
/// keys are the fields of the [`crate::effects`] configs. Every sub-table
/// missing = that effect off.
fn read_effects(
    file: &Path,
    nodes: &[(String, Node)],
    seed: u64,
) -> Result<EffectsParams, SimError> {
    use effects::{defocus, dirt, motion_blur, sensor, soiling, vibration};
    let mut e = EffectsParams::default();
    // A switchable effect is on when its sub-table is present, unless it
    // says `enabled = false`.
    let present = |k: &str| nodes.iter().any(|(name, _)| name == k);
    let mut top = Tab::new(file, "effects".into(), nodes);

    let mut t = top.table("vibration")?;
    let mut rng = section_rng(seed, "effects.vibration");
    if let Some(node) = t.get("components") {
        const EXPECTED: &str = "an array of tables ([[effects.vibration.components]])";
        let V::Array(list) = &node.v else {
            return Err(t.wrong("components", node, EXPECTED));
        };
        for (i, c) in list.iter().enumerate() {
            let V::Table(entries) = &c.v else {
                return Err(t.wrong("components", c, EXPECTED));
            };
            let mut ct = Tab::new(file, format!("effects.vibration.components[{i}]"), entries);
            let d = vibration::Component::default();
            let comp = vibration::Component {
                name: ct.plain_str("name", "")?.0,
                band_lo_hz: ct.draw("band_lo_hz", d.band_lo_hz, &mut rng)?,
                band_hi_hz: ct.draw("band_hi_hz", d.band_hi_hz, &mut rng)?,
                dx_rms_mm: ct.draw("dx_rms_mm", 0.0, &mut rng)?,
                dy_rms_mm: ct.draw("dy_rms_mm", 0.0, &mut rng)?,
                dz_rms_mm: ct.draw("dz_rms_mm", 0.0, &mut rng)?,
                pitch_rms_deg: ct.draw("pitch_rms_deg", 0.0, &mut rng)?,
                roll_rms_deg: ct.draw("roll_rms_deg", 0.0, &mut rng)?,
                yaw_rms_deg: ct.draw("yaw_rms_deg", 0.0, &mut rng)?,
                sinusoids: ct.int("sinusoids", d.sinusoids as i64, 1, 1024)? as usize,
            };
            let check = VibCheck(&comp);
            ct.effect_check(check.validate())?;
            ct.finish()?;
            e.vibration.components.push(comp);
        }
    }
    t.finish()?;

    let mut t = top.table("exposure")?;
    let mut rng = section_rng(seed, "effects.exposure");
    let d = sensor::AutoExposureConfig::default();
    e.exposure = sensor::AutoExposureConfig {
        base_iso: t.draw("base_iso", d.base_iso, &mut rng)?,
        max_iso: t.draw("max_iso", d.max_iso, &mut rng)?,
        target_mean_linear: t.draw("target_mean_linear", d.target_mean_linear, &mut rng)?,
        min_exposure_s: t.draw("min_exposure_s", d.min_exposure_s, &mut rng)?,
        max_exposure_s: t.draw("max_exposure_s", d.max_exposure_s, &mut rng)?,
    };
    t.effect_check(e.exposure.validate())?;
    e.exposure_s = match t.num_opt("exposure_s")? {
        None => None,
        Some(p) => {
            let v = p.draw(&mut rng);
            if !(v > 0.0 && v <= 10.0) {
                return Err(t.invalid("exposure_s", p.line, format!("{v} is not in (0, 10] s")));
            }
            Some(v)
        }
    };
    let p = t.num("signal_per_s_per_light", e.signal_per_s_per_light)?;
    e.signal_per_s_per_light = p.draw(&mut rng);
    if e.signal_per_s_per_light <= 0.0 {
        return Err(t.invalid(
            "signal_per_s_per_light",
            p.line,
            format!("must be positive, got {}", e.signal_per_s_per_light),
        ));
    }
    t.finish()?;

    let mut t = top.table("motion_blur")?;
    let mut rng = section_rng(seed, "effects.motion_blur");
    let d = motion_blur::MotionBlurConfig::default();
    e.motion_blur = motion_blur::MotionBlurConfig {
        enabled: t.boolean("enabled", present("motion_blur"))?,
        max_step_px: t.draw("max_step_px", d.max_step_px, &mut rng)?,
        max_subframes: t.int("max_subframes", d.max_subframes as i64, 1, 256)? as usize,
    };
    if e.motion_blur.max_step_px <= 0.0 {
        return Err(t.invalid(
            "max_step_px",
            t.line("max_step_px"),
            "must be positive".into(),
        ));
    }
    t.finish()?;

    let mut t = top.table("defocus")?;
    let mut rng = section_rng(seed, "effects.defocus");
    let d = defocus::DefocusConfig::default();
    e.defocus = defocus::DefocusConfig {
        enabled: t.boolean("enabled", present("defocus"))?,
        focal_length_mm: t.draw("focal_length_mm", d.focal_length_mm, &mut rng)?,
        f_number: t.draw("f_number", d.f_number, &mut rng)?,
        focus_distance_mm: t.draw("focus_distance_mm", d.focus_distance_mm, &mut rng)?,
        max_radius_px: t.draw("max_radius_px", d.max_radius_px, &mut rng)?,
    };
    t.effect_check(e.defocus.validate())?;
    t.finish()?;

    let mut t = top.table("soiling")?;
    let mut rng = section_rng(seed, "effects.soiling");
    let d = soiling::SoilingConfig::default();
    let haze = t.num_opt("film_haze_linear")?.map(|p| p.draw(&mut rng));
    e.soiling = soiling::SoilingConfig {
        spots: t.draw_count("spots", d.spots, 64, &mut rng)?,
        spot_radius_min_frac: t.draw("spot_radius_min_frac", d.spot_radius_min_frac, &mut rng)?,
        spot_radius_max_frac: t.draw("spot_radius_max_frac", d.spot_radius_max_frac, &mut rng)?,
        spot_opacity_min: t.draw("spot_opacity_min", d.spot_opacity_min, &mut rng)?,
        spot_opacity_max: t.draw("spot_opacity_max", d.spot_opacity_max, &mut rng)?,
        bright_probability: t.draw("bright_probability", d.bright_probability, &mut rng)?,
        dark_level_linear: t.draw("dark_level_linear", d.dark_level_linear, &mut rng)?,
        bright_level_linear: t.draw("bright_level_linear", d.bright_level_linear, &mut rng)?,
        spot_softness_frac: t.draw("spot_softness_frac", d.spot_softness_frac, &mut rng)?,
        film_fraction: t.draw("film_fraction", d.film_fraction, &mut rng)?,
        film_haze_linear: haze,
    };
    t.effect_check(e.soiling.validate())?;
    t.finish()?;

    let mut t = top.table("noise")?;
    let mut rng = section_rng(seed, "effects.noise");
    let d = sensor::NoiseConfig::default();
    e.develop.noise = sensor::NoiseConfig {
        enabled: t.boolean("enabled", present("noise"))?,
        full_well_e: t.draw("full_well_e", d.full_well_e, &mut rng)?,
        read_noise_e: t.draw("read_noise_e", d.read_noise_e, &mut rng)?,
    };
    t.effect_check(e.develop.noise.validate())?;
    t.finish()?;

    let mut t = top.table("tone")?;
    let mut rng = section_rng(seed, "effects.tone");
    let d = sensor::ToneConfig::default();
    let curve = match t
        .str_param("curve", "srgb", TONE_CURVES)?
        .draw(&mut rng)
        .as_str()
    {
        "gamma" => sensor::ToneCurve::Gamma,
        "reinhard" => sensor::ToneCurve::Reinhard,
        _ => sensor::ToneCurve::Srgb,
    };
    let gamma = t.num("gamma", d.gamma)?;
    e.develop.tone = sensor::ToneConfig {
        curve,
        gamma: gamma.draw(&mut rng),
    };
    if !(0.1..=10.0).contains(&e.develop.tone.gamma) {
        return Err(t.invalid(
            "gamma",
            gamma.line,
            format!("{} is not in [0.1, 10]", e.develop.tone.gamma),
        ));
    }
    t.finish()?;

    let mut t = top.table("jpeg")?;
    let mut rng = section_rng(seed, "effects.jpeg");
    let enabled = t.boolean("enabled", present("jpeg"))?;
    let q = t.num("quality", f64::from(sensor::JpegConfig::default().quality))?;
    let quality = q.draw(&mut rng).round();
    if !(1.0..=100.0).contains(&quality) {
        return Err(t.invalid("quality", q.line, format!("{quality} is not in [1, 100]")));
    }
    e.develop.jpeg = sensor::JpegConfig {
        enabled,
        quality: quality as u8,
    };
    t.finish()?;

    let mut t = top.table("dust")?;
    let mut rng = section_rng(seed, "effects.dust");
    let d = dirt::DustConfig::default();
    let albedo = match t.num_array("albedo_linear")? {
        None => d.dust_albedo_linear,
        Some(v) if v.len() == 3 => {
            let a: Vec<f32> = v.iter().map(|p| p.draw(&mut rng) as f32).collect();
            [a[0], a[1], a[2]]
        }
        Some(v) => {
            return Err(t.invalid(
                "albedo_linear",
                v.first().and_then(|p| p.line),
                format!("needs 3 values [r, g, b], got {}", v.len()),
            ));
        }
    };
    e.dust = dirt::DustConfig {
        coverage: t.draw("coverage", d.coverage, &mut rng)?,
        variation: t.draw("variation", d.variation, &mut rng)?,
        patch_mm: t.draw("patch_mm", d.patch_mm, &mut rng)?,
        dust_albedo_linear: albedo,
    };
    t.effect_check(e.dust.validate())?;
    t.finish()?;

    let mut t = top.table("wet")?;
    let mut rng = section_rng(seed, "effects.wet");
    let d = dirt::WetConfig::default();
    e.wet = dirt::WetConfig {
        patches: t.draw_count("patches", d.patches, 64, &mut rng)?,
        radius_min_mm: t.draw("radius_min_mm", d.radius_min_mm, &mut rng)?,
        radius_max_mm: t.draw("radius_max_mm", d.radius_max_mm, &mut rng)?,
        edge_mm: t.draw("edge_mm", d.edge_mm, &mut rng)?,
        wet_albedo_factor: t.draw("albedo_factor", d.wet_albedo_factor, &mut rng)?,
        wet_specular: t.draw("specular", d.wet_specular, &mut rng)?,
    };
    t.effect_check(e.wet.validate())?;
    t.finish()?;

    let mut t = top.table("stones")?;
    let mut rng = section_rng(seed, "effects.stones");
    let d = dirt::StoneConfig::default();
    e.stones = dirt::StoneConfig {
        count: t.draw_count("count", d.count, 64, &mut rng)?,
        size_min_mm: t.draw("size_min_mm", d.size_min_mm, &mut rng)?,
        size_max_mm: t.draw("size_max_mm", d.size_max_mm, &mut rng)?,
        grazing_fraction: t.draw("grazing_fraction", d.grazing_fraction, &mut rng)?,
    };
    for (k, lo, hi) in [
        ("size_min_mm", 0.0, 1e3),
        ("size_max_mm", e.stones.size_min_mm, 1e3),
        ("grazing_fraction", 0.0, 1.0),
    ] {
        let v = match k {
            "size_min_mm" => e.stones.size_min_mm,
            "size_max_mm" => e.stones.size_max_mm,
            _ => e.stones.grazing_fraction,
        };
        if !(lo..=hi).contains(&v) {
            return Err(t.invalid(k, t.line(k), format!("{v} is not in [{lo}, {hi}]")));
        }
    }
    t.finish()?;

    let mut t = top.table("fill")?;
    let mut rng = section_rng(seed, "effects.fill");
    let d = dirt::FillConfig::default();
    let kind = match t
        .str_param("kind", "mud", FILL_KINDS)?
        .draw(&mut rng)
        .as_str()
    {
        "snow" => dirt::FillKind::Snow,
        _ => dirt::FillKind::Mud,
    };
    e.fill = dirt::FillConfig {
        stretches: t.draw_count("stretches", d.stretches, 64, &mut rng)?,
        kind,
        height_mm: t.draw("height_mm", d.height_mm, &mut rng)?,
        length_min_mm: t.draw("length_min_mm", d.length_min_mm, &mut rng)?,
        length_max_mm: t.draw("length_max_mm", d.length_max_mm, &mut rng)?,
        ramp_mm: t.draw("ramp_mm", d.ramp_mm, &mut rng)?,
        grazing_fraction: t.draw("grazing_fraction", d.grazing_fraction, &mut rng)?,
    };
    t.effect_check(e.fill.validate())?;
    t.finish()?;

    let mut t = top.table("tread_debris")?;
    let mut rng = section_rng(seed, "effects.tread_debris");
    let d = dirt::TreadDebrisConfig::default();
    e.tread_debris = dirt::TreadDebrisConfig {
        count: t.draw_count("count", d.count, 256, &mut rng)?,
        size_min_mm: t.draw("size_min_mm", d.size_min_mm, &mut rng)?,
        size_max_mm: t.draw("size_max_mm", d.size_max_mm, &mut rng)?,
        grazing_fraction: t.draw("grazing_fraction", d.grazing_fraction, &mut rng)?,
        reach_mm: t.draw("reach_mm", d.reach_mm, &mut rng)?,
    };
    t.effect_check(e.tread_debris.validate())?;
    t.finish()?;
    top.finish()?;
    Ok(e)
}

/// Range check of one vibration component through the config's own
/// validation.
struct VibCheck<'a>(&'a effects::vibration::Component);

impl VibCheck<'_> {
    fn validate(&self) -> Result<(), EffectError> {
        effects::vibration::VibrationConfig {
            components: vec![self.0.clone()],
        }
        .validate()
    }
}

fn read_spec(file: &Path, root: &[(String, Node)]) -> Result<(Spec, String, u64, i64), SimError> {
    let mut top = Tab::new(file, String::new(), root);
    let (name, _) = top.plain_str(
        "name",
        file.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("scenario"),
    )?;
    top.plain_str("description", "")?;
    let seed = top.int("seed", DEFAULT_SEED as i64, 0, i64::MAX)? as u64;
    let sequences = top.int("sequences", DEFAULT_SEQUENCES, 1, 1_000_000)?;
    top.get("sweep"); // read separately
    let mut tt = top.table("tire")?;
    let tire = read_tire(&mut tt)?;
    tt.finish()?;
    let mut ct = top.table("camera")?;
    let camera = read_camera(&mut ct)?;
    ct.finish()?;
    let mut m = top.table("motion")?;
    let motion = MotionSection {
        mode: m.str_param("mode", "turn_in_place", MOTION_MODES)?,
        speed_kmh: m.num("speed_kmh", 0.5)?,
        fps: m.num("fps", 30.0)?,
        frames: m.int("frames", 48, 1, 1_000_000)?,
        twi_pass_at: m.num("twi_pass_at", 0.5)?,
        passing_twi: m.int("passing_twi", 0, 0, 11)?,
        steer_deg: m.num("steer_deg", 0.0)?,
        profile: m.str_param("profile", "constant", SPEED_PROFILES)?,
        profile_at: m.num("profile_at", 0.3)?,
        accel_mps2: m.num("accel_mps2", 1.0)?,
        twi_windows: m.int("twi_windows", 0, 0, 64)?,
    };
    m.finish()?;
    let mut l = top.table("light")?;
    let light = LightSection {
        sun_elevation_deg: l.num("sun_elevation_deg", 45.0)?,
        sun_azimuth_deg: l.num("sun_azimuth_deg", 0.0)?,
        sun_intensity: l.num("sun_intensity", 0.0)?,
        ambient: l.num("ambient", 1.0)?,
        exposure: l.num("exposure", 1.0)?,
        illuminator: l.num("illuminator", 0.0)?,
    };
    l.finish()?;
    let mut s = top.table("scene")?;
    let scene = SceneSection {
        surface: s.str_param("surface", "floor", SURFACES)?,
        arch: s.boolean("arch", false)?,
    };
    s.finish()?;
    let mut r = top.table("render")?;
    let render = RenderSection {
        supersample: r.int("supersample", 4, 1, 16)?,
        write_depth: r.boolean("write_depth", false)?,
        write_mask: r.boolean("write_mask", false)?,
    };
    r.finish()?;
    let effects_nodes = match top.get("effects") {
        None => Vec::new(),
        Some(n) => match &n.v {
            V::Table(t) => t.clone(),
            _ => return Err(top.wrong("effects", n, "a table")),
        },
    };
    // Type and key errors surface here, with lines; ranges per sequence.
    read_effects(file, &effects_nodes, 0)?;
    let effects = node_to_json(&Node {
        v: V::Table(effects_nodes.clone()),
        line: None,
    });
    top.finish()?;
    Ok((
        Spec {
            tire,
            camera,
            motion,
            light,
            scene,
            render,
            effects,
            effects_nodes,
        },
        name,
        seed,
        sequences,
    ))
}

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
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepCell {
    /// Cell index.
    pub index: usize,
    /// `(dotted key, value)` pairs this cell sets.
    pub assignments: Vec<(String, serde_json::Value)>,
    /// `key=value, …`.
    pub label: String,
}

#[derive(Debug, Clone)]
struct Cell {
    info: SweepCell,
    spec: Spec,
    lines: BTreeMap<String, usize>,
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

fn node_to_json(n: &Node) -> serde_json::Value {
    match &n.v {
        V::Int(i) => (*i).into(),
        V::Float(f) => serde_json::Number::from_f64(*f)
            .map_or(serde_json::Value::Null, serde_json::Value::Number),
        V::Str(s) => s.clone().into(),
        V::Bool(b) => (*b).into(),
        V::Array(a) => a.iter().map(node_to_json).collect(),
        V::Table(t) => t
            .iter()
            .map(|(k, v)| (k.clone(), node_to_json(v)))
            .collect::<serde_json::Map<_, _>>()
            .into(),
        V::Datetime => serde_json::Value::Null,
    }
}

fn collect_lines(prefix: &str, t: &[(String, Node)], out: &mut BTreeMap<String, usize>) {
    for (k, n) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        if let Some(l) = n.line {
            out.insert(key.clone(), l);
        }
        if let V::Table(sub) = &n.v {
            collect_lines(&key, sub, out);
        }
    }
}

/// Flattens `[sweep]` into (dotted key, values, line).
fn flatten_sweep(
    file: &Path,
    prefix: &str,
    t: &[(String, Node)],
    out: &mut Vec<(String, Vec<Node>, Option<usize>)>,
) -> Result<(), SimError> {
    for (k, n) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match &n.v {
            V::Table(sub) => flatten_sweep(file, &key, sub, out)?,
            V::Array(a) if !a.is_empty() => out.push((key, a.clone(), n.line)),
            _ => {
                return Err(SimError::WrongType {
                    file: file.to_path_buf(),
                    line: n.line,
                    key: format!("sweep.{key}"),
                    expected: "a non-empty array of values".into(),
                    found: n.v.type_name().into(),
                });
            }
        }
    }
    Ok(())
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

    /// Parses scenario text; `file` names it in messages.
    pub fn parse(text: &str, file: &Path) -> Result<Self, SimError> {
        let doc = DeTable::parse(text).map_err(|e| SimError::TomlSyntax {
            file: file.to_path_buf(),
            line: e.span().map(|s| line_of(text, s.start)),
            message: e.message().to_string(),
        })?;
        let root = convert_table(text, doc.get_ref());
        let mut sweep = Vec::new();
        if let Some((_, n)) = root.iter().find(|(k, _)| k == "sweep") {
            match &n.v {
                V::Table(t) => flatten_sweep(file, "", t, &mut sweep)?,
                _ => {
                    return Err(SimError::WrongType {
                        file: file.to_path_buf(),
                        line: n.line,
                        key: "sweep".into(),
                        expected: "a table".into(),
                        found: n.v.type_name().into(),
                    });
                }
            }
        }
        sweep.sort_by(|a, b| a.0.cmp(&b.0));
        let base: Vec<(String, Node)> =
            root.iter().filter(|(k, _)| k != "sweep").cloned().collect();
        let (_, name, seed, sequences) = read_spec(file, &root)?;
        // Grid over the sweep keys, last key fastest.
        let mut combos: Vec<Vec<usize>> = vec![Vec::new()];
        for (_, values, _) in &sweep {
            combos = combos
                .into_iter()
                .flat_map(|c| (0..values.len()).map(move |i| [c.clone(), vec![i]].concat()))
                .collect();
        }
        let mut cells = Vec::with_capacity(combos.len());
        for (index, combo) in combos.iter().enumerate() {
            let mut doc = base.clone();
            let mut assignments = Vec::new();
            for ((key, values, _), &i) in sweep.iter().zip(combo) {
                let parts: Vec<&str> = key.split('.').collect();
                set_path(&mut doc, &parts, values[i].clone());
                assignments.push((key.clone(), node_to_json(&values[i])));
            }
            let (spec, ..) = read_spec(file, &doc)?;
            let mut lines = BTreeMap::new();
            collect_lines("", &doc, &mut lines);
            let label = assignments
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(", ");
            cells.push(Cell {
                info: SweepCell {
                    index,
                    assignments,
                    label,
                },
                spec,
                lines,
            });
        }
        let mut s = Self {
            file: file.to_path_buf(),
            name,
            seed,
            sequences_per_cell: sequences as usize,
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
                "spec": c.spec,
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
        let err = |key: &str, message: String| SimError::InvalidValue {
            file: self.file.clone(),
            line: cell.lines.get(key).copied(),
            key: key.to_string(),
            message: format!("{message} (sequence {index})"),
        };
        let p = resolve(&cell.spec, &self.file, &self.name, index, cell, seed, &err)?;
        let spec = TireSpec::parse(&p.tire_size).map_err(|e| err("tire.size", e.to_string()))?;
        TireGeometry::new(spec, p.tread.clone()).map_err(|e| match e {
            SimError::Geometry { key, message } => err(&key, message),
            other => other,
        })?;
        Ok(p)
    }
}

fn resolve(
    spec: &Spec,
    file: &Path,
    name: &str,
    index: usize,
    cell: &Cell,
    seed: u64,
    err: &dyn Fn(&str, String) -> SimError,
) -> Result<SequenceParams, SimError> {
    let t = &spec.tire;
    let mut rng = section_rng(seed, "tire");
    let tire_spec = TireSpec::parse(&t.size).map_err(|e| err("tire.size", e.to_string()))?;
    let defaults = TreadParams::passenger(&tire_spec, 6.0);
    let depth_mm = t.depth_mm.draw(&mut rng);
    let new_depth_mm = t.new_depth_mm.draw(&mut rng);
    let tread_width_mm = t
        .tread_width_mm
        .as_ref()
        .map_or(defaults.tread_width_mm, |p| p.draw(&mut rng));
    let crown_drop_mm = t.crown_drop_mm.draw(&mut rng);
    let shoulder_radius_mm = t.shoulder_radius_mm.draw(&mut rng);
    let pitch_mm = t.pitch_mm.draw(&mut rng);
    let centres_mm: Vec<f64> = match &t.groove_centres_mm {
        Some(v) => v.iter().map(|p| p.draw(&mut rng)).collect(),
        // Default layout scales with the tread width.
        None => defaults
            .grooves
            .centres_mm
            .iter()
            .map(|c| c * tread_width_mm / defaults.tread_width_mm)
            .collect(),
    };
    let grooves = GrooveParams {
        centres_mm,
        width_mm: t.groove_width_mm.draw(&mut rng),
        draft_deg: t.groove_draft_deg.draw(&mut rng),
        fillet_mm: t.groove_fillet_mm.draw(&mut rng),
    };
    let ribs = match t.lateral_ribs.draw(&mut rng).as_str() {
        "all" => LateralRibs::All,
        "none" => LateralRibs::None,
        _ => LateralRibs::Shoulders,
    };
    let lateral = LateralParams {
        width_mm: t.lateral_width_mm.draw(&mut rng),
        depth_mm: t.lateral_depth_mm.draw(&mut rng),
        ribs,
    };
    let sipes = SipeParams {
        per_pitch: t.sipes_per_pitch as u32,
        width_mm: t.sipe_width_mm.draw(&mut rng),
        depth_mm: t.sipe_depth_mm.draw(&mut rng),
    };
    let nominal = t.twi_height_mm.draw(&mut rng);
    let dev_mean = t.twi_deviation_mean_mm.draw(&mut rng);
    let dev_sd = t.twi_deviation_sd_mm.draw(&mut rng);
    let limit = match t.twi_limit.draw(&mut rng).as_str() {
        "fold" => effects::tolerance::TwiLimit::Fold,
        "clamp" => effects::tolerance::TwiLimit::Clamp,
        _ => effects::tolerance::TwiLimit::None,
    };
    let length_mm = t.twi_length_mm.draw(&mut rng);
    let ramp_mm = t.twi_ramp_mm.draw(&mut rng);
    let phase_deg = t.twi_phase_deg.draw(&mut rng);
    // Drawn last so that adding it changed no earlier draw of the section.
    let wear_gradient_mm = t.wear_gradient_mm.draw(&mut rng);
    // Production tolerance (effects::tolerance): one draw per TWI, groove
    // by groove, from the sequence seed's tolerance sub-seed.
    let twi_tolerance = effects::tolerance::TwiToleranceConfig {
        nominal_mm: nominal,
        sd_mm: dev_sd,
        mean_offset_mm: dev_mean,
        limit,
    };
    let per_groove = t.twi_count as usize;
    let all = effects::tolerance::twi_heights(
        &twi_tolerance,
        grooves.centres_mm.len() * per_groove,
        seed,
    )
    .map_err(|e| match e {
        EffectError::InvalidParameter {
            name,
            value,
            expected,
        } => {
            let key = match name {
                "nominal_mm" => "tire.twi.height_mm",
                "sd_mm" => "tire.twi.deviation_sd_mm",
                _ => "tire.twi.deviation_mean_mm",
            };
            err(key, format!("{value} is not {expected}"))
        }
        other => err("tire.twi", other.to_string()),
    })?;
    let heights_mm = all.chunks(per_groove.max(1)).map(<[f64]>::to_vec).collect();
    let twi = TwiParams {
        count: t.twi_count as u32,
        length_mm,
        ramp_mm,
        phase_deg,
        nominal_height_mm: nominal,
        heights_mm,
    };
    let mut tread = TreadParams {
        new_depth_mm,
        depth_mm,
        tread_width_mm,
        crown_drop_mm,
        shoulder_radius_mm,
        grooves,
        pitch_mm,
        lateral,
        sipes,
        twi,
        wear_gradient_mm,
        // The centred groove keeps `depth_mm` under uneven wear (set below,
        // once the camera's groove is known).
        wear_reference_y_mm: 0.0,
    };

    let c = &spec.camera;
    let mut rng = section_rng(seed, "camera");
    let hfov_deg = c.hfov_deg.draw(&mut rng);
    if hfov_deg <= 0.0 || hfov_deg >= 180.0 {
        return Err(err(
            "camera.hfov_deg",
            format!("{hfov_deg} is outside (0, 180) degrees"),
        ));
    }
    let mut dist = [0.0; 5];
    for (d, p) in dist.iter_mut().zip(&c.dist) {
        *d = p.draw(&mut rng);
    }
    let height_mm = c.height_mm.draw(&mut rng);
    if height_mm <= 0.0 {
        return Err(err(
            "camera.height_mm",
            format!("must be above the grazing point (> 0), got {height_mm}"),
        ));
    }
    let groove = c.groove as usize;
    if groove >= tread.grooves.centres_mm.len() {
        return Err(err(
            "camera.groove",
            format!(
                "{groove} but the tire has {} grooves (0-based)",
                tread.grooves.centres_mm.len()
            ),
        ));
    }
    tread.wear_reference_y_mm = tread.grooves.centres_mm[groove];
    let mut tilt = [0.0; 3];
    for (v, (p, key)) in tilt.iter_mut().zip([
        (&c.tilt_pitch_deg, "camera.tilt_deg.pitch"),
        (&c.tilt_yaw_deg, "camera.tilt_deg.yaw"),
        (&c.tilt_roll_deg, "camera.tilt_deg.roll"),
    ]) {
        *v = p.draw(&mut rng);
        if v.abs() > MAX_TILT_DEG {
            return Err(err(key, format!("{v} degrees exceeds ±{MAX_TILT_DEG}")));
        }
    }
    let camera = CameraParams {
        width: c.width as u32,
        height: c.height as u32,
        hfov_deg,
        dist,
        height_mm,
        groove,
        tilt_deg: TiltDeg {
            pitch: tilt[0],
            yaw: tilt[1],
            roll: tilt[2],
        },
    };

    let m = &spec.motion;
    let mut rng = section_rng(seed, "motion");
    let mode = if m.mode.draw(&mut rng) == "roll" {
        MotionMode::Roll
    } else {
        MotionMode::TurnInPlace
    };
    let speed_kmh = m.speed_kmh.draw(&mut rng);
    if speed_kmh <= 0.0 {
        return Err(err(
            "motion.speed_kmh",
            format!("must be positive, got {speed_kmh}"),
        ));
    }
    let fps = m.fps.draw(&mut rng);
    if fps <= 0.0 {
        return Err(err("motion.fps", format!("must be positive, got {fps}")));
    }
    let twi_pass_at = m.twi_pass_at.draw(&mut rng);
    if !(0.0..=1.0).contains(&twi_pass_at) {
        return Err(err(
            "motion.twi_pass_at",
            format!("must be in [0, 1], got {twi_pass_at}"),
        ));
    }
    let passing_twi = m.passing_twi as usize;
    if passing_twi >= tread.twi.count as usize {
        return Err(err(
            "motion.passing_twi",
            format!("{passing_twi} but there are {} TWIs", tread.twi.count),
        ));
    }
    let frames = m.frames as usize;
    let profile = match m.profile.draw(&mut rng).as_str() {
        "set_off" => SpeedProfile::SetOff,
        "stop" => SpeedProfile::Stop,
        _ => SpeedProfile::Constant,
    };
    let profile_at = m.profile_at.draw(&mut rng);
    if !(0.0..=1.0).contains(&profile_at) {
        return Err(err(
            "motion.profile_at",
            format!("must be in [0, 1], got {profile_at}"),
        ));
    }
    let accel_mps2 = m.accel_mps2.draw(&mut rng);
    if accel_mps2 <= 0.0 {
        return Err(err(
            "motion.accel_mps2",
            format!("must be positive, got {accel_mps2}"),
        ));
    }
    let twi_windows = m.twi_windows as usize;
    if twi_windows > 0 {
        if twi_windows > tread.twi.count as usize {
            return Err(err(
                "motion.twi_windows",
                format!(
                    "{twi_windows} windows but the tire has {} TWIs",
                    tread.twi.count
                ),
            ));
        }
        if !frames.is_multiple_of(twi_windows) || frames / twi_windows < 2 {
            return Err(err(
                "motion.twi_windows",
                format!("{frames} frames do not split into {twi_windows} windows of 2 or more"),
            ));
        }
        if profile != SpeedProfile::Constant {
            return Err(err(
                "motion.twi_windows",
                "trigger windows need motion.profile = \"constant\"".to_owned(),
            ));
        }
    }
    let steer_deg = m.steer_deg.draw(&mut rng);
    if steer_deg.abs() > MAX_STEER_DEG {
        return Err(err(
            "motion.steer_deg",
            format!("{steer_deg} degrees exceeds ±{MAX_STEER_DEG}"),
        ));
    }
    let motion = MotionParams {
        mode,
        speed_kmh,
        fps,
        frames,
        twi_pass_at,
        passing_twi,
        steer_deg,
        profile,
        profile_at,
        accel_mps2,
        twi_windows,
    };
    let covered_mm = motion.travelled_mm(motion.duration_s()) - motion.travelled_mm(0.0);
    if covered_mm < tread.twi.length_mm {
        return Err(err(
            "motion.frames",
            format!(
                "{frames} frames at {speed_kmh:.2} km/h and {fps} fps cover {covered_mm:.1} mm of tread, less than one TWI ({} mm): no TWI pass",
                tread.twi.length_mm
            ),
        ));
    }

    let l = &spec.light;
    let mut rng = section_rng(seed, "light");
    let light = LightParams {
        sun_elevation_deg: l.sun_elevation_deg.draw(&mut rng),
        sun_azimuth_deg: l.sun_azimuth_deg.draw(&mut rng),
        sun_intensity: l.sun_intensity.draw(&mut rng),
        ambient: l.ambient.draw(&mut rng),
        exposure: l.exposure.draw(&mut rng),
        illuminator: l.illuminator.draw(&mut rng),
    };
    for (v, key) in [
        (light.sun_intensity, "light.sun_intensity"),
        (light.ambient, "light.ambient"),
        (light.exposure, "light.exposure"),
        (light.illuminator, "light.illuminator"),
    ] {
        if v < 0.0 {
            return Err(err(key, format!("must not be negative, got {v}")));
        }
    }
    if !(-90.0..=90.0).contains(&light.sun_elevation_deg) {
        return Err(err(
            "light.sun_elevation_deg",
            format!("{} is outside [-90, 90]", light.sun_elevation_deg),
        ));
    }

    let mut rng = section_rng(seed, "scene");
    let surface = match spec.scene.surface.draw(&mut rng).as_str() {
        "asphalt" => Surface::Asphalt,
        "concrete" => Surface::Concrete,
        "paving" => Surface::Paving,
        "gravel" => Surface::Gravel,
        _ => Surface::Floor,
    };
    let r = &spec.render;
    let mut effects = read_effects(file, &spec.effects_nodes, seed)?;
    effects.twi_tolerance = twi_tolerance;
    if effects.fill.stretches > 0 && effects.fill.height_mm > tread.new_depth_mm {
        return Err(err(
            "effects.fill.height_mm",
            format!(
                "{} mm is above the new tread ({} mm deep)",
                effects.fill.height_mm, tread.new_depth_mm
            ),
        ));
    }
    Ok(SequenceParams {
        scenario: name.to_string(),
        index,
        cell: cell.info.index,
        cell_label: cell.info.label.clone(),
        seed,
        tire_size: t.size.clone(),
        tread,
        camera,
        motion,
        light,
        surface,
        arch: spec.scene.arch,
        render: RenderParams {
            supersample: r.supersample as u32,
            write_depth: r.write_depth,
            write_mask: r.write_mask,
        },
        effects,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, SimError> {
        Scenario::parse(text, Path::new("test.toml"))
    }

    #[test]
    fn setup_i_loads_with_twenty_sequences() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-i.toml");
        let s = Scenario::load(&path).unwrap();
        assert!(s.sequence_count() >= 20);
        for i in 0..s.sequence_count() {
            let p = s.sequence(i).unwrap();
            assert_eq!(p.tire_size, "205/50 R17");
            assert!((p.tread.depth_mm - 6.0).abs() < 1e-12);
            assert!((120.0..=300.0).contains(&p.camera.height_mm));
            assert!((0.3..=1.0).contains(&p.motion.speed_kmh));
            assert!((60.0..=70.0).contains(&p.camera.hfov_deg));
            assert_eq!((p.camera.width, p.camera.height), (1920, 1080));
            assert_eq!(p.motion.mode, MotionMode::TurnInPlace);
            assert_eq!(p.surface, Surface::Floor);
        }
    }

    #[test]
    fn same_seed_same_params_and_sequences_differ() {
        let text = "seed = 7\nsequences = 3\n[camera]\nheight_mm = { uniform = [120, 300] }\n";
        let a = parse(text).unwrap();
        let b = parse(text).unwrap();
        for i in 0..3 {
            assert_eq!(a.sequence(i).unwrap(), b.sequence(i).unwrap());
        }
        assert_ne!(
            a.sequence(0).unwrap().camera.height_mm,
            a.sequence(1).unwrap().camera.height_mm
        );
        let mut c = parse(text).unwrap();
        c.set_seed(8).unwrap();
        assert_ne!(
            a.sequence(0).unwrap().camera.height_mm,
            c.sequence(0).unwrap().camera.height_mm
        );
    }

    #[test]
    fn seeds_follow_splitmix64() {
        // Reference values of SplitMix64 seeded with 0 (Vigna's splitmix64.c).
        assert_eq!(sequence_seed(0, 0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(sequence_seed(0, 1), 0x6E78_9E6A_A1B9_65F4);
        assert_ne!(sequence_seed(1, 0), sequence_seed(0, 0));
    }

    #[test]
    fn distributions_stay_in_range_and_choice_picks_listed() {
        let text = "sequences = 50\n[tire]\ndepth_mm = { choice = [2.0, 4.0, 7.5] }\n[camera]\nhfov_deg = { normal = [65, 1] }\n";
        let s = parse(text).unwrap();
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..50 {
            let p = s.sequence(i).unwrap();
            seen.insert((p.tread.depth_mm * 10.0) as i64);
        }
        assert_eq!(seen.into_iter().collect::<Vec<_>>(), vec![20, 40, 75]);
    }

    #[test]
    fn sweep_is_a_grid() {
        let text = "sequences = 2\n[sweep]\n\"tire.depth_mm\" = [2.0, 4.0, 6.0]\ncamera.height_mm = [120, 300]\n";
        let s = parse(text).unwrap();
        assert_eq!(s.cells().len(), 6);
        assert_eq!(s.sequence_count(), 12);
        // camera.height_mm < tire.depth_mm lexicographically: depth varies fastest.
        let p = s.sequence(2).unwrap();
        assert_eq!(p.cell, 1);
        assert!(
            (p.tread.depth_mm - 4.0).abs() < 1e-12 && (p.camera.height_mm - 120.0).abs() < 1e-12
        );
        let p = s.sequence(11).unwrap();
        assert!(
            (p.tread.depth_mm - 6.0).abs() < 1e-12 && (p.camera.height_mm - 300.0).abs() < 1e-12
        );
        assert!(s.cells()[5].label.contains("tire.depth_mm=6.0"));
    }

    #[test]
    fn unknown_key_names_file_key_and_line() {
        let e = parse("[tire]\ndepth_mm = 5\ndepht = 3\n").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, SimError::UnknownKey { .. }), "{msg}");
        assert!(
            msg.contains("test.toml:3") && msg.contains("tire.depht"),
            "{msg}"
        );
        let e = parse("[tire.twi]\nsd = 1\n").unwrap_err();
        assert!(e.to_string().contains("tire.twi.sd"), "{e}");
        let e = parse("[sweep]\n\"tire.nope\" = [1, 2]\n").unwrap_err();
        assert!(
            e.to_string().contains("tire.nope") && e.to_string().contains(":2"),
            "{e}"
        );
        let e = parse("[vibration]\nsigma_mm = 0.3\n").unwrap_err();
        assert!(e.to_string().contains("vibration"), "{e}");
    }

    #[test]
    fn trigger_windows_are_checked() {
        let bad = |motion: &str| {
            parse(&format!("[motion]\n{motion}\n"))
                .and_then(|s| s.sequence(0))
                .unwrap_err()
                .to_string()
        };
        let e = bad("frames = 50\ntwi_windows = 6");
        assert!(
            e.contains("motion.twi_windows") && e.contains("50 frames"),
            "{e}"
        );
        let e = bad("frames = 84\ntwi_windows = 7");
        assert!(e.contains("7 windows") && e.contains("6 TWIs"), "{e}");
        let e = bad("frames = 48\ntwi_windows = 2\nprofile = \"stop\"");
        assert!(e.contains("constant"), "{e}");
        let p = parse("[motion]\nframes = 48\ntwi_windows = 2\n")
            .unwrap()
            .sequence(0)
            .unwrap();
        assert_eq!((p.motion.twi_windows, p.motion.window_frames()), (2, 24));
    }

    #[test]
    fn wrong_types_name_the_expected_type() {
        let e = parse("[camera]\nhfov_deg = \"wide\"\n").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, SimError::WrongType { .. }));
        assert!(
            msg.contains("camera.hfov_deg") && msg.contains("a number") && msg.contains(":2"),
            "{msg}"
        );
        let e = parse("[camera]\nwidth = 1920.5\n").unwrap_err();
        assert!(e.to_string().contains("an integer"), "{e}");
        let e = parse("[scene]\narch = 1\n").unwrap_err();
        assert!(e.to_string().contains("a boolean"), "{e}");
        let e = parse("[tire]\ndepth_mm = { gauss = [1, 2] }\n").unwrap_err();
        assert!(e.to_string().contains("uniform"), "{e}");
        let e = parse("[scene]\nsurface = \"ice\"\n").unwrap_err();
        assert!(e.to_string().contains("scene.surface"), "{e}");
    }

    #[test]
    fn impossible_values_are_errors() {
        let e = parse("[tire]\ndepth_mm = 9.0\n").unwrap_err();
        assert!(
            matches!(e, SimError::InvalidValue { .. }) && e.to_string().contains("tire.depth_mm"),
            "{e}"
        );
        assert!(e.to_string().contains(":2"), "{e}");
        let e = parse("[tire.grooves]\nwidth_mm = 40\n").unwrap_err();
        assert!(e.to_string().contains("tire.grooves.width_mm"), "{e}");
        let e = parse("[camera]\nhfov_deg = 180\n").unwrap_err();
        assert!(e.to_string().contains("(0, 180)"), "{e}");
        let e = parse("[motion]\nframes = 2\nspeed_kmh = 0.3\n").unwrap_err();
        assert!(e.to_string().contains("motion.frames"), "{e}");
        let e = parse("[tire]\nsize = \"205/50 17\"\n").unwrap_err();
        assert!(e.to_string().contains("205/50 17"), "{e}");
        let e = parse("[tire\n").unwrap_err();
        assert!(matches!(e, SimError::TomlSyntax { .. }), "{e}");
        for e in [
            parse("[tire]\ndepth_mm = 9.0\n").unwrap_err(),
            parse("x = 1").unwrap_err(),
        ] {
            assert!(e.is_bad_input());
        }
    }

    #[test]
    fn uneven_wear_keeps_the_centred_groove_at_depth_mm_and_names_bad_values() {
        let s =
            parse("[tire]\nwear_gradient_mm = { uniform = [0.5, 1.0] }\n[camera]\ngroove = 2\n")
                .unwrap();
        let p = s.sequence(0).unwrap();
        assert!((0.5..=1.0).contains(&p.tread.wear_gradient_mm));
        assert_eq!(p.tread.wear_reference_y_mm, p.tread.grooves.centres_mm[2]);
        // Off by default; a too-large gradient names file, key and line.
        let p0 = parse("").unwrap().sequence(0).unwrap();
        assert_eq!(p0.tread.wear_gradient_mm, 0.0);
        let e = parse("[tire]\ndepth_mm = 6.0\nwear_gradient_mm = 5.0\n").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, SimError::InvalidValue { .. }), "{msg}");
        assert!(
            msg.contains("test.toml")
                && msg.contains("tire.wear_gradient_mm")
                && msg.contains(":3"),
            "{msg}"
        );
        let e = parse("[tire]\nwear_gradient_mm = \"lots\"\n").unwrap_err();
        assert!(e.to_string().contains("tire.wear_gradient_mm"), "{e}");
    }

    #[test]
    fn resolved_json_keeps_the_distributions() {
        let s = parse("[camera]\nheight_mm = { uniform = [120, 300] }\n").unwrap();
        let j = s.resolved_json();
        let h = &j["cells"][0]["spec"]["camera"]["height_mm"]["dist"];
        assert_eq!(h["uniform"], serde_json::json!([120.0, 300.0]), "{j}");
        let p = serde_json::to_value(s.sequence(0).unwrap()).unwrap();
        assert!(p["camera"]["height_mm"].as_f64().unwrap() >= 120.0);
    }

    #[test]
    fn fast_motion_warns() {
        let s = parse("[motion]\nspeed_kmh = 3.0\n").unwrap();
        assert_eq!(s.warnings().len(), 1, "{:?}", s.warnings());
        let s = parse("[motion]\nspeed_kmh = 0.8\n").unwrap();
        assert!(s.warnings().is_empty());
    }

    #[test]
    fn twi_heights_drawn_per_twi() {
        let s = parse("[tire.twi]\ndeviation_sd_mm = 0.025\n").unwrap();
        let p = s.sequence(0).unwrap();
        let h: Vec<f64> = p.tread.twi.heights_mm.concat();
        assert_eq!(h.len(), 24);
        assert!(h.iter().all(|x| (x - 1.6).abs() < 0.2));
        assert!(h.windows(2).any(|w| w[0] != w[1]));
        let s = parse("[tire.twi]\ndeviation_sd_mm = 0\n").unwrap();
        assert!(
            s.sequence(0)
                .unwrap()
                .tread
                .twi
                .heights_mm
                .concat()
                .iter()
                .all(|&x| x == 1.6)
        );
    }

    const EFFECTS: &str = r#"
[motion]
steer_deg = 2.0
profile = "set_off"
profile_at = 0.1
accel_mps2 = 2.0
speed_kmh = 0.8
[effects.vibration]
[[effects.vibration.components]]
name = "engine"
band_lo_hz = 20.0
band_hi_hz = 50.0
dz_rms_mm = { uniform = [0.1, 0.3] }
[effects.noise]
[effects.jpeg]
quality = { uniform = [80, 90] }
[effects.soiling]
spots = 2
film_fraction = 0.05
[effects.stones]
count = { choice = [0, 2] }
"#;

    #[test]
    fn effects_section_resolves_with_draws_per_sequence() {
        let s = parse(EFFECTS).unwrap();
        let a = s.sequence(0).unwrap();
        assert_eq!(a, s.sequence(0).unwrap());
        let e = &a.effects;
        assert_eq!(e.vibration.components.len(), 1);
        let dz = e.vibration.components[0].dz_rms_mm;
        assert!((0.1..=0.3).contains(&dz), "{dz}");
        assert!(e.develop.noise.enabled && e.develop.jpeg.enabled);
        assert!((80..=90).contains(&e.develop.jpeg.quality));
        assert!(!e.motion_blur.enabled && !e.defocus.enabled);
        assert_eq!(e.soiling.spots, 2);
        assert_eq!(a.motion.steer_deg, 2.0);
        assert_eq!(a.motion.profile, SpeedProfile::SetOff);
        let dzs: Vec<f64> = (0..8)
            .map(|i| s.sequence(i).unwrap().effects.vibration.components[0].dz_rms_mm)
            .collect();
        assert!(dzs.windows(2).any(|w| w[0] != w[1]), "drawn per sequence");
        // Serialisable round trip (truth.json).
        let json = serde_json::to_string(&a).unwrap();
        let back: SequenceParams = serde_json::from_str(&json).unwrap();
        assert_eq!((&back.effects, &back.motion), (&a.effects, &a.motion));
        // No [effects]: everything off.
        let plain = parse("").unwrap().sequence(0).unwrap();
        assert!(plain.effects.sensor_is_identity());
        assert!(plain.effects.vibration.components.is_empty());
    }

    #[test]
    fn fill_and_tread_debris_keys_resolve_and_bad_values_name_the_key() {
        let s = parse(
            "[effects.fill]\nstretches = 2\nkind = \"snow\"\nheight_mm = { uniform = [1.0, 2.0] }\n[effects.tread_debris]\ncount = 3\n",
        )
        .unwrap();
        let e = s.sequence(0).unwrap().effects;
        assert_eq!(
            (e.fill.stretches, e.fill.kind),
            (2, effects::dirt::FillKind::Snow)
        );
        assert!((1.0..=2.0).contains(&e.fill.height_mm));
        assert_eq!(e.tread_debris.count, 3);
        let off = parse("").unwrap().sequence(0).unwrap().effects;
        assert_eq!(off.fill.stretches, 0);
        assert_eq!(off.tread_debris.count, 0);
        for (text, key) in [
            (
                "[effects.fill]\nstretches = 1\nkind = \"sand\"\n",
                "effects.fill.kind",
            ),
            (
                "[effects.fill]\nstretches = 1\nramp_mm = 30.0\n",
                "effects.fill.length_min_mm",
            ),
            (
                "[effects.fill]\nstretches = 1\nheight_mm = 12.0\n",
                "effects.fill.height_mm",
            ),
            ("[effects.fill]\ndepth_mm = 1.0\n", "effects.fill.depth_mm"),
            (
                "[effects.tread_debris]\ncount = 2\nsize_max_mm = 0.5\n",
                "effects.tread_debris.size_max_mm",
            ),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains("test.toml"), "{text}: {e}");
        }
    }

    #[test]
    fn effects_errors_name_key_line_and_expectation() {
        let e = parse(
            "[effects.noise]
full_well = 6000
",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("test.toml:2") && e.contains("effects.noise.full_well"),
            "{e}"
        );
        let e = parse(
            "[effects.jpeg]
quality = \"high\"
",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("test.toml:2") && e.contains("effects.jpeg.quality"),
            "{e}"
        );
        assert!(e.contains("a number or a distribution"), "{e}");
        let e = parse(
            "[effects.soiling]
film_fraction = 1.5
",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("effects.soiling.film_fraction") && e.contains(":2"),
            "{e}"
        );
        let e = parse(
            "[effects]
smoke = 1
",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("effects.smoke"), "{e}");
        let e = parse(
            "[[effects.vibration.components]]
dz_rms = 1
",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("effects.vibration.components[0].dz_rms"), "{e}");
        let e = parse(
            "[effects.noise]
enabled = 1
",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("a boolean"), "{e}");
    }

    #[test]
    fn twi_tolerance_is_the_effects_mechanism() {
        let s = parse("[tire.twi]\ndeviation_mean_mm = 0.6\ndeviation_sd_mm = 0.025\n").unwrap();
        let p = s.sequence(3).unwrap();
        let want = effects::tolerance::twi_heights(&p.effects.twi_tolerance, 24, p.seed).unwrap();
        assert_eq!(p.tread.twi.heights_mm.concat(), want);
        let mean = want.iter().sum::<f64>() / 24.0;
        assert!((mean - 2.2).abs() < 0.03, "{mean}");
        let e = parse("[tire.twi]\ndeviation_sd_mm = 2.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("tire.twi.deviation_sd_mm") && e.contains(":2"),
            "{e}"
        );
    }

    #[test]
    fn effect_presets_and_sweeps_load() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let md = std::fs::read_to_string(root.join("effects-presets.md")).unwrap();
        let blocks: Vec<&str> = md
            .split("```toml")
            .skip(1)
            .map(|b| b.split("```").next().unwrap())
            .collect();
        assert_eq!(blocks.len(), 3);
        let fx: Vec<EffectsParams> = blocks
            .iter()
            .map(|b| parse(b).unwrap().sequence(0).unwrap().effects)
            .collect();
        assert!(fx[0].develop.noise.enabled && fx[0].vibration.components.is_empty());
        assert_eq!(fx[1].develop.jpeg.quality, 90);
        assert_eq!(
            fx[1].vibration,
            effects::vibration::VibrationConfig::setup_ii()
        );
        assert!(fx[2].motion_blur.enabled && fx[2].defocus.enabled && fx[2].soiling.spots == 3);
        let iii = Scenario::load(&root.join("setup-iii.toml")).unwrap();
        let drawn: Vec<EffectsParams> = (0..iii.sequence_count())
            .map(|i| iii.sequence(i).unwrap().effects)
            .collect();
        assert!(
            drawn.iter().any(|e| e.fill.stretches > 0),
            "setup III: no mud"
        );
        assert!(
            drawn.iter().any(|e| e.tread_debris.count > 0),
            "setup III: no debris"
        );
        for name in [
            "vibration",
            "noise",
            "jpeg",
            "twi",
            "soiling",
            "wear",
            "fill",
            "tread-debris",
            "wet",
            "steer",
            "illuminator",
        ] {
            let s = Scenario::load(&root.join(format!("sweeps/effects-{name}.toml"))).unwrap();
            assert!(s.cells().len() >= 4, "{name}");
        }
        let lamp = Scenario::load(&root.join("sweeps/effects-illuminator.toml")).unwrap();
        let last = lamp.sequence(lamp.sequence_count() - 1).unwrap();
        assert_eq!(last.light.illuminator, 1.0);
        let s = Scenario::load(&root.join("sweeps/effects-twi.toml")).unwrap();
        let last = s.sequence(s.sequence_count() - 1).unwrap();
        assert_eq!(last.effects.twi_tolerance.mean_offset_mm, 0.6);
        for setup in ["setup-ii", "setup-iii"] {
            let s = Scenario::load(&root.join(format!("{setup}.toml"))).unwrap();
            let w: Vec<f64> = (0..s.sequence_count())
                .map(|i| s.sequence(i).unwrap().tread.wear_gradient_mm)
                .collect();
            assert!(w.iter().any(|&g| g != 0.0), "{setup}: no uneven wear");
        }
    }

    /// A token that may stand as a TOML value, wild ones among them.
    fn token() -> impl proptest::strategy::Strategy<Value = String> {
        use proptest::prelude::*;
        prop_oneof![
            any::<i64>().prop_map(|v| v.to_string()),
            (0u64..100).prop_map(|v| v.to_string()),
            any::<f64>().prop_map(|v| format!("{v:?}")),
            (-5.0f64..500.0).prop_map(|v| format!("{v:?}")),
            proptest::sample::select(vec![
                "nan",
                "inf",
                "-inf",
                "0",
                "-1",
                "1e308",
                "4000000000",
                "1000000000000",
                "true",
                "\"\"",
                "\"x\"",
                "[]",
                "[1.0]",
                "[0.0, 0.0, 0.0, 0.0, 0.0]",
                "{ uniform = [5.0, 1.0] }",
                "{ uniform = [1.0, 1e300] }",
                "{ normal = [0.0, -1.0] }",
                "{ normal = [nan, 1.0] }",
                "{ choice = [] }",
                "{ choice = [1, \"a\"] }",
                "{ other = 1 }",
            ])
            .prop_map(str::to_owned),
        ]
    }

    /// A scenario's text with some lines changed: the value after `=`
    /// replaced by a token, the line dropped or doubled.
    fn mutated(text: &'static str) -> impl proptest::strategy::Strategy<Value = String> {
        use proptest::prelude::*;
        let edit = (any::<proptest::sample::Index>(), 0u8..4, token());
        proptest::collection::vec(edit, 1..6).prop_map(move |edits| {
            let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
            for (at, kind, token) in edits {
                if lines.is_empty() {
                    break;
                }
                let i = at.index(lines.len());
                match kind {
                    0 => {
                        lines.remove(i);
                    }
                    1 => {
                        let l = lines[i].clone();
                        lines.insert(i, l);
                    }
                    _ => {
                        if let Some((key, _)) = lines[i].split_once('=') {
                            lines[i] = format!("{key}= {token}");
                        }
                    }
                }
            }
            lines.join("\n")
        })
    }

    /// Parses `text` and draws its first sequences: errors are fine,
    /// panics are not.
    fn parse_and_draw(text: &str) {
        if let Ok(s) = parse(text) {
            let _ = s.resolved_json();
            for i in 0..s.sequence_count().min(3) {
                let _ = s.sequence(i);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(crate::fuzz::config(32))]

        /// The test fixture and setup III (every effect) with changed
        /// lines: an error or a scenario, never a panic.
        #[test]
        fn fuzz_scenario_with_changed_lines(
            text in proptest::prop_oneof![
                mutated(include_str!("../../tests/fixtures/tiny.toml")),
                mutated(include_str!("../../scenarios/setup-iii.toml")),
            ]
        ) {
            parse_and_draw(&text);
        }

        /// Scenario text cut short anywhere, and random bytes.
        #[test]
        fn fuzz_scenario_truncated_or_random(
            cut in proptest::prelude::any::<proptest::sample::Index>(),
            bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..200),
        ) {
            let text = include_str!("../../scenarios/setup-iii.toml");
            let mut end = cut.index(text.len() + 1);
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            parse_and_draw(&text[..end]);
            parse_and_draw(&String::from_utf8_lossy(&bytes));
        }
    }
}
