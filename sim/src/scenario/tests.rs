//! Tests of the scenario loader: the format's keys and defaults, draws,
//! sweeps, `extends`, and errors that name file, line, key and expectation.

#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use super::*;
use crate::effects::{self, EffectsParams};

fn parse(text: &str) -> Result<Scenario, SimError> {
    Scenario::parse(text, Path::new("test.toml"))
}

#[test]
fn setup_i_loads_with_twenty_sequences() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-i.toml");
    let s = Scenario::load(&path).unwrap();
    assert!(s.sequence_count() >= 20);
    for i in 0..s.sequence_count() {
        let p = s.sequence(i).unwrap();
        assert_eq!(p.tire_size, "205/50 R17");
        assert!((p.tread.depth_mm - 6.0).abs() < 1e-12);
        assert!((120.0..=300.0).contains(&p.camera.height_mm));
        assert!((0.3..=1.0).contains(&p.motion.speed_kmh));
        assert!((60.0..=70.0).contains(&p.camera.hfov_deg));
        assert_eq!((p.camera.width, p.camera.height), (1920, 1080));
        assert_eq!(p.motion.mode, MotionMode::TurnInPlace);
        assert_eq!(p.surface, Surface::Floor);
    }
}

#[test]
fn same_seed_same_params_and_sequences_differ() {
    let text = "seed = 7\nsequences = 3\n[camera]\nheight_mm = { uniform = [120, 300] }\n";
    let a = parse(text).unwrap();
    let b = parse(text).unwrap();
    for i in 0..3 {
        assert_eq!(a.sequence(i).unwrap(), b.sequence(i).unwrap());
    }
    assert_ne!(
        a.sequence(0).unwrap().camera.height_mm,
        a.sequence(1).unwrap().camera.height_mm
    );
    let mut c = parse(text).unwrap();
    c.set_seed(8).unwrap();
    assert_ne!(
        a.sequence(0).unwrap().camera.height_mm,
        c.sequence(0).unwrap().camera.height_mm
    );
}

#[test]
fn distributions_stay_in_range_and_choice_picks_listed() {
    let text = "sequences = 50\n[tire]\ndepth_mm = { choice = [2.0, 4.0, 7.5] }\n[camera]\nhfov_deg = { normal = [65, 1] }\n";
    let s = parse(text).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for i in 0..50 {
        let p = s.sequence(i).unwrap();
        seen.insert((p.tread.depth_mm * 10.0) as i64);
    }
    assert_eq!(seen.into_iter().collect::<Vec<_>>(), vec![20, 40, 75]);
}

#[test]
fn sweep_is_a_grid() {
    let text = "sequences = 2\n[sweep]\n\"tire.depth_mm\" = [2.0, 4.0, 6.0]\ncamera.height_mm = [120, 300]\n";
    let s = parse(text).unwrap();
    assert_eq!(s.cells().len(), 6);
    assert_eq!(s.sequence_count(), 12);
    // camera.height_mm < tire.depth_mm lexicographically: depth varies fastest.
    let p = s.sequence(2).unwrap();
    assert_eq!(p.cell, 1);
    assert!((p.tread.depth_mm - 4.0).abs() < 1e-12 && (p.camera.height_mm - 120.0).abs() < 1e-12);
    let p = s.sequence(11).unwrap();
    assert!((p.tread.depth_mm - 6.0).abs() < 1e-12 && (p.camera.height_mm - 300.0).abs() < 1e-12);
    assert!(s.cells()[5].label.contains("tire.depth_mm=6.0"));
}

#[test]
fn unknown_key_names_file_key_and_line() {
    let e = parse("[tire]\ndepth_mm = 5\ndepht = 3\n").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SimError::UnknownKey { .. }), "{msg}");
    assert!(
        msg.contains("test.toml:3") && msg.contains("tire.depht"),
        "{msg}"
    );
    let e = parse("[tire.twi]\nsd = 1\n").unwrap_err();
    assert!(e.to_string().contains("tire.twi.sd"), "{e}");
    let e = parse("[sweep]\n\"tire.nope\" = [1, 2]\n").unwrap_err();
    assert!(
        e.to_string().contains("tire.nope") && e.to_string().contains(":2"),
        "{e}"
    );
    let e = parse("[vibration]\nsigma_mm = 0.3\n").unwrap_err();
    assert!(e.to_string().contains("vibration"), "{e}");
}

