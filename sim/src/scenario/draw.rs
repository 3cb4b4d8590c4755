//! `[effects]` drawn for one sequence (DESIGN.md's figures per setup in
//! `scenarios/effects-presets.md`). Sub-tables: `vibration`
//! (`[[effects.vibration.components]]`), `exposure`, `motion_blur`,
//! `defocus`, `soiling`, `shading`, `noise`, `tone`, `jpeg`, `dust`, `wet`, `stones`,
//! `fill`, `tread_debris`; their keys are the fields of the
//! [`crate::effects`] configs (with three shorter names, [`RENAMES`]).
//!
//! Each sub-table draws from its own stream ([`section_rng`] of
//! `effects.<name>`): its written distributions are drawn in the order of
//! its [`Draw`] list and replaced by the drawn numbers, then the effect's
//! config is deserialised from the table directly (its `deny_unknown_fields`
//! rejects unknown keys, its `Default` fills absent ones) and range-checked
//! by its own `validate`. A switchable effect is on when its sub-table is
//! present, unless it says `enabled = false`; a missing sub-table is that
//! effect off.

use std::collections::BTreeMap;
use std::path::Path;

use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use serde::de::DeserializeOwned;

use super::de::{from_node, from_table};
use super::error::DeError;
use super::param::{Param, Pick};
use super::tree::{Node, Origin, Table, V, get, join, wrong_type};
use crate::effects::{EffectError, EffectsParams, dirt, sensor};
use crate::error::SimError;
use crate::seed::section_rng;

