//! Integration tests of the `tireeye` binary on tiny scenarios: each test
//! gets its own temp dir; failures print the command, its exit code and its
//! output.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests, benches and examples fail loudly"
)]

use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{bin, repo, run};

fn fixture(name: &str) -> PathBuf {
    repo("tests/fixtures").join(name)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn render(scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.arg("render")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra);
    run(c)
}

/// All files under `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, dir: &Path, acc: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, acc);
            } else {
                acc.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut acc = Vec::new();
    walk(dir, dir, &mut acc);
    acc.sort();
    acc
}

/// Two sequence folders are equal: truth files byte for byte, images within
/// a small tolerance (llvmpipe may differ slightly between runs on some
/// CPUs; here it should not, but never compare renders bit for bit).
fn assert_sequences_equal(a: &Path, b: &Path) {
    let fa = files(a);
    assert_eq!(
        fa,
        files(b),
        "file lists differ between {} and {}",
        a.display(),
        b.display()
    );
    for rel in fa {
        let (pa, pb) = (a.join(&rel), b.join(&rel));
        match rel.extension().and_then(|e| e.to_str()) {
            Some("png") => {
                let ia = image::open(&pa).unwrap().to_rgb8();
                let ib = image::open(&pb).unwrap().to_rgb8();
                assert_eq!(ia.dimensions(), ib.dimensions());
                let differing = ia
                    .pixels()
                    .zip(ib.pixels())
                    .filter(|(x, y)| x.0.iter().zip(y.0.iter()).any(|(p, q)| p.abs_diff(*q) > 2));
                let n = differing.count();
                let total = (ia.width() * ia.height()) as usize;
                assert!(
                    n * 1000 <= total,
                    "{}: {n} of {total} pixels differ by more than 2 levels",
                    rel.display()
                );
            }
            _ => assert_eq!(
                std::fs::read(&pa).unwrap(),
                std::fs::read(&pb).unwrap(),
                "{} differs",
                rel.display()
            ),
        }
    }
}

#[test]
fn render_writes_the_dataset_layout_and_a_rerun_skips_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    let o = render(&fixture("tiny.toml"), &out, &[]);
    assert!(o.status.success());
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["sequences"], 2);
    assert!(
        manifest["adapter"].as_str().is_some_and(|a| !a.is_empty()),
        "{manifest}"
    );
    for seq in ["0000", "0001"] {
        let dir = out.join("sequences").join(seq);
        let truth: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("truth.json")).unwrap()).unwrap();
        assert!(
            truth["depth_mm"]
                .as_f64()
                .is_some_and(|d| (d - 6.0).abs() < 1e-9),
            "{truth}"
        );
        let lines = std::fs::read_to_string(dir.join("frames.jsonl")).unwrap();
        assert_eq!(lines.lines().count(), 6);
        // calibration.json: the true K (frames.jsonl) with the error that
        // truth.json records, read the way measure reads it.
        let cal = tireeye_measure::Calibration::load(&dir.join("calibration.json")).unwrap();
        let first: serde_json::Value = serde_json::from_str(lines.lines().next().unwrap()).unwrap();
        let k = |r: usize, c: usize| first["camera"]["K"][r][c].as_f64().unwrap();
        let e = &truth["calibration_error"];
        let err = |key: &str| e[key].as_f64().unwrap_or_else(|| panic!("{truth}"));
        assert!((cal.k[0][0] - k(0, 0) * (1.0 + err("focal_frac"))).abs() < 1e-9);
        assert!((cal.k[1][1] - k(1, 1) * (1.0 + err("focal_frac"))).abs() < 1e-9);
        assert!((cal.k[0][2] - (k(0, 2) + err("cx_px"))).abs() < 1e-9);
        assert!((cal.k[1][2] - (k(1, 2) + err("cy_px"))).abs() < 1e-9);
        assert!(err("focal_frac") != 0.0 && err("cx_px") != 0.0);
        assert_eq!((cal.image_width, cal.image_height), (320, 180));
        assert_eq!(
            cal.tire_size,
            truth["params"]["tire_size"].as_str().unwrap()
        );
        for (i, line) in lines.lines().enumerate() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            assert_eq!(v["index"], i);
            assert!(v["dp_px"].as_f64().is_some_and(|d| d > 0.0), "{v}");
            let img = image::open(dir.join("frames").join(format!("{i:06}.png"))).unwrap();
            assert_eq!((img.width(), img.height()), (320, 180));
        }
    }
    assert!(
        files(&out.join(".partial")).is_empty(),
        "nothing left half-done"
    );
    let again = render(&fixture("tiny.toml"), &out, &[]);
    assert!(again.status.success());
    assert!(
        stderr(&again).contains("rendered 0 sequences"),
        "{}",
        stderr(&again)
    );
    assert!(stderr(&again).contains("skipped 2"), "{}", stderr(&again));
}