/// The error that sequence 0 of a scenario with this `[motion]` body gives.
fn bad_motion(motion: &str) -> String {
    parse(&format!("[motion]\n{motion}\n"))
        .and_then(|s| s.sequence(0))
        .unwrap_err()
        .to_string()
}

#[test]
fn trigger_windows_are_checked() {
    let e = bad_motion("frames = 50\ntwi_windows = 6");
    assert!(
        e.contains("motion.twi_windows") && e.contains("50 frames"),
        "{e}"
    );
    let e = bad_motion("frames = 84\ntwi_windows = 7");
    assert!(e.contains("7 windows") && e.contains("6 TWIs"), "{e}");
    let e = bad_motion("frames = 48\ntwi_windows = 2\nprofile = \"stop\"");
    assert!(e.contains("constant"), "{e}");
    let p = parse("[motion]\nframes = 48\ntwi_windows = 2\n")
        .unwrap()
        .sequence(0)
        .unwrap();
    assert_eq!((p.motion.twi_windows, p.motion.window_frames()), (2, 24));
}

#[test]
fn windows_sized_in_tread_hold_that_much_tread_at_any_speed() {
    let windows = |speed: f64| {
        let m = parse(&format!(
            "[motion]\nspeed_kmh = {speed}\ntwi_windows = 6\ntwi_window_mm = 150.0\n"
        ))
        .unwrap()
        .sequence(0)
        .unwrap()
        .motion;
        (m.frames, m.window_frames(), m.travelled_mm(m.duration_s()))
    };
    // 0.3 km/h at 30 fps: 2.78 mm a frame, 54 steps of it cover 150 mm.
    let (frames, per_window, covered) = windows(0.3);
    assert_eq!((frames, per_window), (6 * 55, 55));
    assert!((150.0..150.0 + 2.78).contains(&covered), "{covered}");
    // 1 km/h: 9.26 mm a frame.
    let (frames, per_window, covered) = windows(1.0);
    assert_eq!((frames, per_window), (6 * 18, 18));
    assert!((150.0..150.0 + 9.26).contains(&covered), "{covered}");
    let e = bad_motion("twi_window_mm = 150.0");
    assert!(
        e.contains("motion.twi_window_mm") && e.contains("twi_windows"),
        "{e}"
    );
    let e = bad_motion("twi_windows = 6\ntwi_window_mm = -1.0");
    assert!(
        e.contains("motion.twi_window_mm") && e.contains("-1"),
        "{e}"
    );
}

#[test]
fn a_manifest_names_twi_window_mm_only_where_it_is_set() {
    // Datasets rendered before the key existed still resume: their
    // manifest's scenario is the one an unset key resolves to.
    let json = |motion: &str| {
        parse(&format!("[motion]\n{motion}\n"))
            .unwrap()
            .resolved_json()
            .to_string()
    };
    assert!(!json("twi_windows = 6\nframes = 48").contains("twi_window_mm"));
    assert!(json("twi_windows = 6\ntwi_window_mm = 150.0").contains("twi_window_mm"));
}

#[test]
fn wrong_types_name_the_expected_type() {
    let e = parse("[camera]\nhfov_deg = \"wide\"\n").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SimError::WrongType { .. }));
    assert!(
        msg.contains("camera.hfov_deg") && msg.contains("a number") && msg.contains(":2"),
        "{msg}"
    );
    let e = parse("[camera]\nwidth = 1920.5\n").unwrap_err();
    assert!(e.to_string().contains("an integer"), "{e}");
    let e = parse("[scene]\narch = 1\n").unwrap_err();
    assert!(e.to_string().contains("a boolean"), "{e}");
    let e = parse("[tire]\ndepth_mm = { gauss = [1, 2] }\n").unwrap_err();
    assert!(e.to_string().contains("uniform"), "{e}");
    let e = parse("[scene]\nsurface = \"ice\"\n").unwrap_err();
    assert!(e.to_string().contains("scene.surface"), "{e}");
}