/// How one key is drawn.
#[derive(Clone, Copy)]
enum Draw {
    /// A number or distribution.
    Num,
    /// A number or distribution rounded to an integer in `lo..=hi`.
    Round(i64, i64),
    /// An integer in `lo..=hi`, written as it is.
    Int(i64, i64),
    /// An option of the config's enum, or a choice of them.
    Pick(fn(&Node, &str, &mut ChaCha8Rng) -> Result<V, DeError>),
    /// `n` numbers or distributions (`what` names them in messages).
    Array(usize, &'static str),
}

/// Scenario key → config field, where the scenario's name is shorter.
const RENAMES: &[(&str, &str, &str)] = &[
    ("wet", "albedo_factor", "wet_albedo_factor"),
    ("wet", "specular", "wet_specular"),
    ("dust", "albedo_linear", "dust_albedo_linear"),
];

/// The sub-tables, in reading order.
const SECTIONS: &[&str] = &[
    "vibration",
    "exposure",
    "motion_blur",
    "defocus",
    "soiling",
    "shading",
    "noise",
    "tone",
    "jpeg",
    "dust",
    "wet",
    "stones",
    "fill",
    "tread_debris",
];

const COMPONENT: &[(&str, Draw)] = &[
    ("band_lo_hz", Draw::Num),
    ("band_hi_hz", Draw::Num),
    ("dx_rms_mm", Draw::Num),
    ("dy_rms_mm", Draw::Num),
    ("dz_rms_mm", Draw::Num),
    ("pitch_rms_deg", Draw::Num),
    ("roll_rms_deg", Draw::Num),
    ("yaw_rms_deg", Draw::Num),
    ("sinusoids", Draw::Int(1, 1024)),
];

const EXPOSURE: &[(&str, Draw)] = &[
    ("base_iso", Draw::Num),
    ("max_iso", Draw::Num),
    ("target_mean_linear", Draw::Num),
    ("min_exposure_s", Draw::Num),
    ("max_exposure_s", Draw::Num),
    ("exposure_s", Draw::Num),
    ("signal_per_s_per_light", Draw::Num),
];

/// The `[effects.exposure]` keys that are [`EffectsParams`] fields rather
/// than [`sensor::AutoExposureConfig`]'s.
const EXPOSURE_OWN: &[&str] = &["exposure_s", "signal_per_s_per_light"];

const MOTION_BLUR: &[(&str, Draw)] = &[
    ("max_step_px", Draw::Num),
    ("max_subframes", Draw::Int(1, 256)),
];

const DEFOCUS: &[(&str, Draw)] = &[
    ("focal_length_mm", Draw::Num),
    ("f_number", Draw::Num),
    ("focus_distance_mm", Draw::Num),
    ("max_radius_px", Draw::Num),
];

const SOILING: &[(&str, Draw)] = &[
    ("film_haze_linear", Draw::Num),
    ("spots", Draw::Round(0, 64)),
    ("spot_radius_min_frac", Draw::Num),
    ("spot_radius_max_frac", Draw::Num),
    ("spot_opacity_min", Draw::Num),
    ("spot_opacity_max", Draw::Num),
    ("bright_probability", Draw::Num),
    ("dark_level_linear", Draw::Num),
    ("bright_level_linear", Draw::Num),
    ("spot_softness_frac", Draw::Num),
    ("film_fraction", Draw::Num),
];

const SHADING: &[(&str, Draw)] = &[("ratio", Draw::Num), ("angle_deg", Draw::Num)];

const NOISE: &[(&str, Draw)] = &[("full_well_e", Draw::Num), ("read_noise_e", Draw::Num)];

const TONE: &[(&str, Draw)] = &[
    ("curve", Draw::Pick(pick::<sensor::ToneCurve>)),
    ("gamma", Draw::Num),
];

const JPEG: &[(&str, Draw)] = &[("quality", Draw::Round(1, 100))];

const DUST: &[(&str, Draw)] = &[
    ("albedo_linear", Draw::Array(3, "[r, g, b]")),
    ("coverage", Draw::Num),
    ("variation", Draw::Num),
    ("patch_mm", Draw::Num),
];

const WET: &[(&str, Draw)] = &[
    ("patches", Draw::Round(0, 64)),
    ("radius_min_mm", Draw::Num),
    ("radius_max_mm", Draw::Num),
    ("edge_mm", Draw::Num),
    ("albedo_factor", Draw::Num),
    ("specular", Draw::Num),
];

const STONES: &[(&str, Draw)] = &[
    ("count", Draw::Round(0, 64)),
    ("size_min_mm", Draw::Num),
    ("size_max_mm", Draw::Num),
    ("grazing_fraction", Draw::Num),
];

const FILL: &[(&str, Draw)] = &[
    ("kind", Draw::Pick(pick::<dirt::FillKind>)),
    ("stretches", Draw::Round(0, 64)),
    ("height_mm", Draw::Num),
    ("length_min_mm", Draw::Num),
    ("length_max_mm", Draw::Num),
    ("ramp_mm", Draw::Num),
    ("grazing_fraction", Draw::Num),
];

const TREAD_DEBRIS: &[(&str, Draw)] = &[
    ("count", Draw::Round(0, 256)),
    ("size_min_mm", Draw::Num),
    ("size_max_mm", Draw::Num),
    ("grazing_fraction", Draw::Num),
    ("reach_mm", Draw::Num),
];

/// Draws an option of `T` (every listed option must be one).
fn pick<T: DeserializeOwned + Serialize + Clone + 'static>(
    n: &Node,
    key: &str,
    rng: &mut ChaCha8Rng,
) -> Result<V, DeError> {
    let p: Pick<T> = from_node(n, key)?;
    match serde_json::to_value(p.draw(rng)) {
        Ok(serde_json::Value::String(s)) => Ok(V::Str(s)),
        _ => Err(serde::de::Error::custom("an option that is not a string")),
    }
}

/// One sub-table being drawn.
struct Section<'a> {
    file: &'a Path,
    name: &'static str,
    key: String,
    table: Table,
    origin: Option<Origin>,
    present: bool,
    origins: BTreeMap<String, Origin>,
}

impl<'a> Section<'a> {
    fn new(file: &'a Path, effects: &Table, name: &'static str) -> Result<Self, SimError> {
        let key = join("effects", name);
        let (table, origin) = match get(effects, name) {
            None => (Vec::new(), None),
            Some(n) => match &n.v {
                V::Table(t) => (t.clone(), n.origin.clone()),
                _ => return Err(wrong_type(file, &key, n, "a table")),
            },
        };
        let present = get(effects, name).is_some();
        let origins = table
            .iter()
            .filter_map(|(k, n)| Some((k.clone(), n.origin.clone()?)))
            .collect();
        Ok(Self {
            file,
            name,
            key,
            table,
            origin,
            present,
            origins,
        })
    }

    fn err(&self, e: DeError) -> SimError {
        let mut e = e.into_sim(self.file);
        if let SimError::UnknownKey { known, .. } = &mut e {
            for &(section, short, field) in RENAMES {
                if section == self.name {
                    *known = known.replace(field, short);
                }
            }
        }
        e
    }

