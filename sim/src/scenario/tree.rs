//! The scenario document as a tree of values that remember where they were
//! written (file and 1-based line), built from `toml`'s spanned parse
//! ([`DeTable`]). `extends` merges such trees and `[sweep]` sets values in
//! them before the schema ([`super::schema`]) reads them, so every error
//! still names the file and line the value came from.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use toml::de::{DeTable, DeValue};

use crate::error::SimError;

/// Where a value was written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Origin {
    /// The scenario file.
    pub file: Arc<Path>,
    /// 1-based line (of the key for table entries, of the element in
    /// arrays).
    pub line: usize,
}

/// A value and where it was written.
#[derive(Debug, Clone)]
pub(super) struct Node {
    pub v: V,
    pub origin: Option<Origin>,
}

/// A TOML value.
#[derive(Debug, Clone)]
pub(super) enum V {
    Int(i64),
    Float(f64),
    Str(String),
    Bool(bool),
    Array(Vec<Node>),
    Table(Table),
    Datetime,
}

/// A table's entries in file order.
pub(super) type Table = Vec<(String, Node)>;

impl V {
    /// The type in words, for messages.
    pub fn type_name(&self) -> &'static str {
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

impl Node {
    /// The line it was written on.
    pub fn line(&self) -> Option<usize> {
        self.origin.as_ref().map(|o| o.line)
    }
}

/// Joins a dotted key.
pub(super) fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn line_of(src: &str, offset: usize) -> usize {
    src.as_bytes()[..offset.min(src.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Parses one file's text into a tree; syntax errors name the file and line.
pub(super) fn parse(text: &str, file: &Arc<Path>) -> Result<Table, SimError> {
    let doc = DeTable::parse(text).map_err(|e| SimError::TomlSyntax {
        file: file.to_path_buf(),
        line: e.span().map(|s| line_of(text, s.start)),
        message: e.message().to_string(),
    })?;
    Ok(convert_table(text, file, doc.get_ref()))
}

fn origin(text: &str, file: &Arc<Path>, offset: usize) -> Option<Origin> {
    Some(Origin {
        file: Arc::clone(file),
        line: line_of(text, offset),
    })
}

fn convert(text: &str, file: &Arc<Path>, v: &DeValue<'_>, origin_: Option<Origin>) -> Node {
    let v = match v {
        DeValue::String(s) => V::Str(s.to_string()),
        DeValue::Integer(i) => {
            let digits: String = i.as_str().chars().filter(|&c| c != '_').collect();
            match i64::from_str_radix(&digits, i.radix()) {
                Ok(n) => V::Int(n),
                // Out of i64's range: not a usable number (reported as
                // non-finite by the readers).
                Err(_) => V::Float(f64::NAN),
            }
        }
        DeValue::Float(f) => {
            let digits: String = f.as_str().chars().filter(|&c| c != '_').collect();
            V::Float(digits.parse().unwrap_or(f64::NAN))
        }
        DeValue::Boolean(b) => V::Bool(*b),
        DeValue::Datetime(_) => V::Datetime,
        DeValue::Array(a) => V::Array(
            a.iter()
                .map(|e| convert(text, file, e.get_ref(), origin(text, file, e.span().start)))
                .collect(),
        ),
        DeValue::Table(t) => V::Table(convert_table(text, file, t)),
    };
    Node { v, origin: origin_ }
}

fn convert_table(text: &str, file: &Arc<Path>, t: &DeTable<'_>) -> Table {
    t.iter()
        .map(|(k, v)| {
            (
                k.get_ref().to_string(),
                convert(text, file, v.get_ref(), origin(text, file, k.span().start)),
            )
        })
        .collect()
}

/// The entry `key` of a table.
pub(super) fn get<'a>(table: &'a Table, key: &str) -> Option<&'a Node> {
    table.iter().find(|(k, _)| k == key).map(|(_, n)| n)
}

/// Removes and returns the entry `key` of a table.
pub(super) fn take(table: &mut Table, key: &str) -> Option<Node> {
    let i = table.iter().position(|(k, _)| k == key)?;
    Some(table.remove(i).1)
}

/// Sets `path` in a table tree, creating tables on the way (a `[sweep]`
/// cell's assignment).
pub(super) fn set_path(table: &mut Table, path: &[&str], value: Node) {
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
    let i = pos.unwrap_or_else(|| {
        table.push(((*first).to_string(), empty_table(&value)));
        table.len() - 1
    });
    if !matches!(table[i].1.v, V::Table(_)) {
        table[i].1 = empty_table(&value);
    }
    if let V::Table(sub) = &mut table[i].1.v {
        set_path(sub, rest, value);
    }
}

fn empty_table(at: &Node) -> Node {
    Node {
        v: V::Table(Vec::new()),
        origin: at.origin.clone(),
    }
}

/// Names of a distribution's single key (`{ uniform = [a, b] }`, …): such a
/// table is one value, replaced whole by a merge.
const DISTRIBUTION_KEYS: &[&str] = &["uniform", "normal", "choice"];

fn is_section(n: &Node) -> bool {
    match &n.v {
        V::Table(t) => !(t.len() == 1 && DISTRIBUTION_KEYS.contains(&t[0].0.as_str())),
        _ => false,
    }
}

/// Deep-merges `over` onto `base` (`extends`): tables merge key by key;
/// scalars, arrays and distributions replace. A key new to `base` goes
/// after its keys.
pub(super) fn merge(base: &mut Table, over: Table) {
    for (k, n) in over {
        match base.iter_mut().find(|(key, _)| *key == k) {
            Some((_, b)) if is_section(b) && is_section(&n) => {
                if let (V::Table(bt), V::Table(nt)) = (&mut b.v, n.v) {
                    merge(bt, nt);
                }
            }
            Some((_, b)) => *b = n,
            None => base.push((k, n)),
        }
    }
}

/// The value as JSON (the manifest's record of what was written).
pub(super) fn to_json(n: &Node) -> serde_json::Value {
    match &n.v {
        V::Int(i) => (*i).into(),
        V::Float(f) => serde_json::Number::from_f64(*f)
            .map_or(serde_json::Value::Null, serde_json::Value::Number),
        V::Str(s) => s.clone().into(),
        V::Bool(b) => (*b).into(),
        V::Array(a) => a.iter().map(to_json).collect(),
        V::Table(t) => table_json(t),
        V::Datetime => serde_json::Value::Null,
    }
}

/// A table as JSON.
pub(super) fn table_json(t: &Table) -> serde_json::Value {
    t.iter()
        .map(|(k, v)| (k.clone(), to_json(v)))
        .collect::<serde_json::Map<_, _>>()
        .into()
}

/// Where every dotted key of a tree was written.
pub(super) fn collect_origins(prefix: &str, t: &Table, out: &mut BTreeMap<String, Origin>) {
    for (k, n) in t {
        let key = join(prefix, k);
        if let Some(o) = &n.origin {
            out.insert(key.clone(), o.clone());
        }
        if let V::Table(sub) = &n.v {
            collect_origins(&key, sub, out);
        }
    }
}

/// One `[sweep]` key: its dotted path and its values.
pub(super) struct SweepKey {
    pub key: String,
    pub values: Vec<Node>,
}

/// Flattens `[sweep]` (dotted keys or nested tables) into its keys, sorted.
pub(super) fn flatten_sweep(file: &Path, sweep: &Node) -> Result<Vec<SweepKey>, SimError> {
    let V::Table(entries) = &sweep.v else {
        return Err(wrong_type(file, "sweep", sweep, "a table"));
    };
    let mut out = Vec::new();
    for (k, n) in entries {
        flatten_into(file, k, n, &mut out)?;
    }
    out.sort_by(|a, b| a.key.cmp(&b.key));
    Ok(out)
}

fn flatten_into(file: &Path, key: &str, n: &Node, out: &mut Vec<SweepKey>) -> Result<(), SimError> {
    match &n.v {
        V::Table(sub) => {
            for (k, v) in sub {
                flatten_into(file, &join(key, k), v, out)?;
            }
            Ok(())
        }
        V::Array(a) if !a.is_empty() => {
            out.push(SweepKey {
                key: key.to_string(),
                values: a.clone(),
            });
            Ok(())
        }
        _ => Err(wrong_type(
            file,
            &join("sweep", key),
            n,
            "a non-empty array of values",
        )),
    }
}

/// A wrong-type error at `n`, naming the file it was written in (`file`
/// when it has no origin).
pub(super) fn wrong_type(file: &Path, key: &str, n: &Node, expected: &str) -> SimError {
    SimError::WrongType {
        file: n.origin.as_ref().map_or(file, |o| &o.file).to_path_buf(),
        line: n.line(),
        key: key.to_string(),
        expected: expected.into(),
        found: n.v.type_name().into(),
    }
}
