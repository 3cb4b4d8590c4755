//! `method = "exact"` (the default) through the CLI: `tireeye measure`
//! reads each sequence's `calibration.json`, and refuses (exit 2, naming
//! the file and the key) when it is missing or malformed; the paper method
//! (`measure/paper.toml`) needs none.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests, benches and examples fail loudly"
)]

use std::path::Path;
use std::process::Output;

mod common;
use common::{bin, repo, run};

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn measure(dir: &Path, out: &Path, config: Option<&Path>) -> Output {
    let mut c = bin();
    c.arg("measure").arg(dir).arg("--out").arg(out);
    if let Some(config) = config {
        c.arg("--config").arg(config);
    }
    run(c)
}

#[test]
fn exact_reads_calibration_and_refuses_without_it() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("ds");
    let mut c = bin();
    c.arg("render")
        .arg(repo("tests/fixtures/tiny.toml"))
        .arg("--out")
        .arg(&ds);
    assert!(run(c).status.success());
    let results = tmp.path().join("results.json");

    let ok = measure(&ds, &results, None);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&results).unwrap()).unwrap();
    assert_eq!(r["config"]["method"], "exact");
    assert_eq!(r["sequences"].as_array().unwrap().len(), 2);

    // A malformed calibration: exit 2 naming the file and the key.
    let cal = ds.join("sequences/0001/calibration.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&cal).unwrap()).unwrap();
    v["k"][0][0] = serde_json::json!(-1.0);
    std::fs::write(&cal, serde_json::to_vec(&v).unwrap()).unwrap();
    let bad = measure(&ds, &tmp.path().join("bad.json"), None);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("0001") && stderr(&bad).contains("calibration.json"));
    assert!(stderr(&bad).contains("`k`"), "{}", stderr(&bad));
    assert!(
        !tmp.path().join("bad.json").exists(),
        "no results on refusal"
    );

    // A missing one: exit 2 naming the file; the paper method needs none.
    std::fs::remove_file(&cal).unwrap();
    let missing = measure(&ds, &tmp.path().join("missing.json"), None);
    assert_eq!(missing.status.code(), Some(2));
    assert!(
        stderr(&missing).contains("calibration.json"),
        "{}",
        stderr(&missing)
    );
    let paper_json = tmp.path().join("paper.json");
    let paper = measure(&ds, &paper_json, Some(&repo("measure/paper.toml")));
    assert!(paper.status.success(), "{}", stderr(&paper));
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&paper_json).unwrap()).unwrap();
    assert_eq!(r["config"]["method"], "paper");
}