#[test]
fn impossible_values_are_errors() {
    let e = parse("[tire]\ndepth_mm = 9.0\n").unwrap_err();
    assert!(
        matches!(e, SimError::InvalidValue { .. }) && e.to_string().contains("tire.depth_mm"),
        "{e}"
    );
    assert!(e.to_string().contains(":2"), "{e}");
    let e = parse("[tire.grooves]\nwidth_mm = 40\n").unwrap_err();
    assert!(e.to_string().contains("tire.grooves.width_mm"), "{e}");
    let e = parse("[camera]\nhfov_deg = 180\n").unwrap_err();
    assert!(e.to_string().contains("(0, 180)"), "{e}");
    let e = parse("[motion]\nframes = 2\nspeed_kmh = 0.3\n").unwrap_err();
    assert!(e.to_string().contains("motion.frames"), "{e}");
    let e = parse("[tire]\nsize = \"205/50 17\"\n").unwrap_err();
    assert!(e.to_string().contains("205/50 17"), "{e}");
    let e = parse("[tire\n").unwrap_err();
    assert!(matches!(e, SimError::TomlSyntax { .. }), "{e}");
    for e in [
        parse("[tire]\ndepth_mm = 9.0\n").unwrap_err(),
        parse("x = 1").unwrap_err(),
    ] {
        assert!(e.is_bad_input());
    }
}

#[test]
fn uneven_wear_keeps_the_centred_groove_at_depth_mm_and_names_bad_values() {
    let s = parse("[tire]\nwear_gradient_mm = { uniform = [0.5, 1.0] }\n[camera]\ngroove = 2\n")
        .unwrap();
    let p = s.sequence(0).unwrap();
    assert!((0.5..=1.0).contains(&p.tread.wear_gradient_mm));
    assert_eq!(p.tread.wear_reference_y_mm, p.tread.grooves.centres_mm[2]);
    // Off by default; a too-large gradient names file, key and line.
    let p0 = parse("").unwrap().sequence(0).unwrap();
    assert_eq!(p0.tread.wear_gradient_mm, 0.0);
    let e = parse("[tire]\ndepth_mm = 6.0\nwear_gradient_mm = 5.0\n").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SimError::InvalidValue { .. }), "{msg}");
    assert!(
        msg.contains("test.toml") && msg.contains("tire.wear_gradient_mm") && msg.contains(":3"),
        "{msg}"
    );
    let e = parse("[tire]\nwear_gradient_mm = \"lots\"\n").unwrap_err();
    assert!(e.to_string().contains("tire.wear_gradient_mm"), "{e}");
}

#[test]
fn resolved_json_keeps_the_distributions() {
    let s = parse("[camera]\nheight_mm = { uniform = [120, 300] }\n").unwrap();
    let j = s.resolved_json();
    let h = &j["cells"][0]["spec"]["camera"]["height_mm"]["dist"];
    assert_eq!(h["uniform"], serde_json::json!([120.0, 300.0]), "{j}");
    let p = serde_json::to_value(s.sequence(0).unwrap()).unwrap();
    assert!(p["camera"]["height_mm"].as_f64().unwrap() >= 120.0);
}

#[test]
fn fast_motion_warns() {
    let s = parse("[motion]\nspeed_kmh = 3.0\n").unwrap();
    assert_eq!(s.warnings().len(), 1, "{:?}", s.warnings());
    let s = parse("[motion]\nspeed_kmh = 0.8\n").unwrap();
    assert!(s.warnings().is_empty());
}

#[test]
fn twi_heights_drawn_per_twi() {
    let s = parse("[tire.twi]\ndeviation_sd_mm = 0.025\n").unwrap();
    let p = s.sequence(0).unwrap();
    let h: Vec<f64> = p.tread.twi.heights_mm.concat();
    assert_eq!(h.len(), 24);
    assert!(h.iter().all(|x| (x - 1.6).abs() < 0.2));
    assert!(h.windows(2).any(|w| w[0] != w[1]));
    let s = parse("[tire.twi]\ndeviation_sd_mm = 0\n").unwrap();
    assert!(
        s.sequence(0)
            .unwrap()
            .tread
            .twi
            .heights_mm
            .concat()
            .iter()
            .all(|&x| x == 1.6)
    );
}

