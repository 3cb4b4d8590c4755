//! Scenario files (TOML, DESIGN.md "Scenario file"; the keys, defaults,
//! `extends` and `[sweep]` in `docs/scenario.md`) and their resolution into
//! per-sequence parameters.
//!
//! Loading runs in stages, each in its own module:
//!
//! 1. `tree`: `toml` parses each file into a tree whose values remember
//!    their file and line; `extends` merges a file over the chain of files
//!    it extends.
//! 2. `[sweep]` (`tree::flatten_sweep`) makes a grid of cells, keys in
//!    lexicographic order with the last key varying fastest; each cell sets
//!    its values in a copy of the tree.
//! 3. `schema`: serde reads each cell's tree (`de`, errors mapped by
//!    `error`) into the written parameters (`param`: a value or a
//!    distribution drawn once per sequence).
//! 4. `resolve` (and `draw` for `[effects]`): sequence `i` of cell `c`
//!    (global index `c · sequences + i`) draws its values from its own seed
//!    ([`crate::seed`]) into a [`SequenceParams`] (`params`).
//!
//! The modules depend downward only: `tree`, `param` and `params` on none
//! of them; `error` and `extends` on `tree`; `de` on `error` and `tree`;
//! `schema` on `param`, `params` and `tree`; `draw` on `de`, `error`,
//! `param` and `tree`; `resolve` on `draw`, `params`, `schema` and `tree`.
//! This file ties them together.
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
mod params;
mod resolve;
mod schema;
#[cfg(test)]
mod tests;
mod tree;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use self::param::{Dist, Param, Pick};
pub(crate) use self::params::KMH_TO_MM_PER_S;
pub use self::params::{
    CameraParams, LightParams, MotionMode, MotionParams, RenderParams, SequenceParams,
    SpeedProfile, Surface, SweepCell, TiltDeg,
};
use self::schema::Document;
use self::tree::{Node, Origin, Table};
use crate::error::SimError;
pub use crate::seed::{section_rng, sequence_seed, splitmix64};
use crate::tire::{TireGeometry, TireSpec};

/// Largest wheel advance per frame that still catches a TWI's plateau:
/// DESIGN.md's "≤ 1 km/h at 30 fps" = 9.26 mm per frame; faster gets a
/// warning, not an error (the paper's positive outliers are worth studying).
const MAX_TWI_CAPTURE_MM_PER_FRAME: f64 = KMH_TO_MM_PER_S / 30.0 + 1e-9;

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
            let mm_per_frame = p.motion.speed_kmh * KMH_TO_MM_PER_S / p.motion.fps;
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
        let p = resolve::resolve(
            &cell.doc,
            cell.effects.as_ref(),
            &cell.info,
            (&self.file, &self.name),
            (index, seed),
            &err,
        )?;
        let spec = TireSpec::parse(&p.tire_size).map_err(|e| err("tire.size", e.to_string()))?;
        TireGeometry::new(spec, p.tread.clone()).map_err(|e| match e {
            SimError::Geometry { key, message } => err(&key, message),
            other => other,
        })?;
        Ok(p)
    }
}
