//! Integration tests of `tireeye eval` and `tireeye tune` on small scenarios:
//! the report files, bad input (exit 2, no report.json), the regression gate
//! against the committed baseline (and a doctored one: exit 1), and the
//! tuned measure.toml read back by `tireeye measure --config`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests, benches and examples fail loudly"
)]

use std::path::Path;
use std::process::Output;

mod common;
use common::{bin, repo, run};

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn eval(scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.arg("eval")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra);
    run(c)
}

fn render(scenario: &Path, out: &Path) {
    let mut c = bin();
    c.arg("render").arg(scenario).arg("--out").arg(out);
    assert_eq!(run(c).status.code(), Some(0));
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn eval_writes_the_report_with_coverage_beside_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("eval");
    let r = eval(&repo("tests/fixtures/tiny.toml"), &out, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    for f in ["report.json", "report.md", "report.html", "samples.csv"] {
        let p = out.join(f);
        assert!(
            std::fs::metadata(&p).unwrap().len() > 0,
            "{f} missing or empty"
        );
    }
    let plots: Vec<_> = std::fs::read_dir(out.join("plots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .collect();
    assert!(!plots.is_empty(), "no plots");
    // The dataset was rendered under OUT/datasets/<name>.
    assert!(
        out.join("datasets/tiny/sequences/0001/truth.json")
            .is_file()
    );
    let report = json(&out.join("report.json"));
    let s = &report["scenarios"][0];
    assert_eq!(s["name"], "tiny");
    assert_eq!(s["sequences"], 2);
    // Coverage is a number whenever there are sequences, estimates or not.
    let coverage = s["coverage"].as_f64().expect("coverage is a number");
    assert!((0.0..=1.0).contains(&coverage));
    assert!(s["frame"]["coverage"].as_f64().is_some());
    assert!(s["timing"]["measure_fps"].as_f64().unwrap() > 0.0);
    assert!(s["timing"]["render_fps"].as_f64().unwrap() > 0.0);
    assert_eq!(s["timing"]["frames_measured"], 12);
    // One samples.csv row per sequence, with its seed.
    let csv = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(csv.lines().next().unwrap().contains("seed"));
    // The summary table is printed with the scenario and its coverage.
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        stdout.contains("tiny") && stdout.contains("coverage"),
        "{stdout}"
    );
}

#[test]
fn bad_datasets_exit_2_without_a_report() {
    let tmp = tempfile::tempdir().unwrap();
    let tiny = repo("tests/fixtures/tiny.toml");
    let data = tmp.path().join("data");
    render(&tiny, &data);

    // A scenario that does not load.
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, "[camera]\nnope = 1\n").unwrap();
    let out = tmp.path().join("e0");
    let r = eval(&bad, &out, &[]);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(text(&r).contains("nope"), "{}", text(&r));
    assert!(!out.join("report.json").exists());

    // The dataset of another scenario.
    let out = tmp.path().join("e1");
    let r = eval(
        &repo("tests/fixtures/ci.toml"),
        &out,
        &["--dataset", data.to_str().unwrap()],
    );
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(text(&r).contains("another scenario"), "{}", text(&r));
    assert!(!out.join("report.json").exists());

    // A truth file that does not match its frames: drop a frames.jsonl line.
    let broken = tmp.path().join("broken");
    copy_dir(&data, &broken);
    let fj = broken.join("sequences/0001/frames.jsonl");
    let lines: Vec<String> = std::fs::read_to_string(&fj)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect();
    std::fs::write(&fj, lines[..lines.len() - 1].join("\n") + "\n").unwrap();
    let out = tmp.path().join("e2");
    let r = eval(&tiny, &out, &["--dataset", broken.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(
        text(&r).contains("frames.jsonl") && text(&r).contains("does not match"),
        "{}",
        text(&r)
    );
    assert!(!out.join("report.json").exists());

    // A missing frame image.
    let holed = tmp.path().join("holed");
    copy_dir(&data, &holed);
    std::fs::remove_file(holed.join("sequences/0000/frames/000002.png")).unwrap();
    // An earlier, complete report in OUT must not survive a failed run.
    let out = tmp.path().join("e3");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("report.json"), "{}").unwrap();
    let r = eval(&tiny, &out, &["--dataset", holed.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(text(&r).contains("000002"), "{}", text(&r));
    assert!(!out.join("report.json").exists());
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

#[test]
fn ci_scenario_passes_the_gate_against_the_committed_baseline_and_fails_a_doctored_one() {
    let tmp = tempfile::tempdir().unwrap();
    let baseline = repo("baselines/ci-report.json");
    let out = tmp.path().join("eval");
    let r = eval(
        &repo("tests/fixtures/ci.toml"),
        &out,
        &[
            "--baseline",
            baseline.to_str().unwrap(),
            "--max-regression-mm",
            "0.05",
        ],
    );
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    assert!(text(&r).contains("regression gate PASSED"), "{}", text(&r));

    // A baseline whose MAE is 0.5 mm lower than this run's: the gate fails,
    // naming the scenario and both figures.
    let mut doctored = json(&baseline);
    let s = &mut doctored["scenarios"][0];
    let mae = json(&out.join("report.json"))["scenarios"][0]["mae_mm"]
        .as_f64()
        .expect("the CI scenario estimates");
    s["mae_mm"] = serde_json::json!((mae - 0.5).max(0.0));
    let low = (mae - 0.5).max(0.0);
    let doctored_path = tmp.path().join("doctored.json");
    std::fs::write(&doctored_path, doctored.to_string()).unwrap();
    let data = out.join("datasets/ci");
    let r = eval(
        &repo("tests/fixtures/ci.toml"),
        &tmp.path().join("eval2"),
        &[
            "--dataset",
            data.to_str().unwrap(),
            "--baseline",
            doctored_path.to_str().unwrap(),
            "--max-regression-mm",
            "0.05",
        ],
    );
    assert_eq!(r.status.code(), Some(1), "{}", text(&r));
    let t = text(&r);
    assert!(
        t.contains("ci: MAE rose from")
            && t.contains(&format!("{low:.4} mm"))
            && t.contains(&format!("{mae:.4} mm")),
        "{t}"
    );
    one_sequence_moving_by_0_02_mm_fails_the_gate_and_0_005_mm_passes(tmp.path(), &data);
}

/// The committed baseline with sequence 1's estimate moved by `delta_mm`:
/// the gate on `data` (the CI scenario's rendered dataset) against it
/// fails beyond the tolerance (0.01 mm) with a table of what moved, and
/// passes within it.
fn one_sequence_moving_by_0_02_mm_fails_the_gate_and_0_005_mm_passes(tmp: &Path, data: &Path) {
    let baseline = json(&repo("baselines/ci-report.json"));
    assert!(
        baseline["scenarios"][0]["per_sequence"]
            .as_array()
            .is_some_and(|s| s.len() == 3),
        "the committed baseline has per-sequence estimates"
    );
    let gate = |delta_mm: f64, extra: &[&str]| {
        let mut doctored = baseline.clone();
        let e = &mut doctored["scenarios"][0]["per_sequence"][1]["estimate_mm"];
        *e = serde_json::json!(e.as_f64().expect("sequence 1 is estimated") - delta_mm);
        let path = tmp.join(format!("baseline-{delta_mm}.json"));
        std::fs::write(&path, doctored.to_string()).unwrap();
        let mut args = vec![
            "--dataset",
            data.to_str().unwrap(),
            "--baseline",
            path.to_str().unwrap(),
            "--max-regression-mm",
            "0.05",
        ];
        args.extend_from_slice(extra);
        eval(
            &repo("tests/fixtures/ci.toml"),
            &tmp.join(format!("eval-{delta_mm}")),
            &args,
        )
    };
    let r = gate(0.02, &[]);
    assert_eq!(r.status.code(), Some(1), "{}", text(&r));
    let t = text(&r);
    assert!(
        t.contains("regression gate FAILED")
            && t.contains("ci sequence 1: estimate moved")
            && t.contains("+0.0200")
            && t.contains("FAIL"),
        "{t}"
    );
    let r = gate(0.005, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    assert!(text(&r).contains("within tolerance"), "{}", text(&r));
    // --max-change-mm widens the tolerance.
    let r = gate(0.02, &["--max-change-mm", "0.03"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
}

#[test]
fn tune_writes_a_measure_toml_that_measure_accepts() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    render(&repo("tests/fixtures/ci.toml"), &data);
    let out = tmp.path().join("tune");
    let mut c = bin();
    c.arg("tune")
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .args(["--intensity-lo", "0.003,0.005"])
        .args(["--intensity-hi", "0.02"])
        .args(["--median", "5"]);
    let r = run(c);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    assert!(out.join("tune.csv").is_file() && out.join("tune.md").is_file());
    assert!(out.join("plots/tune-median-5.svg").is_file());
    let toml_path = out.join("measure.toml");
    let toml_text = std::fs::read_to_string(&toml_path).unwrap();
    assert!(
        toml_text.contains("intensity_lo") && toml_text.contains("median_size = 5"),
        "{toml_text}"
    );
    // The default traced outline ignores the intensity range: the grid is
    // the paper's edge curves, and the report gives the default's figures.
    assert!(toml_text.contains("outline = \"curves\""), "{toml_text}");
    let md = std::fs::read_to_string(out.join("tune.md")).unwrap();
    assert!(
        md.contains("outline = \"curves\"")
            && md.contains("The base configuration measures with `outline = \"path\"`"),
        "{md}"
    );
    let mut c = bin();
    c.arg("measure")
        .arg(&data)
        .arg("--out")
        .arg(tmp.path().join("results.json"))
        .arg("--config")
        .arg(&toml_path);
    let r = run(c);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let results = json(&tmp.path().join("results.json"));
    assert_eq!(results["config"]["intensity_hi"], 0.02);
    assert_eq!(results["config"]["median_size"], 5);
    assert_eq!(results["config"]["outline"], "curves");
}
