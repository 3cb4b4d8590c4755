//! Integration tests of `tireeye eval` and `tireeye tune` on small scenarios:
//! the report files, bad input (exit 2, no report.json), the regression gate
//! against the committed baseline (a test split; a doctored one: exit 1; one
//! of another split: exit 2), the tuned measure.toml read back by
//! `tireeye measure --config`; the dev/test split on the tiny scenario:
//! `--split test` renders other sequences into their own folder and
//! records its seed, `--seed S` overrides it, `--dataset` records the
//! manifest's seed, and contradictory flags exit 2 before rendering.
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
    let report = json(&out.join("report.json"));
    let s = &report["scenarios"][0];
    // The dev split by default: the scenario's own seed, rendered under
    // OUT/datasets/<name>-dev-<seed>.
    assert_eq!((&s["split"], &s["seed"]), (&"dev".into(), &2022.into()));
    assert!(
        out.join("datasets/tiny-dev-2022/sequences/0001/truth.json")
            .is_file()
    );
    assert_eq!(s["name"], "tiny");
    assert!(s["gross_errors"].as_u64().is_some());
    assert_eq!(report["gross_error_mm"], 0.5);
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
    // The committed baseline is of the test split.
    let committed = json(&baseline);
    assert_eq!(committed["scenarios"][0]["split"], "test");
    let out = tmp.path().join("eval");
    let r = eval(
        &repo("tests/fixtures/ci.toml"),
        &out,
        &[
            "--split",
            "test",
            "--baseline",
            baseline.to_str().unwrap(),
            "--max-regression-mm",
            "0.05",
        ],
    );
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    assert!(text(&r).contains("regression gate PASSED"), "{}", text(&r));
    let seed = json(&out.join("report.json"))["scenarios"][0]["seed"]
        .as_u64()
        .unwrap();
    assert_eq!(committed["scenarios"][0]["seed"], seed);

    // The dev split against it is refused before anything is rendered.
    let dev = tmp.path().join("dev");
    let r = eval(
        &repo("tests/fixtures/ci.toml"),
        &dev,
        &[
            "--baseline",
            baseline.to_str().unwrap(),
            "--max-regression-mm",
            "0.05",
        ],
    );
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(
        text(&r).contains(&format!("is of the test split, seed {seed}"))
            && text(&r).contains("this run is of the dev split, seed 2022"),
        "{}",
        text(&r)
    );
    assert!(!dev.join("datasets").exists() && !dev.join("report.json").exists());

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
    let data = out.join(format!("datasets/ci-test-{seed}"));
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
fn tune_picks_on_dev_reports_on_test_and_writes_a_measure_toml_that_measure_accepts() {
    let tmp = tempfile::tempdir().unwrap();
    let ci = repo("tests/fixtures/ci.toml");
    let curves = tmp.path().join("curves.toml");
    std::fs::write(&curves, "outline = \"curves\"\n").unwrap();
    // A dataset folder needs a test dataset: refused before measuring.
    let dev = tmp.path().join("dev");
    render(&ci, &dev);
    let out = tmp.path().join("refused");
    let mut c = bin();
    c.arg("tune").arg(&dev).arg("--out").arg(&out);
    let r = run(c);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(text(&r).contains("--test-dataset"), "{}", text(&r));
    // The same dataset as its own test dataset is refused too.
    let mut c = bin();
    c.arg("tune")
        .arg(&dev)
        .arg("--test-dataset")
        .arg(&dev)
        .arg("--out")
        .arg(&out);
    let r = run(c);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(
        text(&r).contains("development dataset's seed 2022"),
        "{}",
        text(&r)
    );
    // The traced outline's grid flags with the curves configuration: exit 2.
    let mut c = bin();
    c.arg("tune")
        .arg(&ci)
        .arg("--config")
        .arg(&curves)
        .args(["--jump-cost", "8"])
        .arg("--out")
        .arg(&out);
    let r = run(c);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(
        text(&r).contains("--jump-cost tunes outline = \"path\""),
        "{}",
        text(&r)
    );
    assert!(!out.join("datasets").exists());

    // The scenario: its dev and test splits are rendered; two cells.
    let out = tmp.path().join("tune");
    let mut c = bin();
    c.arg("tune")
        .arg(&ci)
        .arg("--config")
        .arg(&curves)
        .arg("--out")
        .arg(&out)
        .args(["--intensity-lo", "0.003,0.005"])
        .args(["--intensity-hi", "0.02"])
        .args(["--median", "5"]);
    let r = run(c);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    assert!(out.join("datasets/ci-dev-2022/manifest.json").is_file());
    let test_dirs: Vec<String> = std::fs::read_dir(out.join("datasets"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("ci-test-"))
        .collect();
    assert_eq!(test_dirs.len(), 1, "{test_dirs:?}");
    let test_seed = test_dirs[0].trim_start_matches("ci-test-").to_owned();
    assert_ne!(test_seed, "2022");
    assert!(out.join("plots/tune-median_size-5.svg").is_file());
    let csv = std::fs::read_to_string(out.join("tune.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    // Header, two grid cells and the base on dev, base and winner on test.
    assert_eq!(rows.len(), 6, "{csv}");
    assert_eq!(
        rows.iter()
            .filter(|r| r.starts_with("dev,2022,grid,"))
            .count(),
        2
    );
    assert!(
        rows[4].starts_with(&format!("test,{test_seed},base,5,0.002,0.008,3,")),
        "{csv}"
    );
    assert!(
        rows[5].starts_with(&format!("test,{test_seed},winner,5,")) && rows[5].ends_with(",true")
    );
    let md = std::fs::read_to_string(out.join("tune.md")).unwrap();
    assert!(
        md.contains("`median_size`, `intensity_lo`, `intensity_hi`")
            && md.contains(&format!("| test | {test_seed} | 3 |"))
            && md.contains("development dataset (seed 2022)"),
        "{md}"
    );
    let toml_path = out.join("measure.toml");
    let toml_text = std::fs::read_to_string(&toml_path).unwrap();
    assert!(
        toml_text.contains("intensity_lo")
            && toml_text.contains("median_size = 5")
            && toml_text.contains("outline = \"curves\"")
            && toml_text.contains(&format!("# On test (seed {test_seed})")),
        "{toml_text}"
    );
    let mut c = bin();
    c.arg("measure")
        .arg(&dev)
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

/// `tireeye eval` of the tiny scenario.
fn eval_tiny(out: &Path, extra: &[&str]) -> Output {
    eval(&repo("tests/fixtures/tiny.toml"), out, extra)
}

/// The first scenario of `OUT/report.json`.
fn scenario(out: &Path) -> serde_json::Value {
    json(&out.join("report.json"))["scenarios"][0].clone()
}

fn sequence_seeds(s: &serde_json::Value) -> Vec<u64> {
    s["per_sequence"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| q["seed"].as_u64().unwrap())
        .collect()
}

#[test]
fn the_test_split_renders_other_sequences_into_their_own_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("eval");
    let r = eval_tiny(&out, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let dev = scenario(&out);
    assert_eq!((&dev["split"], &dev["seed"]), (&"dev".into(), &2022.into()));

    // The same OUT: the test split does not reuse the dev frames.
    let r = eval_tiny(&out, &["--split", "test"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let test = scenario(&out);
    let seed = tireeye_eval::split::test_seed(2022);
    assert_ne!(seed, 2022);
    assert_eq!(
        (&test["split"], &test["seed"]),
        (&"test".into(), &seed.into())
    );
    assert!(
        out.join("datasets/tiny-dev-2022/manifest.json").is_file()
            && out
                .join(format!("datasets/tiny-test-{seed}/manifest.json"))
                .is_file()
    );
    let dev_seeds = sequence_seeds(&dev);
    let test_seeds = sequence_seeds(&test);
    assert_eq!((dev_seeds.len(), test_seeds.len()), (2, 2));
    assert!(test_seeds.iter().all(|s| !dev_seeds.contains(s)));
    // Every format names the split and seed.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("| tiny | test | {seed} | 2 |")),
        "{md}"
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains(&format!("<td>test</td><td>{seed}</td>")));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(stdout.contains(&seed.to_string()), "{stdout}");

    // --dataset scores a rendered split as it is and records its seed.
    let reused = tmp.path().join("reused");
    let data = out.join(format!("datasets/tiny-test-{seed}"));
    let r = eval_tiny(&reused, &["--dataset", data.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let s = scenario(&reused);
    assert_eq!((&s["split"], &s["seed"]), (&"test".into(), &seed.into()));
    assert_eq!(sequence_seeds(&s), test_seeds);
    assert!(!reused.join("datasets").exists());
    // A split that is not the dataset's: exit 2, naming both seeds.
    let dev_data = out.join("datasets/tiny-dev-2022");
    let refused = tmp.path().join("refused");
    let r = eval_tiny(
        &refused,
        &["--dataset", dev_data.to_str().unwrap(), "--split", "test"],
    );
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    let t = text(&r);
    assert!(
        t.contains(&format!("--split test asks for seed {seed}"))
            && t.contains("rendered with seed 2022"),
        "{t}"
    );
    assert!(!refused.join("report.json").exists());
}

#[test]
fn seed_overrides_every_scenario_and_contradictions_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("eval");
    let r = eval_tiny(&out, &["--seed", "99", "--sequences", "1"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let s = scenario(&out);
    assert_eq!((&s["split"], &s["seed"]), (&"test".into(), &99.into()));
    assert!(out.join("datasets/tiny-test-99/sequences/0000").is_dir());
    // --seed of the scenario's own seed is its dev split.
    let own = tmp.path().join("own");
    let r = eval_tiny(&own, &["--seed", "2022", "--sequences", "1"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    assert_eq!(scenario(&own)["split"], "dev");

    for (args, needle) in [
        (vec!["--split", "test", "--seed", "5"], "--seed"),
        (vec!["--split", "holdout"], "holdout"),
    ] {
        let bad = tmp.path().join("bad");
        let r = eval_tiny(&bad, &args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", text(&r));
        assert!(text(&r).contains(needle), "{args:?}: {}", text(&r));
        assert!(!bad.join("datasets").exists());
    }
    // --seed beside a dataset of another seed.
    let data = out.join("datasets/tiny-test-99");
    let bad = tmp.path().join("bad-seed");
    let r = eval_tiny(&bad, &["--dataset", data.to_str().unwrap(), "--seed", "98"]);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    assert!(text(&r).contains("rendered with seed 99"), "{}", text(&r));
}
