use super::*;
use crate::frame::Measurer;
use crate::image::GrayImage;
use proptest::prelude::*;

/// Writes `text` as `measure.toml` in a temp dir and loads it.
fn load_text(text: &str) -> (tempfile::TempDir, Result<MeasureConfig, MeasureError>) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("measure.toml");
    std::fs::write(&path, text).unwrap();
    let r = MeasureConfig::load(&path);
    (dir, r)
}

/// Values that once passed and then aborted the process (memory
/// allocation failed) or silently disabled a check are refused,
/// naming the file and the key.
#[test]
fn sizes_that_abort_and_nan_are_refused_naming_file_and_key() {
    for (line, key) in [
        ("max_groove_width_frac = 1e12", "max_groove_width_frac"),
        (
            "outline_box_height_px = 4000000000",
            "outline_box_height_px",
        ),
        ("max_depth_mm = nan", "max_depth_mm"),
        ("max_depth_mm = inf", "max_depth_mm"),
        ("twi_recovery_frac = nan", "twi_recovery_frac"),
        ("outline_noise_floor = nan", "outline_noise_floor"),
        (
            "twi_merge_gap_frames = 18446744073709551615",
            "twi_merge_gap_frames",
        ),
    ] {
        let (_dir, r) = load_text(&format!("{line}\n"));
        let e = r.unwrap_err();
        assert!(e.is_bad_input(), "{line}: {e}");
        let msg = e.to_string();
        assert!(
            msg.contains("measure.toml") && msg.contains(key) && msg.contains("expected"),
            "{line}: {msg}"
        );
    }
    // The largest fraction is accepted.
    let (_dir, r) = load_text(&format!("max_groove_width_frac = {MAX_FRAME_FRAC}\n"));
    assert_eq!(r.unwrap().max_groove_width_frac, MAX_FRAME_FRAC);
}

/// A size set in pixels where the key is a fraction is an error that names
/// the file, the key and the fraction key.
#[test]
fn pixel_keys_of_fractions_name_the_fraction_keys() {
    for (old, new) in [
        ("min_groove_depth_px = 4.0", "min_groove_depth_frac"),
        ("min_groove_width_px = 8", "min_groove_width_frac"),
        ("max_groove_width_px = 400", "max_groove_width_frac"),
        ("max_groove_shift_px = 40.0", "max_groove_shift_frac"),
        ("min_curve_px = 40", "min_curve_frac"),
    ] {
        let (_dir, r) = load_text(&format!("median_size = 5\n{old}\n"));
        let e = r.unwrap_err();
        assert!(e.is_bad_input(), "{old}: {e}");
        let msg = e.to_string();
        let key = old.split(' ').next().unwrap();
        assert!(
            msg.contains("measure.toml") && msg.contains(key) && msg.contains(new),
            "{old}: {msg}"
        );
    }
}

/// The frame-relative sizes resolve to the pixels the defaults were
/// chosen with at 1080 rows, and scale with the frame's height.
#[test]
fn groove_sizes_follow_the_frame_height() {
    let config = MeasureConfig::default();
    let hd = config.groove_params(1080);
    assert!((hd.min_depth_px - 4.0).abs() < 0.01, "{}", hd.min_depth_px);
    assert_eq!((hd.min_width_px, hd.max_width_px), (8, 400));
    assert!((hd.min_flank_px - 20.0).abs() < 1e-9);
    assert_eq!(config.min_curve_px(1080), 40);
    let uhd = config.groove_params(2160);
    assert!((uhd.min_depth_px - 2.0 * hd.min_depth_px).abs() < 1e-9);
    assert_eq!((uhd.min_width_px, uhd.max_width_px), (16, 799));
    // The least flank is a count of noisy edge points: absolute.
    assert!((uhd.min_flank_px - 20.0).abs() < 1e-9);
    let sd = config.groove_params(720);
    assert_eq!((sd.min_width_px, sd.max_width_px), (5, 266));
    // The widest groove stays wider than the narrowest on any frame.
    let tiny = config.groove_params(1);
    assert!(tiny.max_width_px > tiny.min_width_px);
}

/// The keys of the configuration with their default values.
fn default_keys() -> Vec<(String, toml::Value)> {
    let toml::Value::Table(t) = toml::Value::try_from(MeasureConfig::default()).unwrap() else {
        panic!("the configuration serialises to a table")
    };
    t.into_iter().collect()
}

