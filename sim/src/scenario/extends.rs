//! `extends = "setup-i.toml"`: a scenario file built on another one
//! (`docs/scenario.md` "Extending a scenario"). The path is relative to the
//! extending file's directory. The base is loaded the same way (it may
//! extend a file of its own), then the extending file's tables are merged
//! over it key by key ([`super::tree::merge`]): tables merge, scalars,
//! arrays and distributions replace. Errors in a base file name that file
//! and its line; a chain that comes back to a file it passed is an error
//! naming the chain.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::tree::{self, Node, Table, V};
use crate::error::SimError;

/// The key naming the base file.
const KEY: &str = "extends";

/// Parses `text` (the contents of `file`) and merges it over the files it
/// extends; the result holds no `extends` key.
pub(super) fn load(text: &str, file: &Path) -> Result<Table, SimError> {
    let mut chain = vec![identity(file)];
    load_chained(text, file, &mut chain)
}

/// A file's identity for cycle detection (its canonical path where it
/// exists).
fn identity(file: &Path) -> PathBuf {
    std::fs::canonicalize(file).unwrap_or_else(|_| file.to_path_buf())
}

fn load_chained(text: &str, file: &Path, chain: &mut Vec<PathBuf>) -> Result<Table, SimError> {
    let shared: Arc<Path> = Arc::from(file);
    let mut table = tree::parse(text, &shared)?;
    let Some(node) = tree::take(&mut table, KEY) else {
        return Ok(table);
    };
    let V::Str(rel) = &node.v else {
        return Err(tree::wrong_type(
            file,
            KEY,
            &node,
            "a path (string) relative to this file",
        ));
    };
    let base = file.parent().unwrap_or(Path::new("")).join(rel);
    let id = identity(&base);
    if chain.contains(&id) {
        let names: Vec<String> = chain
            .iter()
            .chain(std::iter::once(&id))
            .map(|p| p.display().to_string())
            .collect();
        return Err(invalid(
            file,
            &node,
            format!("forms a cycle: {}", names.join(" extends ")),
        ));
    }
    let base_text = std::fs::read_to_string(&base)
        .map_err(|e| invalid(file, &node, format!("cannot read {}: {e}", base.display())))?;
    chain.push(id);
    let mut merged = load_chained(&base_text, &base, chain)?;
    chain.pop();
    tree::merge(&mut merged, table);
    Ok(merged)
}

fn invalid(file: &Path, node: &Node, message: String) -> SimError {
    SimError::InvalidValue {
        file: file.to_path_buf(),
        line: node.line(),
        key: KEY.into(),
        message,
    }
}