    fn invalid(&self, k: &str, message: String) -> SimError {
        let o = self.origins.get(k);
        SimError::InvalidValue {
            file: o.map_or(self.file, |o| &o.file).to_path_buf(),
            line: o.map(|o| o.line),
            key: join(&self.key, k),
            message,
        }
    }

    /// Maps an effect's range check to an error naming this table's key.
    fn check(&self, r: Result<(), EffectError>) -> Result<(), SimError> {
        r.map_err(|e| match e {
            EffectError::InvalidParameter {
                name,
                value,
                expected,
            } => {
                let short = RENAMES
                    .iter()
                    .find(|&&(s, _, field)| s == self.name && field == name)
                    .map_or(name, |&(_, short, _)| short);
                self.invalid(short, format!("{value} is not {expected}"))
            }
            other => self.invalid("", other.to_string()),
        })
    }

    /// Draws the keys of `table` listed in `keys`, in that order.
    fn draw_keys(
        &self,
        prefix: &str,
        table: &mut Table,
        keys: &[(&str, Draw)],
        rng: &mut ChaCha8Rng,
    ) -> Result<(), SimError> {
        for &(k, how) in keys {
            let Some((_, node)) = table.iter_mut().find(|(key, _)| key == k) else {
                continue;
            };
            let key = join(prefix, k);
            let drawn = match how {
                Draw::Num => V::Float(self.param(node, &key)?.draw(rng)),
                Draw::Round(lo, hi) => {
                    let v = self.param(node, &key)?.draw(rng).round();
                    if !(lo as f64..=hi as f64).contains(&v) {
                        return Err(self.at(
                            node,
                            &key,
                            format!("must be in {lo}..={hi}, got {v}"),
                        ));
                    }
                    V::Int(v as i64)
                }
                Draw::Int(lo, hi) => match node.v {
                    V::Int(i) if (lo..=hi).contains(&i) => continue,
                    V::Int(i) => {
                        return Err(self.at(
                            node,
                            &key,
                            format!("must be in {lo}..={hi}, got {i}"),
                        ));
                    }
                    _ => return Err(wrong_type(self.file, &key, node, "an integer")),
                },
                Draw::Pick(f) => f(node, &key, rng).map_err(|e| self.err(e))?,
                Draw::Array(n, what) => {
                    let V::Array(items) = &node.v else {
                        return Err(wrong_type(
                            self.file,
                            &key,
                            node,
                            "an array of numbers or distributions",
                        ));
                    };
                    if items.len() != n {
                        let at = items.first().unwrap_or(&*node);
                        return Err(self.at(
                            at,
                            &key,
                            format!("needs {n} values {what}, got {}", items.len()),
                        ));
                    }
                    let mut out = Vec::with_capacity(n);
                    for (i, item) in items.iter().enumerate() {
                        let x = self.param(item, &format!("{key}[{i}]"))?.draw(rng);
                        out.push(Node {
                            v: V::Float(x),
                            origin: item.origin.clone(),
                        });
                    }
                    V::Array(out)
                }
            };
            node.v = drawn;
        }
        Ok(())
    }

    fn at(&self, node: &Node, key: &str, message: String) -> SimError {
        SimError::InvalidValue {
            file: node
                .origin
                .as_ref()
                .map_or(self.file, |o| &o.file)
                .to_path_buf(),
            line: node.line(),
            key: key.to_string(),
            message,
        }
    }

    fn param(&self, node: &Node, key: &str) -> Result<Param, SimError> {
        from_node(node, key).map_err(|e| self.err(e))
    }

    /// Draws the table's keys and renames them to the config's fields.
    fn drawn(&self, keys: &[(&str, Draw)], rng: &mut ChaCha8Rng) -> Result<Table, SimError> {
        let mut table = self.table.clone();
        let prefix = self.key.clone();
        self.draw_keys(&prefix, &mut table, keys, rng)?;
        for (k, node) in &mut table {
            if let Some(&(_, _, field)) = RENAMES
                .iter()
                .find(|r| r.0 == self.name && r.1 == k.as_str())
            {
                *k = field.to_string();
            } else if RENAMES
                .iter()
                .any(|r| r.0 == self.name && r.2 == k.as_str())
            {
                // The config's own name is not a scenario key.
                return Err(SimError::UnknownKey {
                    file: node
                        .origin
                        .as_ref()
                        .map_or(self.file, |o| &o.file)
                        .to_path_buf(),
                    line: node.line(),
                    key: join(&self.key, k),
                    known: keys.iter().map(|(k, _)| *k).collect::<Vec<_>>().join(", "),
                });
            }
        }
        Ok(table)
    }