/// Every numeric key refuses NaN, infinities, negative and huge
/// values by name (a TOML type error names it too).
#[test]
fn every_numeric_key_refuses_wild_values_by_name() {
    let keys = default_keys();
    assert!(keys.len() > 40, "{}", keys.len());
    for (key, default) in &keys {
        let wild: &[&str] = match default {
            toml::Value::Float(_) => &["nan", "inf", "-inf", "-1.0", "1e300"],
            toml::Value::Integer(_) => &["-1", "4000000000", "1000000000000"],
            _ => continue,
        };
        for v in wild {
            let (_dir, r) = load_text(&format!("{key} = {v}\n"));
            let msg = match r {
                Ok(c) => panic!("{key} = {v} accepted: {c:?}"),
                Err(e) => e.to_string(),
            };
            assert!(msg.contains(key.as_str()), "{key} = {v}: {msg}");
        }
    }
}

/// A 96 × 64 frame: bright road over a dark tire, a 16-column notch.
fn frame() -> GrayImage {
    let (w, h) = (96, 64);
    let mut img = GrayImage::filled(w, h, 40);
    for x in 0..w {
        let edge = if (40..56).contains(&x) { 42 } else { 30 };
        for y in 0..edge {
            img.data_mut()[y * w + x] = 180 + ((x * 7 + y * 3) % 11) as u8;
        }
    }
    img
}

/// One `key = value` line of a fuzzed measure.toml: a real key (or a
/// made-up one) with a value of any type, biased to the ranges'
/// edges.
fn line() -> impl Strategy<Value = String> {
    let keys: Vec<String> = default_keys().into_iter().map(|(k, _)| k).collect();
    let key = prop_oneof![
        9 => proptest::sample::select(keys),
        1 => "[a-z_]{1,12}",
    ];
    let value = prop_oneof![
        (0u64..20).prop_map(|v| v.to_string()),
        (0u64..70_000).prop_map(|v| v.to_string()),
        proptest::sample::select(vec![
            0u64,
            1,
            2,
            16,
            256,
            65_535,
            65_536,
            65_537,
            4_000_000_000,
            1_000_000_000_000,
            u64::MAX >> 1
        ])
        .prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        (-1.0f64..2.0).prop_map(|v| format!("{v:?}")),
        (-10.0f64..1e5).prop_map(|v| format!("{v:?}")),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        proptest::sample::select(vec!["nan", "inf", "-inf", "0.0", "-0.0", "1e308"])
            .prop_map(str::to_owned),
        any::<bool>().prop_map(|b| b.to_string()),
        proptest::sample::select(vec![
            "\"paper\"",
            "\"path\"",
            "\"curves\"",
            "\"none\"",
            "\"gaussian\"",
            "\"full\"",
            "\"line\"",
            "\"parabola\"",
            "\"area\"",
            "\"srgb\"",
            "\"linear\"",
            "\"\"",
            "[]",
            "{}",
        ])
        .prop_map(str::to_owned),
    ];
    (key, value).prop_map(|(k, v)| format!("{k} = {v}"))
}

proptest! {
    #![proptest_config(crate::fuzz::config(48))]

    /// Any measure.toml is an error or a configuration, and any
    /// configuration it gives measures a frame and a short sequence:
    /// no panic, no abort, no allocation sized by a wild value.
    #[test]
    fn fuzz_measure_toml_is_refused_or_measures(lines in proptest::collection::vec(line(), 0..5)) {
        let text = lines.join("\n");
        let (_dir, r) = load_text(&text);
        if let Ok(config) = r {
            let mut m = Measurer::new();
            let img = frame();
            let frames: Vec<_> = (0..5).map(|_| m.measure(&img, &config)).collect();
            let est = crate::sequence::measure_sequence(&frames, &config);
            prop_assert!(est.depth_mm.is_none_or(|d| d.is_finite()));
        }
    }

    /// Arbitrary bytes as measure.toml: an error or a configuration.
    #[test]
    fn fuzz_measure_toml_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("measure.toml");
        std::fs::write(&path, &bytes).unwrap();
        let _ = MeasureConfig::load(&path);
    }
}