const EFFECTS: &str = r#"
[motion]
steer_deg = 2.0
profile = "set_off"
profile_at = 0.1
accel_mps2 = 2.0
speed_kmh = 0.8
[effects.vibration]
[[effects.vibration.components]]
name = "engine"
band_lo_hz = 20.0
band_hi_hz = 50.0
dz_rms_mm = { uniform = [0.1, 0.3] }
[effects.noise]
[effects.jpeg]
quality = { uniform = [80, 90] }
[effects.soiling]
spots = 2
film_fraction = 0.05
[effects.stones]
count = { choice = [0, 2] }
"#;

#[test]
fn effects_section_resolves_with_draws_per_sequence() {
    let s = parse(EFFECTS).unwrap();
    let a = s.sequence(0).unwrap();
    assert_eq!(a, s.sequence(0).unwrap());
    let e = &a.effects;
    assert_eq!(e.vibration.components.len(), 1);
    let dz = e.vibration.components[0].dz_rms_mm;
    assert!((0.1..=0.3).contains(&dz), "{dz}");
    assert!(e.develop.noise.enabled && e.develop.jpeg.enabled);
    assert!((80..=90).contains(&e.develop.jpeg.quality));
    assert!(!e.motion_blur.enabled && !e.defocus.enabled);
    assert_eq!(e.soiling.spots, 2);
    assert_eq!(a.motion.steer_deg, 2.0);
    assert_eq!(a.motion.profile, SpeedProfile::SetOff);
    let dzs: Vec<f64> = (0..8)
        .map(|i| s.sequence(i).unwrap().effects.vibration.components[0].dz_rms_mm)
        .collect();
    assert!(dzs.windows(2).any(|w| w[0] != w[1]), "drawn per sequence");
    // Serialisable round trip (truth.json).
    let json = serde_json::to_string(&a).unwrap();
    let back: SequenceParams = serde_json::from_str(&json).unwrap();
    assert_eq!((&back.effects, &back.motion), (&a.effects, &a.motion));
    // No [effects]: everything off.
    let plain = parse("").unwrap().sequence(0).unwrap();
    assert!(plain.effects.sensor_is_identity());
    assert!(plain.effects.vibration.components.is_empty());
}

#[test]
fn shading_resolves_and_bad_values_name_the_key() {
    let s =
        parse("[effects.shading]\nratio = { uniform = [2.0, 4.0] }\nangle_deg = 90.0\n").unwrap();
    let e = s.sequence(0).unwrap().effects;
    assert!(e.shading.enabled && (2.0..=4.0).contains(&e.shading.ratio));
    assert_eq!(e.shading.angle_deg, 90.0);
    assert!(!e.sensor_is_identity());
    let off = parse("[effects.shading]\nenabled = false\n").unwrap();
    assert!(off.sequence(0).unwrap().effects.sensor_is_identity());
    for (text, key) in [
        ("[effects.shading]\nratio = 0.5\n", "effects.shading.ratio"),
        ("[effects.shading]\nangle = 3.0\n", "angle"),
    ] {
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("test.toml"), "{e}");
    }
}

#[test]
fn fill_and_tread_debris_keys_resolve_and_bad_values_name_the_key() {
    let s = parse(
        "[effects.fill]\nstretches = 2\nkind = \"snow\"\nheight_mm = { uniform = [1.0, 2.0] }\n[effects.tread_debris]\ncount = 3\n",
    )
    .unwrap();
    let e = s.sequence(0).unwrap().effects;
    assert_eq!(
        (e.fill.stretches, e.fill.kind),
        (2, effects::dirt::FillKind::Snow)
    );
    assert!((1.0..=2.0).contains(&e.fill.height_mm));
    assert_eq!(e.tread_debris.count, 3);
    let off = parse("").unwrap().sequence(0).unwrap().effects;
    assert_eq!(off.fill.stretches, 0);
    assert_eq!(off.tread_debris.count, 0);
    for (text, key) in [
        (
            "[effects.fill]\nstretches = 1\nkind = \"sand\"\n",
            "effects.fill.kind",
        ),
        (
            "[effects.fill]\nstretches = 1\nramp_mm = 30.0\n",
            "effects.fill.length_min_mm",
        ),
        (
            "[effects.fill]\nstretches = 1\nheight_mm = 12.0\n",
            "effects.fill.height_mm",
        ),
        ("[effects.fill]\ndepth_mm = 1.0\n", "effects.fill.depth_mm"),
        (
            "[effects.tread_debris]\ncount = 2\nsize_max_mm = 0.5\n",
            "effects.tread_debris.size_max_mm",
        ),
    ] {
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("test.toml"), "{text}: {e}");
    }
}