    /// The config deserialised from the drawn table; a switchable effect
    /// gets `enabled` from the table's presence unless it says otherwise.
    fn config<T: DeserializeOwned>(
        &self,
        keys: &[(&str, Draw)],
        switchable: bool,
        rng: &mut ChaCha8Rng,
    ) -> Result<T, SimError> {
        let mut table = self.drawn(keys, rng)?;
        if switchable && get(&table, "enabled").is_none() {
            table.push((
                "enabled".into(),
                Node {
                    v: V::Bool(self.present),
                    origin: None,
                },
            ));
        }
        from_table(&table, &self.key, self.origin.as_ref()).map_err(|e| self.err(e))
    }

    /// The drawn number at `k` (after [`Self::drawn`]).
    fn number(table: &Table, k: &str) -> Option<f64> {
        match get(table, k)?.v {
            V::Float(x) => Some(x),
            V::Int(i) => Some(i as f64),
            _ => None,
        }
    }
}

/// Draws `[effects]` (the node of that key, `None` when absent) with the
/// sequence seed `seed`.
pub(super) fn draw_effects(
    file: &Path,
    effects: Option<&Node>,
    seed: u64,
) -> Result<EffectsParams, SimError> {
    let empty = Vec::new();
    let top: &Table = match effects {
        None => &empty,
        Some(n) => match &n.v {
            V::Table(t) => t,
            _ => return Err(wrong_type(file, "effects", n, "a table")),
        },
    };
    if let Some((k, n)) = top.iter().find(|(k, _)| !SECTIONS.contains(&k.as_str())) {
        return Err(SimError::UnknownKey {
            file: n.origin.as_ref().map_or(file, |o| &o.file).to_path_buf(),
            line: n.line(),
            key: join("effects", k),
            known: SECTIONS.join(", "),
        });
    }
    let mut e = EffectsParams::default();

    let (mut s, mut rng) = section(file, top, seed, "vibration")?;
    let mut table = s.table.clone();
    if let Some((_, list)) = table.iter_mut().find(|(k, _)| k == "components") {
        const EXPECTED: &str = "an array of tables ([[effects.vibration.components]])";
        let key = join(&s.key, "components");
        if !matches!(list.v, V::Array(_)) {
            return Err(wrong_type(file, &key, list, EXPECTED));
        }
        if let V::Array(items) = &mut list.v {
            for (i, c) in items.iter_mut().enumerate() {
                let ckey = format!("{key}[{i}]");
                if !matches!(c.v, V::Table(_)) {
                    return Err(wrong_type(file, &ckey, c, EXPECTED));
                }
                if let V::Table(entries) = &mut c.v {
                    s.draw_keys(&ckey, entries, COMPONENT, &mut rng)?;
                }
            }
        }
    }
    s.table = table;
    e.vibration = s.config(&[], false, &mut rng)?;
    for (i, c) in e.vibration.components.iter().enumerate() {
        let one = crate::effects::vibration::VibrationConfig {
            components: vec![c.clone()],
        };
        one.validate().map_err(|err| match err {
            EffectError::InvalidParameter {
                name,
                value,
                expected,
            } => component_error(&s, i, name, format!("{value} is not {expected}")),
            other => component_error(&s, i, "", other.to_string()),
        })?;
    }

    let (s, mut rng) = section(file, top, seed, "exposure")?;
    let mut table = s.drawn(EXPOSURE, &mut rng)?;
    let own: Table = EXPOSURE_OWN
        .iter()
        .filter_map(|k| super::tree::take(&mut table, k).map(|n| ((*k).to_string(), n)))
        .collect();
    e.exposure = from_table(&table, &s.key, s.origin.as_ref()).map_err(|err| {
        let mut err = s.err(err);
        if let SimError::UnknownKey { known, .. } = &mut err {
            known.push_str(&format!(", {}", EXPOSURE_OWN.join(", ")));
        }
        err
    })?;
    s.check(e.exposure.validate())?;
    if let Some(v) = Section::number(&own, "exposure_s") {
        if !(v > 0.0 && v <= 10.0) {
            return Err(s.invalid("exposure_s", format!("{v} is not in (0, 10] s")));
        }
        e.exposure_s = Some(v);
    }
    if let Some(v) = Section::number(&own, "signal_per_s_per_light") {
        e.signal_per_s_per_light = v;
    }
    if e.signal_per_s_per_light <= 0.0 {
        return Err(s.invalid(
            "signal_per_s_per_light",
            format!("must be positive, got {}", e.signal_per_s_per_light),
        ));
    }

    let (s, mut rng) = section(file, top, seed, "motion_blur")?;
    e.motion_blur = s.config(MOTION_BLUR, true, &mut rng)?;
    if e.motion_blur.max_step_px <= 0.0 {
        return Err(s.invalid("max_step_px", "must be positive".into()));
    }

    let (s, mut rng) = section(file, top, seed, "defocus")?;
    e.defocus = s.config(DEFOCUS, true, &mut rng)?;
    s.check(e.defocus.validate())?;

    let (s, mut rng) = section(file, top, seed, "soiling")?;
    e.soiling = s.config(SOILING, false, &mut rng)?;
    s.check(e.soiling.validate())?;

    let (s, mut rng) = section(file, top, seed, "shading")?;
    e.shading = s.config(SHADING, true, &mut rng)?;
    s.check(e.shading.validate())?;

    let (s, mut rng) = section(file, top, seed, "noise")?;
    e.develop.noise = s.config(NOISE, true, &mut rng)?;
    s.check(e.develop.noise.validate())?;

    let (s, mut rng) = section(file, top, seed, "tone")?;
    e.develop.tone = s.config(TONE, false, &mut rng)?;
    if !(0.1..=10.0).contains(&e.develop.tone.gamma) {
        return Err(s.invalid(
            "gamma",
            format!("{} is not in [0.1, 10]", e.develop.tone.gamma),
        ));
    }

    let (s, mut rng) = section(file, top, seed, "jpeg")?;
    e.develop.jpeg = s.config(JPEG, true, &mut rng)?;

    let (s, mut rng) = section(file, top, seed, "dust")?;
    e.dust = s.config(DUST, false, &mut rng)?;
    s.check(e.dust.validate())?;

    let (s, mut rng) = section(file, top, seed, "wet")?;
    e.wet = s.config(WET, false, &mut rng)?;
    s.check(e.wet.validate())?;

    let (s, mut rng) = section(file, top, seed, "stones")?;
    e.stones = s.config(STONES, false, &mut rng)?;
    let st = e.stones;
    for (k, v, lo, hi) in [
        ("size_min_mm", st.size_min_mm, 0.0, 1e3),
        ("size_max_mm", st.size_max_mm, st.size_min_mm, 1e3),
        ("grazing_fraction", st.grazing_fraction, 0.0, 1.0),
    ] {
        if !(lo..=hi).contains(&v) {
            return Err(s.invalid(k, format!("{v} is not in [{lo}, {hi}]")));
        }
    }

    let (s, mut rng) = section(file, top, seed, "fill")?;
    e.fill = s.config(FILL, false, &mut rng)?;
    s.check(e.fill.validate())?;

    let (s, mut rng) = section(file, top, seed, "tread_debris")?;
    e.tread_debris = s.config(TREAD_DEBRIS, false, &mut rng)?;
    s.check(e.tread_debris.validate())?;
    Ok(e)
}

/// A range error of vibration component `i`'s key `name`, at its line.
fn component_error(s: &Section<'_>, i: usize, name: &str, message: String) -> SimError {
    let key = format!("{}.components[{i}]", s.key);
    let node = match get(&s.table, "components").map(|n| &n.v) {
        Some(V::Array(items)) => items.get(i).and_then(|c| match &c.v {
            V::Table(t) => get(t, name).or(Some(c)),
            _ => Some(c),
        }),
        _ => None,
    };
    SimError::InvalidValue {
        file: node
            .and_then(|n| n.origin.as_ref())
            .map_or(s.file, |o| &o.file)
            .to_path_buf(),
        line: node.and_then(Node::line),
        key: join(&key, name),
        message,
    }
}

/// Opens sub-table `name` of `[effects]` and its random stream.
fn section<'a>(
    file: &'a Path,
    top: &Table,
    seed: u64,
    name: &'static str,
) -> Result<(Section<'a>, ChaCha8Rng), SimError> {
    Ok((
        Section::new(file, top, name)?,
        section_rng(seed, &join("effects", name)),
    ))
}
