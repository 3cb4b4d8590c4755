//! The module layering of the crate doc ("Modules and layering"), checked
//! on the source: every `crate::` path in a module's production code (its
//! files less their `#[cfg(test)] mod tests`) names a module of a lower
//! rank, so the module graph has no cycle.

use std::collections::BTreeSet;
use std::path::Path;

/// Each module's rank: a module may use only modules of lower ranks. The
/// layers of the crate doc, with the arrows inside a layer as ranks.
const RANKS: &[(&str, u32)] = &[
    ("error", 0),
    ("image", 1),
    ("blur", 2),
    ("median", 2),
    ("gradient", 2),
    ("curves", 2),
    ("fit", 2),
    ("calibration", 2),
    ("exact", 2),
    ("edge", 2),
    ("smooth", 3),
    ("canny", 3),
    ("adaptive", 4),
    ("outline", 5),
    ("band", 6),
    ("groove", 7),
    ("config", 8),
    ("frame", 9),
    ("sequence", 10),
    ("dataset", 11),
];

/// Modules outside the layering: the dispatch macro (no paths) and the
/// test-only property-test settings.
const UNRANKED: &[&str] = &["simd", "fuzz"];

fn rank(module: &str) -> Option<u32> {
    RANKS.iter().find(|(m, _)| *m == module).map(|&(_, r)| r)
}

/// The source less its unit tests and line comments.
fn production(source: &str) -> String {
    let code = source
        .find("#[cfg(test)]\nmod tests {")
        .map_or(source, |i| &source[..i]);
    code.lines()
        .map(|l| l.find("//").map_or(l, |i| &l[..i]))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules named by `crate::` paths in `code`, including
/// each item of a `crate::{a, b::c}` group.
fn crate_paths(code: &str) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut used = BTreeSet::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level items of the group, up to its closing brace.
            let (mut depth, mut item_start) = (0usize, true);
            for (j, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    c if item_start && !c.is_whitespace() => {
                        used.insert(ident(&group[j..]));
                        item_start = false;
                    }
                    _ => {}
                }
            }
        } else {
            used.insert(ident(rest));
        }
    }
    used.retain(|m| !m.is_empty() && m != "self");
    used
}

/// The production source of each top-level module: `src/m.rs`, or every
/// file under `src/m/` except `tests.rs`.
fn modules(src: &Path) -> Vec<(String, String)> {
    fn files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                files(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs")
                && path.file_name().is_some_and(|n| n != "tests.rs")
            {
                out.push(path);
            }
        }
    }
    let mut all = Vec::new();
    files(src, &mut all);
    all.sort();
    all.iter()
        .filter_map(|path| {
            let rel = path.strip_prefix(src).unwrap();
            let top = rel.iter().next()?.to_str()?.trim_end_matches(".rs");
            (top != "lib" && top != "layers").then(|| {
                let text = std::fs::read_to_string(path).unwrap();
                (top.to_string(), production(&text))
            })
        })
        .collect()
}

#[test]
fn every_module_uses_only_lower_ranks() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut seen = BTreeSet::new();
    let mut wrong = Vec::new();
    for (module, code) in modules(&src) {
        seen.insert(module.clone());
        if UNRANKED.contains(&module.as_str()) {
            continue;
        }
        let Some(own) = rank(&module) else {
            wrong.push(format!("{module}: not in RANKS"));
            continue;
        };
        for used in crate_paths(&code) {
            if used == module {
                continue;
            }
            match rank(&used) {
                Some(r) if r < own => {}
                Some(r) => wrong.push(format!("{module} (rank {own}) uses {used} (rank {r})")),
                None => wrong.push(format!("{module} uses crate::{used}, not a ranked module")),
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // The check read the modules it ranks.
    for (m, _) in RANKS {
        assert!(seen.contains(*m), "{m} in RANKS but not in src/");
    }
}

#[test]
fn crate_paths_reads_groups_and_single_paths() {
    let code = "use crate::{a::X, b::{c, d}, e};\nlet v = crate::f::g(); use crate::self_;";
    let got: Vec<_> = crate_paths(code).into_iter().collect();
    assert_eq!(got, ["a", "b", "e", "f", "self_"]);
    assert_eq!(
        production("use crate::a; // crate::b\n#[cfg(test)]\nmod tests {\nuse crate::c;\n}"),
        "use crate::a; "
    );
}