#[test]
fn effects_errors_name_key_line_and_expectation() {
    let e = parse(
        "[effects.noise]
full_well = 6000
",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("test.toml:2") && e.contains("effects.noise.full_well"),
        "{e}"
    );
    let e = parse(
        "[effects.jpeg]
quality = \"high\"
",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("test.toml:2") && e.contains("effects.jpeg.quality"),
        "{e}"
    );
    assert!(e.contains("a number or a distribution"), "{e}");
    let e = parse(
        "[effects.soiling]
film_fraction = 1.5
",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("effects.soiling.film_fraction") && e.contains(":2"),
        "{e}"
    );
    let e = parse(
        "[effects]
smoke = 1
",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("effects.smoke"), "{e}");
    let e = parse(
        "[[effects.vibration.components]]
dz_rms = 1
",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("effects.vibration.components[0].dz_rms"), "{e}");
    let e = parse(
        "[effects.noise]
enabled = 1
",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("a boolean"), "{e}");
}

#[test]
fn twi_tolerance_is_the_effects_mechanism() {
    let s = parse("[tire.twi]\ndeviation_mean_mm = 0.6\ndeviation_sd_mm = 0.025\n").unwrap();
    let p = s.sequence(3).unwrap();
    let want = effects::tolerance::twi_heights(&p.effects.twi_tolerance, 24, p.seed).unwrap();
    assert_eq!(p.tread.twi.heights_mm.concat(), want);
    let mean = want.iter().sum::<f64>() / 24.0;
    assert!((mean - 2.2).abs() < 0.03, "{mean}");
    let e = parse("[tire.twi]\ndeviation_sd_mm = 2.0\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tire.twi.deviation_sd_mm") && e.contains(":2"),
        "{e}"
    );
}

#[test]
fn effect_presets_and_sweeps_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let md = std::fs::read_to_string(root.join("effects-presets.md")).unwrap();
    let blocks: Vec<&str> = md
        .split("```toml")
        .skip(1)
        .map(|b| b.split("```").next().unwrap())
        .collect();
    assert_eq!(blocks.len(), 3);
    let fx: Vec<EffectsParams> = blocks
        .iter()
        .map(|b| parse(b).unwrap().sequence(0).unwrap().effects)
        .collect();
    assert!(fx[0].develop.noise.enabled && fx[0].vibration.components.is_empty());
    assert_eq!(fx[1].develop.jpeg.quality, 90);
    assert_eq!(
        fx[1].vibration,
        effects::vibration::VibrationConfig::setup_ii()
    );
    assert!(fx[2].motion_blur.enabled && fx[2].defocus.enabled && fx[2].soiling.spots == 3);
    let iii = Scenario::load(&root.join("setup-iii.toml")).unwrap();
    let drawn: Vec<EffectsParams> = (0..iii.sequence_count())
        .map(|i| iii.sequence(i).unwrap().effects)
        .collect();
    assert!(
        drawn.iter().any(|e| e.fill.stretches > 0),
        "setup III: no mud"
    );
    assert!(
        drawn.iter().any(|e| e.tread_debris.count > 0),
        "setup III: no debris"
    );
    let effects = [
        "vibration",
        "noise",
        "jpeg",
        "twi",
        "soiling",
        "wear",
        "fill",
        "tread-debris",
        "wet",
        "steer",
        "illuminator",
    ];
    let harsh = [
        "noise",
        "motion-blur",
        "defocus",
        "contrast",
        "roll",
        "gradient",
        "jpeg",
    ];
    let sweeps = (effects.iter().map(|n| (format!("effects-{n}"), 4)))
        .chain(harsh.iter().map(|n| (format!("harsh-{n}"), 3)));
    for (name, least) in sweeps {
        let s = Scenario::load(&root.join(format!("sweeps/{name}.toml"))).unwrap();
        assert!(s.cells().len() >= least, "{name}");
    }
    let iso = Scenario::load(&root.join("sweeps/harsh-noise.toml")).unwrap();
    let last = iso.sequence(iso.sequence_count() - 1).unwrap();
    let pipe = crate::pipeline::SensorPipeline::new(&crate::model::SceneModel::new(&last).unwrap())
        .unwrap();
    assert!(
        (pipe.exposure().iso - 3200.0).abs() < 1.0,
        "{:?}",
        pipe.exposure()
    );
    let lamp = Scenario::load(&root.join("sweeps/effects-illuminator.toml")).unwrap();
    let last = lamp.sequence(lamp.sequence_count() - 1).unwrap();
    assert_eq!(last.light.illuminator, 1.0);
    let s = Scenario::load(&root.join("sweeps/effects-twi.toml")).unwrap();
    let last = s.sequence(s.sequence_count() - 1).unwrap();
    assert_eq!(last.effects.twi_tolerance.mean_offset_mm, 0.6);
    for setup in ["setup-ii", "setup-iii"] {
        let s = Scenario::load(&root.join(format!("{setup}.toml"))).unwrap();
        let w: Vec<f64> = (0..s.sequence_count())
            .map(|i| s.sequence(i).unwrap().tread.wear_gradient_mm)
            .collect();
        assert!(w.iter().any(|&g| g != 0.0), "{setup}: no uneven wear");
    }
}

/// A token that may stand as a TOML value, wild ones among them.
fn token() -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        (0u64..100).prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        (-5.0f64..500.0).prop_map(|v| format!("{v:?}")),
        proptest::sample::select(vec![
            "nan",
            "inf",
            "-inf",
            "0",
            "-1",
            "1e308",
            "4000000000",
            "1000000000000",
            "true",
            "\"\"",
            "\"x\"",
            "[]",
            "[1.0]",
            "[0.0, 0.0, 0.0, 0.0, 0.0]",
            "{ uniform = [5.0, 1.0] }",
            "{ uniform = [1.0, 1e300] }",
            "{ normal = [0.0, -1.0] }",
            "{ normal = [nan, 1.0] }",
            "{ choice = [] }",
            "{ choice = [1, \"a\"] }",
            "{ other = 1 }",
        ])
        .prop_map(str::to_owned),
    ]
}

