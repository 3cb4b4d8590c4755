//! `measure_dataset` on a temp dir of drawn PNGs, one corrupt and one empty
//! file, a frame-number gap, and files that must be ignored; config loading.

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

mod common;
use common::synth::{Scene, save_png};
use tireeye_measure::{MeasureConfig, MeasureError, Results, SequenceReason, measure_dataset};

fn write_sequence(root: &std::path::Path, id: &str, n: usize, twi: usize) -> std::path::PathBuf {
    let frames = root.join("sequences").join(id).join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    for i in 0..n {
        let depth = if i == twi { 45.0 } else { 60.0 };
        let s = Scene {
            depth_px: depth,
            seed: i as u64,
            ..Scene::basic()
        };
        save_png(&s.draw(), &frames.join(format!("{i:06}.png")));
    }
    frames
}

#[test]
fn dataset_with_bad_files_is_measured_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let frames = write_sequence(dir.path(), "0000", 9, 4);
    std::fs::write(frames.join("000009.png"), b"this is not a png").unwrap();
    std::fs::write(frames.join("000010.png"), b"").unwrap();
    std::fs::write(frames.join("notes.txt"), b"ignored").unwrap();
    std::fs::write(
        dir.path().join("sequences/0000/truth.json"),
        b"{\"depth\": 1}",
    )
    .unwrap();
    // Sequence 0001: 3 frames with a gap (index 1 missing) and no TWI.
    let f1 = write_sequence(dir.path(), "0001", 4, 99);
    std::fs::remove_file(f1.join("000001.png")).unwrap();

    let r = measure_dataset(dir.path(), &MeasureConfig::paper(), false).unwrap();
    assert_eq!(r.sequences.len(), 2);
    let s0 = &r.sequences[0];
    assert_eq!(s0.id, "0000");
    assert_eq!(s0.frames.len(), 9);
    assert_eq!(
        s0.frames.iter().map(|f| f.index).collect::<Vec<_>>(),
        (0..9).collect::<Vec<u64>>()
    );
    assert!(s0.frames.iter().all(|f| f.measurement.valid));
    assert_eq!(s0.twi_frames, vec![4]);
    // 1.6 · 60 / 15 = 6.4 mm.
    assert!((s0.depth_mm.unwrap() - 6.4).abs() < 0.1, "{s0:?}");
    let s1 = &r.sequences[1];
    assert_eq!(
        s1.frames.iter().map(|f| f.index).collect::<Vec<_>>(),
        vec![0, 2, 3]
    );
    assert_eq!(s1.depth_mm, None);
    assert_eq!(s1.reason, Some(SequenceReason::NoTwi));

    let issue_files: Vec<String> = r
        .file_issues
        .iter()
        .map(|i| i.path.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(
        issue_files.contains(&"000009.png".to_string()),
        "{:?}",
        r.file_issues
    );
    assert!(issue_files.contains(&"000010.png".to_string()));
    assert!(
        issue_files.contains(&"000001".to_string()),
        "{:?}",
        r.file_issues
    );
    assert_eq!(r.file_issues.len(), 3, "{:?}", r.file_issues);
    let empty = r
        .file_issues
        .iter()
        .find(|i| i.path.ends_with("000010.png"))
        .unwrap();
    assert!(empty.reason.contains("empty"), "{}", empty.reason);

    // Round trip through results.json.
    let out = dir.path().join("results.json");
    r.write_atomic(&out).unwrap();
    let back: Results = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(back.file_issues, r.file_issues);
    assert_eq!(back.sequences.len(), 2);
    assert!((back.sequences[0].depth_mm.unwrap() - s0.depth_mm.unwrap()).abs() < 1e-9);
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let f0 = &json["sequences"][0]["frames"][0];
    for key in [
        "index",
        "file",
        "dp_px",
        "low_threshold",
        "high_threshold",
        "tries",
        "edge_intensity",
        "valid",
        "reason",
    ] {
        assert!(f0.get(key).is_some(), "frame key {key} missing: {f0}");
    }
    assert!(json["sequences"][1]["depth_mm"].is_null());
    assert_eq!(json["sequences"][1]["reason"], "no_twi");
}

/// A stray frame numbered in the billions is one gap entry (a range),
/// found without visiting its indices.
#[test]
fn a_huge_gap_is_one_entry_naming_the_range() {
    let dir = tempfile::tempdir().unwrap();
    let frames = write_sequence(dir.path(), "0000", 2, 99);
    std::fs::copy(frames.join("000001.png"), frames.join("4000000000.png")).unwrap();
    let start = std::time::Instant::now();
    let r = measure_dataset(dir.path(), &MeasureConfig::paper(), false).unwrap();
    assert!(start.elapsed().as_secs() < 30, "{:?}", start.elapsed());
    assert_eq!(r.file_issues.len(), 1, "{:?}", r.file_issues);
    let gap = &r.file_issues[0];
    assert!(gap.path.ends_with("000002"), "{:?}", gap.path);
    assert!(
        gap.reason.contains("000002 to 3999999999") && gap.reason.contains("3999999998 frames"),
        "{}",
        gap.reason
    );
    assert_eq!(r.sequences[0].frames.len(), 3);
}