/// Findings of the fuzzing above, kept: each configuration measures.
#[test]
fn fuzz_findings_measure() {
    // A least groove width of 0 pixels indexed the first deep column of
    // a run without any (groove.rs), panicking.
    let findings: &[&str] = &["min_groove_width_frac = 0"];
    for text in findings {
        let (_dir, r) = load_text(text);
        let config = r.unwrap();
        let mut m = Measurer::new();
        let frames: Vec<_> = (0..5).map(|_| m.measure(&frame(), &config)).collect();
        let _ = crate::sequence::measure_sequence(&frames, &config);
    }
}

/// A frame-height scale beyond the frame's (outline_scale_rows = 1 on
/// a 64-row frame) keeps the boxes within twice the frame's height.
#[test]
fn scaled_outline_boxes_stay_within_the_frame() {
    let config = MeasureConfig {
        outline_scale_rows: 1,
        outline_box_height_px: MAX_PX,
        ..MeasureConfig::default()
    };
    config.validate().unwrap();
    assert_eq!(config.outline_params(64).box_height_px, 128);
    let _ = Measurer::new().measure(&frame(), &config);
}

/// The second outline pass's sizes are `outline_fine_scale` × the first's
/// (after the frame-height scaling), its rows placed by
/// `outline_fine_subpixel`; 0 turns it off.
#[test]
fn the_fine_outline_pass_scales_the_first() {
    let config = MeasureConfig {
        outline_fine_scale: 0.5,
        ..MeasureConfig::default()
    };
    let (first, fine) = (
        config.outline_params(1080),
        config.outline_fine_params(1080).unwrap(),
    );
    assert_eq!(
        (first.half_width_px, first.box_height_px, first.stride),
        (8, 12, 4)
    );
    assert_eq!(
        (fine.half_width_px, fine.box_height_px, fine.stride),
        (4, 6, 2)
    );
    assert!((fine.jump_cost - 0.5 * first.jump_cost).abs() < 1e-6);
    assert_eq!(fine.jump_cost_per_px, first.jump_cost_per_px);
    let uhd = config.outline_fine_params(2160).unwrap();
    assert_eq!(
        (uhd.half_width_px, uhd.box_height_px, uhd.stride),
        (8, 12, 4)
    );
    // The defaults: half the first pass's sizes, the area estimate.
    let d = MeasureConfig::default();
    assert_eq!(
        d.outline_fine_params(1080),
        config.outline_fine_params(1080)
    );
    assert!(d.groove_params(1080).edge.is_some());
    assert!(d.fine_groove_params(1080).edge.is_some());
    // The paper's reading: Sobel-ridge rows on the first pass only.
    let paper = MeasureConfig::paper();
    assert!(paper.groove_params(1080).edge.is_none());
    assert!(paper.fine_groove_params(1080).edge.is_some());
    let off = MeasureConfig {
        outline_fine_scale: 0.0,
        ..MeasureConfig::default()
    };
    assert_eq!(off.outline_fine_params(1080), None);
    for v in ["1.5", "-0.1"] {
        let (_dir, r) = load_text(&format!("outline_fine_scale = {v}\n"));
        let msg = r.unwrap_err().to_string();
        assert!(
            msg.contains("measure.toml") && msg.contains("outline_fine_scale"),
            "{v}: {msg}"
        );
    }
}

/// `outline_either_path = true` turns the either-sign path on (default off);
/// `outline_texture_radius_px` 0 the texture paths; the radius scales
/// with the frame height like the other outline sizes.
#[test]
fn either_and_texture_paths_follow_their_keys() {
    let d = MeasureConfig::default();
    assert_eq!(d.outline_params(1080).either_margin, None);
    assert_eq!(d.outline_params(1080).texture_radius, None);
    let c = MeasureConfig {
        outline_either_path: true,
        outline_texture_radius_px: 3,
        ..MeasureConfig::default()
    };
    assert_eq!(c.outline_params(1080).either_margin, Some(0.0));
    assert_eq!(c.outline_params(1080).texture_radius, Some(3));
    assert_eq!(c.outline_params(2160).texture_radius, Some(6));
    for text in [
        "outline_either_margin = -0.5\n",
        "outline_texture_radius_px = 100000\n",
    ] {
        let (_dir, r) = load_text(text);
        let msg = r.unwrap_err().to_string();
        let key = text.split(' ').next().unwrap();
        assert!(
            msg.contains("measure.toml") && msg.contains(key),
            "{text}: {msg}"
        );
    }
}