/// A scenario's text with some lines changed: the value after `=`
/// replaced by a token, the line dropped or doubled.
fn mutated(text: &'static str) -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    let edit = (any::<proptest::sample::Index>(), 0u8..4, token());
    proptest::collection::vec(edit, 1..6).prop_map(move |edits| {
        let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
        for (at, kind, token) in edits {
            if lines.is_empty() {
                break;
            }
            let i = at.index(lines.len());
            match kind {
                0 => {
                    lines.remove(i);
                }
                1 => {
                    let l = lines[i].clone();
                    lines.insert(i, l);
                }
                _ => {
                    if let Some((key, _)) = lines[i].split_once('=') {
                        lines[i] = format!("{key}= {token}");
                    }
                }
            }
        }
        lines.join("\n")
    })
}

/// Parses `text` and draws its first sequences: errors are fine,
/// panics are not.
fn parse_and_draw(text: &str) {
    if let Ok(s) = parse(text) {
        let _ = s.resolved_json();
        for i in 0..s.sequence_count().min(3) {
            let _ = s.sequence(i);
        }
    }
}

proptest::proptest! {
    #![proptest_config(crate::fuzz::config(32))]

    /// The test fixture and setup III (every effect) with changed
    /// lines: an error or a scenario, never a panic.
    #[test]
    fn fuzz_scenario_with_changed_lines(
        text in proptest::prop_oneof![
            mutated(include_str!("../../../tests/fixtures/tiny.toml")),
            mutated(include_str!("../../../scenarios/setup-iii.toml")),
        ]
    ) {
        parse_and_draw(&text);
    }

    /// Scenario text cut short anywhere, and random bytes.
    #[test]
    fn fuzz_scenario_truncated_or_random(
        cut in proptest::prelude::any::<proptest::sample::Index>(),
        bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..200),
    ) {
        let text = include_str!("../../../scenarios/setup-iii.toml");
        let mut end = cut.index(text.len() + 1);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        parse_and_draw(&text[..end]);
        parse_and_draw(&String::from_utf8_lossy(&bytes));
    }
}