/// `tireeye render` as a child process with extra environment variables.
fn spawn_render(scenario: &Path, out: &Path, args: &[&str], env: &[(&str, &str)]) -> Child {
    let mut c = bin();
    c.arg("render")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(args);
    for key in [
        "JOB_COMPLETION_INDEX",
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
    ] {
        c.env_remove(key);
    }
    c.envs(env.iter().copied())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn shards_rendered_at_once_into_one_folder_equal_the_unsharded_run() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let sharded = tmp.path().join("sharded");
    let scenario = tmp.path().join("tiny3.toml");
    let tiny = std::fs::read_to_string(fixture("tiny.toml")).unwrap();
    assert!(tiny.contains("\nsequences = 2\n"));
    std::fs::write(
        &scenario,
        tiny.replace("\nsequences = 2\n", "\nsequences = 3\n"),
    )
    .unwrap();
    let three = ["--sequences", "3"];
    assert!(render(&scenario, &whole, &three).status.success());

    // Three processes at once, each told its shard another way: explicitly,
    // by a Kubernetes Indexed Job's index, by a 1-based Slurm array.
    let children = [
        spawn_render(
            &scenario,
            &sharded,
            &["--sequences", "3", "--shard", "0/3"],
            &[],
        ),
        spawn_render(
            &scenario,
            &sharded,
            &["--sequences", "3", "--shard", "auto/3"],
            &[("JOB_COMPLETION_INDEX", "1")],
        ),
        spawn_render(
            &scenario,
            &sharded,
            &["--sequences", "3", "--shard", "auto"],
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
        ),
    ];
    for child in children {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
    }
    assert_sequences_equal(&whole.join("sequences"), &sharded.join("sequences"));
    assert_eq!(
        std::fs::read(whole.join("manifest.json")).unwrap(),
        std::fs::read(sharded.join("manifest.json")).unwrap(),
        "one manifest, the unsharded run's"
    );
    for (k, held) in [(0, 0), (1, 1), (2, 2)] {
        let record: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(sharded.join(format!("shards/{k}-of-3.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(record["shard"], format!("{k}/3"));
        assert_eq!(record["sequences"], serde_json::json!([held]));
        assert_eq!(record["rendered_sequences"], 1);
    }
    assert!(!sharded.join(".partial/0000").exists());

    // The merged folder scores as the unsharded one does.
    let score = |dataset: &Path, out: &Path| {
        let mut c = bin();
        c.arg("eval")
            .arg(&scenario)
            .arg("--dataset")
            .arg(dataset)
            .arg("--out")
            .arg(out);
        assert!(run(c).status.success());
        std::fs::read_to_string(out.join("samples.csv")).unwrap()
    };
    let merged = score(&sharded, &tmp.path().join("eval-sharded"));
    assert_eq!(merged, score(&whole, &tmp.path().join("eval-whole")));
    assert_eq!(
        merged.lines().count(),
        4,
        "a header and three sequences:\n{merged}"
    );
}

#[test]
fn a_shard_of_another_seed_is_refused_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("d");
    let scenario = fixture("tiny.toml");
    assert!(
        render(&scenario, &out, &["--sequences", "1", "--shard", "0/2"])
            .status
            .success()
    );
    let manifest = std::fs::read(out.join("manifest.json")).unwrap();
    let other = render(
        &scenario,
        &out,
        &["--sequences", "1", "--shard", "1/2", "--seed", "7"],
    );
    assert_eq!(other.status.code(), Some(2), "{}", stderr(&other));
    assert!(
        stderr(&other).contains("manifest.json"),
        "{}",
        stderr(&other)
    );
    assert_eq!(std::fs::read(out.join("manifest.json")).unwrap(), manifest);
    assert!(!out.join("shards/1-of-2.json").exists());
    let no_engine = spawn_render(&scenario, &out, &["--shard", "auto/2"], &[])
        .wait_with_output()
        .unwrap();
    assert_eq!(no_engine.status.code(), Some(2));
    assert!(
        stderr(&no_engine).contains("JOB_COMPLETION_INDEX"),
        "{}",
        stderr(&no_engine)
    );
}

#[test]
fn kill_9_then_rerun_equals_an_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let killed = tmp.path().join("killed");
    let args = ["--sequences", "1"];
    assert!(
        render(&fixture("tiny.toml"), &whole, &args)
            .status
            .success()
    );

    let mut child = bin()
        .arg("render")
        .arg(fixture("tiny.toml"))
        .arg("--out")
        .arg(&killed)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill as soon as the first frame of the sequence is on disk.
    let first = killed.join(".partial/0000/frames/000000.png");
    let deadline = Instant::now() + Duration::from_secs(120);
    while !first.exists() && Instant::now() < deadline {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill(); // SIGKILL on Unix
    let _ = child.wait();

    assert!(
        render(&fixture("tiny.toml"), &killed, &args)
            .status
            .success()
    );
    assert_sequences_equal(&whole.join("sequences"), &killed.join("sequences"));
    assert!(files(&killed.join(".partial")).is_empty());
}

#[test]
fn bad_scenarios_exit_2_naming_file_and_key() {
    let tmp = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(fixture("tiny.toml")).unwrap();
    let cases = [
        (
            "syntax.toml",
            good.replace("seed = 2022", "seed = = 2022"),
            vec!["syntax.toml", "TOML"],
        ),
        (
            "unknown.toml",
            good.replace("seed = 2022", "seed = 2022\ncolour = 3"),
            vec!["unknown.toml", "colour"],
        ),
        (
            "type.toml",
            good.replace("fps = 30.0", "fps = \"fast\""),
            vec!["type.toml", "motion.fps"],
        ),
        (
            "depth.toml",
            good.replace("depth_mm = 6.0", "depth_mm = 9.0"),
            vec!["depth.toml", "depth_mm"],
        ),
        (
            "fov.toml",
            good.replace("hfov_deg = { uniform = [60.0, 70.0] }", "hfov_deg = 180.0"),
            vec!["fov.toml", "hfov_deg"],
        ),
    ];
    for (name, text, needles) in cases {
        assert_ne!(text, good, "{name}: the fixture edit did not apply");
        let path = tmp.path().join(name);
        std::fs::write(&path, text).unwrap();
        let out = tmp.path().join(format!("out-{name}"));
        let o = render(&path, &out, &[]);
        assert_eq!(o.status.code(), Some(2), "{name}");
        let msg = stderr(&o);
        for n in needles {
            assert!(msg.contains(n), "{name}: message lacks {n:?}: {msg}");
        }
        assert!(!msg.contains("panicked"), "{msg}");
        assert!(
            !out.join("sequences").exists(),
            "{name}: nothing written for bad input"
        );
    }
}

#[test]
fn unwritable_output_exits_2() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let o = render(&fixture("tiny.toml"), &file.join("ds"), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("a-file"), "{}", stderr(&o));
}

#[test]
fn export_mesh_writes_an_obj() {
    let tmp = tempfile::tempdir().unwrap();
    let obj = tmp.path().join("tire.obj");
    let mut c = bin();
    c.arg("export-mesh")
        .arg(fixture("tiny.toml"))
        .arg("--out")
        .arg(&obj);
    assert!(run(c).status.success());
    let text = std::fs::read_to_string(&obj).unwrap();
    let vertices = text.lines().filter(|l| l.starts_with("v ")).count();
    let faces = text.lines().filter(|l| l.starts_with("f ")).count();
    assert!(
        vertices > 10_000 && faces > vertices,
        "{vertices} vertices, {faces} faces"
    );
}

fn measure(dir: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.arg("measure").arg(dir).arg("--out").arg(out).args(extra);
    run(c)
}

fn results(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// A dataset of one sequence whose frames are copies of a small grey PNG
/// under the given names.
fn grey_dataset(dir: &Path, names: &[&str]) -> PathBuf {
    let frames = dir.join("sequences/0000/frames");
    std::fs::create_dir_all(&frames).unwrap();
    let img = image::GrayImage::from_fn(32, 24, |x, y| image::Luma([(x * 5 + y * 3) as u8]));
    for name in names {
        img.save(frames.join(name)).unwrap();
    }
    frames
}

#[test]
fn a_stray_frame_numbered_in_the_billions_is_one_gap_entry() {
    let tmp = tempfile::tempdir().unwrap();
    grey_dataset(tmp.path(), &["000000.png", "4000000000.png"]);
    let out = tmp.path().join("results.json");
    // The paper's reading: the drawn dataset has no calibration.json.
    let mut child = bin()
        .arg("measure")
        .arg(tmp.path())
        .arg("--out")
        .arg(&out)
        .arg("--config")
        .arg(repo("measure/paper.toml"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // It used to grow by gigabytes listing every missing index.
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("tireeye measure still running after 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    let r = results(&out);
    let issues = r["file_issues"].as_array().unwrap();
    assert_eq!(issues.len(), 1, "{issues:?}");
    let reason = issues[0]["reason"].as_str().unwrap();
    assert!(reason.contains("000001 to 3999999999"), "{reason}");
    assert_eq!(err.matches("missing frames").count(), 1, "{err}");
}

#[test]
fn bad_measure_toml_values_exit_2_naming_file_and_key_before_measuring() {
    let tmp = tempfile::tempdir().unwrap();
    grey_dataset(tmp.path(), &["000000.png", "000001.png"]);
    for (line, key) in [
        ("max_groove_width_frac = 1e12", "max_groove_width_frac"),
        // A size in pixels where the key is a fraction names that key.
        ("min_groove_depth_px = 4.0", "min_groove_depth_frac"),
        (
            "outline_box_height_px = 4000000000",
            "outline_box_height_px",
        ),
        ("max_depth_mm = nan", "max_depth_mm"),
    ] {
        let config = tmp.path().join("measure.toml");
        std::fs::write(&config, format!("{line}\n")).unwrap();
        let out = tmp.path().join("results.json");
        let o = measure(tmp.path(), &out, &["--config", config.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{line}");
        let msg = stderr(&o);
        assert!(
            msg.contains("measure.toml") && msg.contains(key) && !msg.contains("panicked"),
            "{line}: {msg}"
        );
        assert!(!out.exists(), "{line}: nothing written");
    }
}

#[test]
fn measure_into_a_missing_folder_exits_2_with_one_message() {
    let tmp = tempfile::tempdir().unwrap();
    grey_dataset(tmp.path(), &["000000.png"]);
    let out = tmp.path().join("no/such/folder/results.json");
    let o = measure(tmp.path(), &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    let msg = stderr(&o);
    assert_eq!(msg.matches("error:").count(), 1, "{msg}");
    assert!(
        msg.contains("no/such/folder") && msg.contains("does not exist"),
        "{msg}"
    );
    // Render refuses an unusable output the same way (exit 2).
    let o = measure(tmp.path(), tmp.path(), &[]);
    assert_eq!(o.status.code(), Some(2), "a folder as --out");
}

#[test]
fn one_frame_index_in_two_files_exits_2_naming_both() {
    let tmp = tempfile::tempdir().unwrap();
    let frames = grey_dataset(tmp.path(), &["000000.png", "000001.png"]);
    image::RgbImage::new(32, 24)
        .save(frames.join("000001.jpg"))
        .unwrap();
    let out = tmp.path().join("results.json");
    let paper = repo("measure/paper.toml");
    let o = measure(tmp.path(), &out, &["--config", paper.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let msg = stderr(&o);
    assert!(
        msg.contains("000001.png") && msg.contains("000001.jpg"),
        "{msg}"
    );
    assert!(!out.exists());
}

#[test]
fn bad_gate_and_grid_arguments_exit_2_before_rendering() {
    let tmp = tempfile::tempdir().unwrap();
    let baseline = repo("baselines/ci-report.json");
    let baseline = baseline.to_str().unwrap();
    let missing = tmp.path().join("missing.json");
    let not_json = tmp.path().join("not.json");
    std::fs::write(&not_json, "{").unwrap();
    let cases: [(&str, Vec<&str>, &str); 6] = [
        (
            "eval",
            vec!["--baseline", baseline, "--max-regression-mm", "nan"],
            "--max-regression-mm",
        ),
        (
            "eval",
            vec!["--baseline", baseline, "--max-regression-mm=-1"],
            "--max-regression-mm",
        ),
        (
            "eval",
            vec![
                "--baseline",
                baseline,
                "--max-regression-mm",
                "0.05",
                "--max-change-mm",
                "inf",
            ],
            "--max-change-mm",
        ),
        (
            "eval",
            vec![
                "--baseline",
                missing.to_str().unwrap(),
                "--max-regression-mm",
                "0.05",
            ],
            "missing.json",
        ),
        (
            "eval",
            vec![
                "--baseline",
                not_json.to_str().unwrap(),
                "--max-regression-mm",
                "0.05",
            ],
            "not.json",
        ),
        ("tune", vec!["--median", "4"], "median_size"),
    ];
    for (i, (command, args, needle)) in cases.iter().enumerate() {
        let out = tmp.path().join(format!("out{i}"));
        let mut c = bin();
        c.arg(command)
            .arg(fixture("tiny.toml"))
            .arg("--out")
            .arg(&out)
            .args(args);
        let o = run(c);
        assert_eq!(o.status.code(), Some(2), "{command} {args:?}");
        let msg = stderr(&o);
        assert!(msg.contains(needle), "{command} {args:?}: {msg}");
        assert_eq!(msg.matches("error:").count(), 1, "{msg}");
        assert!(
            !out.join("datasets").exists() && !out.join("dataset").exists(),
            "{command} {args:?}: rendered before refusing"
        );
    }
    // A grid without a cell (every lo >= hi) is refused before rendering too.
    let out = tmp.path().join("grid");
    let mut c = bin();
    c.arg("tune")
        .arg(fixture("tiny.toml"))
        .arg("--out")
        .arg(&out)
        .args(["--intensity-lo", "0.5", "--intensity-hi", "0.1"]);
    let o = run(c);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no cell"), "{}", stderr(&o));
    assert!(!out.join("dataset").exists());
}

/// Bad frames among rendered ones: a truncated PNG, a zero-byte JPEG, a
/// frame of another size and an all-black frame are each reported with
/// their reason, and the sequence is still measured from the others.
#[test]
fn bad_frames_in_a_rendered_sequence_are_reported_and_the_rest_measured() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("ds");
    let o = render(&fixture("ci.toml"), &data, &["--sequences", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let clean = tmp.path().join("clean.json");
    assert_eq!(measure(&data, &clean, &[]).status.code(), Some(0));
    let clean_mm = results(&clean)["sequences"][0]["depth_mm"]
        .as_f64()
        .expect("the clean sequence is estimated");

    let frames = data.join("sequences/0000/frames");
    let png = |i: usize| frames.join(format!("{i:06}.png"));
    let bytes = std::fs::read(png(3)).unwrap();
    std::fs::write(png(3), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::remove_file(png(5)).unwrap();
    std::fs::write(frames.join("000005.jpg"), b"").unwrap();
    let (w, h) = image::image_dimensions(png(7)).unwrap();
    image::RgbImage::new(w / 2, h / 2).save(png(7)).unwrap();
    image::RgbImage::new(w, h).save(png(9)).unwrap();

    let out = tmp.path().join("results.json");
    let o = measure(&data, &out, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let r = results(&out);
    let issues = r["file_issues"].as_array().unwrap();
    let reason_of = |name: &str| {
        issues
            .iter()
            .find(|i| i["path"].as_str().unwrap().ends_with(name))
            .and_then(|i| i["reason"].as_str())
            .unwrap_or_else(|| panic!("{name} not reported: {issues:?}"))
            .to_owned()
    };
    assert!(reason_of("000003.png").contains("decode"), "{issues:?}");
    assert!(reason_of("000005.jpg").contains("empty"), "{issues:?}");
    assert!(
        reason_of("000007.png").contains(&format!("{}×{}", w / 2, h / 2)),
        "{issues:?}"
    );
    assert_eq!(issues.len(), 3, "{issues:?}");
    let s = &r["sequences"][0];
    let indices: Vec<u64> = s["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["index"].as_u64().unwrap())
        .collect();
    assert!(!indices.contains(&3) && !indices.contains(&5) && !indices.contains(&7));
    let black = s["frames"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["index"] == 9)
        .unwrap();
    assert_eq!(black["valid"], false, "{black}");
    assert_eq!(black["reason"], "too_dark", "{black}");
    let mm = s["depth_mm"].as_f64().expect("still estimated");
    assert!(
        (mm - clean_mm).abs() < 0.25,
        "{mm} mm with bad frames, {clean_mm} mm clean"
    );
    // Every problem is warned about on stderr once.
    for name in ["000003.png", "000005.jpg", "000007.png"] {
        assert_eq!(stderr(&o).matches(name).count(), 1, "{}", stderr(&o));
    }
}