/// `000001.png` and `000001.jpg` (or `1.png`): which one is frame 1 is
/// unknowable, so the dataset is refused naming both.
#[test]
fn two_files_with_one_index_are_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let frames = write_sequence(dir.path(), "0000", 3, 99);
    std::fs::copy(frames.join("000001.png"), frames.join("000001.jpg")).unwrap();
    let e = measure_dataset(dir.path(), &MeasureConfig::paper(), false).unwrap_err();
    assert!(e.is_bad_input());
    let msg = e.to_string();
    assert!(
        msg.contains("000001.jpg") && msg.contains("000001.png"),
        "{msg}"
    );
    std::fs::remove_file(frames.join("000001.jpg")).unwrap();
    std::fs::copy(frames.join("000001.png"), frames.join("1.png")).unwrap();
    let msg = measure_dataset(dir.path(), &MeasureConfig::paper(), false)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("1.png") && msg.contains("000001.png"), "{msg}");
}

/// A frame of another size than the sequence's others is reported, not
/// measured with them; an all-black frame is measured and invalid.
#[test]
fn a_frame_of_another_size_is_reported_and_a_black_one_is_invalid() {
    let dir = tempfile::tempdir().unwrap();
    let frames = write_sequence(dir.path(), "0000", 9, 4);
    let small = Scene {
        width: 64,
        height: 48,
        ..Scene::basic()
    };
    save_png(&small.draw(), &frames.join("000007.png"));
    let basic = Scene::basic();
    let black = tireeye_measure::GrayImage::filled(basic.width, basic.height, 0);
    save_png(&black, &frames.join("000008.png"));
    let r = measure_dataset(dir.path(), &MeasureConfig::paper(), false).unwrap();
    assert_eq!(r.file_issues.len(), 1, "{:?}", r.file_issues);
    let issue = &r.file_issues[0];
    assert!(issue.path.ends_with("000007.png"), "{issue:?}");
    assert!(
        issue.reason.contains("64×48") && issue.reason.contains("other frames"),
        "{}",
        issue.reason
    );
    let s = &r.sequences[0];
    assert!(s.frames.iter().all(|f| f.index != 7));
    let black = s.frames.iter().find(|f| f.index == 8).unwrap();
    assert!(!black.measurement.valid, "{black:?}");
    assert!(black.measurement.reason.is_some(), "{black:?}");
    assert!(s.depth_mm.is_some(), "{s:?}");
}

#[test]
fn missing_dir_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let e = measure_dataset(&dir.path().join("nope"), &MeasureConfig::paper(), false).unwrap_err();
    assert!(matches!(e, MeasureError::MissingDir { .. }));
    assert!(e.is_bad_input());
}

#[test]
fn config_loads_and_names_bad_keys() {
    let dir = tempfile::tempdir().unwrap();
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("measure.toml");
    assert_eq!(
        MeasureConfig::load(&shipped).unwrap(),
        MeasureConfig::default()
    );
    // paper.toml names every key in which the paper's reading differs.
    let paper = shipped.with_file_name("paper.toml");
    assert_eq!(MeasureConfig::load(&paper).unwrap(), MeasureConfig::paper());
    assert_ne!(MeasureConfig::paper(), MeasureConfig::default());

    let p = dir.path().join("m.toml");
    std::fs::write(&p, "median_size = 3\nintensity_lo = 0.003\n").unwrap();
    let c = MeasureConfig::load(&p).unwrap();
    assert_eq!(c.median_size, 3);
    assert_eq!(c.intensity_hi, MeasureConfig::default().intensity_hi);

    std::fs::write(&p, "median_sise = 3\n").unwrap();
    let e = MeasureConfig::load(&p).unwrap_err();
    let msg = e.to_string();
    assert!(e.is_bad_input());
    assert!(
        msg.contains("median_sise") && msg.contains("m.toml"),
        "{msg}"
    );

    std::fs::write(&p, "median_size = 4\n").unwrap();
    let msg = MeasureConfig::load(&p).unwrap_err().to_string();
    assert!(msg.contains("median_size"), "{msg}");

    std::fs::write(&p, "method = \"better\"\n").unwrap();
    assert!(MeasureConfig::load(&p).unwrap_err().is_bad_input());
}