/// Writes `files` (name, text) into a fresh directory.
fn dir_with(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

const BASE: &str = "name = \"base\"\nseed = 5\nsequences = 2\n[tire]\ndepth_mm = 4.0\npitch_mm = 30.0\n[camera]\nheight_mm = { uniform = [120, 300] }\n[effects.noise]\nfull_well_e = 6000.0\n";

#[test]
fn extends_merges_tables_key_by_key_and_replaces_values() {
    let dir = dir_with(&[
        ("base.toml", BASE),
        (
            "child.toml",
            "extends = \"base.toml\"\nname = \"child\"\n[tire]\ndepth_mm = 3.0\n[camera]\nheight_mm = { normal = [200, 1] }\n[effects.noise]\nenabled = false\n",
        ),
    ]);
    let s = Scenario::load(&dir.path().join("child.toml")).unwrap();
    assert_eq!(
        (s.name(), s.seed(), s.sequences_per_cell()),
        ("child", 5, 2)
    );
    let p = s.sequence(0).unwrap();
    assert_eq!(p.tread.depth_mm, 3.0);
    assert_eq!(p.tread.pitch_mm, 30.0, "kept from the base");
    // The child's distribution replaces the base's whole.
    let j = s.resolved_json();
    let h = &j["cells"][0]["spec"]["camera"]["height_mm"]["dist"];
    assert_eq!(h, &serde_json::json!({ "normal": [200.0, 1.0] }), "{j}");
    let noise = p.effects.develop.noise;
    assert!(!noise.enabled && noise.full_well_e == 6000.0, "{noise:?}");
    // A child that changes nothing equals its base.
    let same = dir_with(&[("base.toml", BASE), ("c.toml", "extends = \"base.toml\"\n")]);
    let a = Scenario::load(&same.path().join("c.toml")).unwrap();
    let b = Scenario::load(&same.path().join("base.toml")).unwrap();
    assert_eq!(a.sequence(1).unwrap(), b.sequence(1).unwrap());
}

#[test]
fn extends_chains_and_names_the_base_file_in_its_errors() {
    let dir = dir_with(&[
        ("a.toml", "[tire]\ndepth_mm = 4.0\n[motion]\nfps = -1\n"),
        ("b.toml", "extends = \"a.toml\"\n[tire]\npitch_mm = 30.0\n"),
        ("c.toml", "extends = \"b.toml\"\n[tire]\ndepth_mm = 3.0\n"),
        ("bad.toml", "[tire]\n\ndepht = 3\n"),
        ("d.toml", "extends = \"bad.toml\"\n"),
    ]);
    // fps comes from a.toml, two files down the chain.
    let e = Scenario::load(&dir.path().join("c.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("a.toml:4") && msg.contains("motion.fps"),
        "{msg}"
    );
    let e = Scenario::load(&dir.path().join("d.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SimError::UnknownKey { .. }), "{msg}");
    assert!(
        msg.contains("bad.toml:3") && msg.contains("tire.depht"),
        "{msg}"
    );
    let e = parse("extends = \"no-such-file.toml\"\n").unwrap_err();
    assert!(
        e.to_string().contains("test.toml:1") && e.to_string().contains("no-such-file"),
        "{e}"
    );
    let e = parse("extends = 3\n").unwrap_err();
    assert!(matches!(e, SimError::WrongType { .. }), "{e}");
}

#[test]
fn extends_cycles_are_errors_naming_the_chain() {
    let dir = dir_with(&[
        ("x.toml", "extends = \"y.toml\"\n"),
        ("y.toml", "seed = 1\nextends = \"x.toml\"\n"),
        ("self.toml", "extends = \"self.toml\"\n"),
    ]);
    let e = Scenario::load(&dir.path().join("x.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("y.toml:2") && msg.contains("cycle") && msg.contains("x.toml extends"),
        "{msg}"
    );
    let e = Scenario::load(&dir.path().join("self.toml")).unwrap_err();
    assert!(e.to_string().contains("cycle"), "{e}");
}

#[test]
fn sweep_values_over_an_extended_file_keep_their_lines() {
    let dir = dir_with(&[
        ("base.toml", BASE),
        (
            "sweep.toml",
            "extends = \"base.toml\"\n[sweep]\n\"tire.depth_mm\" = [2.0, 9.5]\n",
        ),
    ]);
    let e = Scenario::load(&dir.path().join("sweep.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("sweep.toml:3") && msg.contains("tire.depth_mm"),
        "{msg}"
    );
}
