//! The committed scenarios load and respect DESIGN.md's figures: the paper's
//! tires and depths, at least 20 sequences per setup, each with a TWI pass
//! inside the sequence and enough frames around it for the method's
//! adjacent-frame reference; sweeps cover DESIGN.md's ranges ("Physical figures").
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests, benches and examples fail loudly"
)]

use std::path::PathBuf;

use tireeye_sim::scenario::Scenario;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn load(rel: &str) -> Scenario {
    Scenario::load(&root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// Frames the method needs on each side of a pass (measure's default
/// `twi_adjacent_frames` is 3) plus the pass itself spanning a few frames.
const MIN_FRAMES_AROUND_PASS: f64 = 5.0;

fn check_setup(rel: &str, size: &str, depth_mm: f64, cam: (f64, f64), speed: (f64, f64)) {
    let s = load(rel);
    assert!(
        s.sequence_count() >= 20,
        "{rel}: {} sequences",
        s.sequence_count()
    );
    for i in 0..s.sequence_count() {
        let p = s.sequence(i).unwrap();
        assert_eq!(p.tire_size, size, "{rel}");
        assert!((p.tread.depth_mm - depth_mm).abs() < 1e-9, "{rel}");
        assert_eq!((p.camera.width, p.camera.height), (1920, 1080), "{rel}");
        assert!(
            (cam.0..=cam.1).contains(&p.camera.height_mm),
            "{rel} seq {i}: camera {}",
            p.camera.height_mm
        );
        assert!(
            (speed.0..=speed.1).contains(&p.motion.speed_kmh),
            "{rel} seq {i}: speed {}",
            p.motion.speed_kmh
        );
        let at = p.motion.twi_pass_at * (p.motion.frames as f64 - 1.0);
        assert!(
            at >= MIN_FRAMES_AROUND_PASS
                && at <= p.motion.frames as f64 - 1.0 - MIN_FRAMES_AROUND_PASS,
            "{rel} seq {i}: TWI pass at frame {at} of {}",
            p.motion.frames
        );
    }
}

#[test]
fn setups_follow_design_table() {
    check_setup(
        "scenarios/setup-i.toml",
        "205/50 R17",
        6.0,
        (120.0, 300.0),
        (0.3, 1.0),
    );
    check_setup(
        "scenarios/setup-ii.toml",
        "225/50 R17",
        3.2,
        (100.0, 250.0),
        (0.5, 2.0),
    );
    check_setup(
        "scenarios/setup-iii.toml",
        "185/60 R14",
        5.0,
        (90.0, 180.0),
        (0.5, 5.0),
    );
}

#[test]
fn setup_ii_draws_every_surface_and_setup_iii_the_sun_range() {
    let s = load("scenarios/setup-ii.toml");
    let surfaces: std::collections::BTreeSet<String> = (0..s.sequence_count())
        .map(|i| format!("{:?}", s.sequence(i).unwrap().surface))
        .collect();
    assert_eq!(surfaces.len(), 4, "{surfaces:?}");
    let s = load("scenarios/setup-iii.toml");
    for i in 0..s.sequence_count() {
        let p = s.sequence(i).unwrap();
        assert!((5.0..=70.0).contains(&p.light.sun_elevation_deg));
        assert!(p.arch);
    }
}

/// (file, swept key, lowest, highest value).
const SWEEPS: [(&str, &str, f64, f64); 6] = [
    ("scenarios/sweeps/depth.toml", "tire.depth_mm", 1.6, 8.0),
    (
        "scenarios/sweeps/sun.toml",
        "light.sun_elevation_deg",
        5.0,
        70.0,
    ),
    ("scenarios/sweeps/sun.toml", "light.sun_intensity", 0.0, 1.0),
    ("scenarios/sweeps/speed.toml", "motion.speed_kmh", 0.3, 5.0),
    (
        "scenarios/sweeps/camera-height.toml",
        "camera.height_mm",
        90.0,
        300.0,
    ),
    // From a telephoto to an ultra-wide lens: the groove about 230 to
    // about 20 px wide at 1920x1080.
    ("scenarios/sweeps/fov.toml", "camera.hfov_deg", 22.0, 130.0),
];

/// The resolution files draw the same sequences (tire, camera height and
/// field of view, motion, light) at 1280x720, 1920x1080 and 3840x2160.
#[test]
fn resolution_files_draw_the_same_sequences_at_three_sizes() {
    let base = load("scenarios/sweeps/resolution.toml");
    for (rel, size) in [
        ("scenarios/sweeps/resolution-720.toml", (1280, 720)),
        ("scenarios/sweeps/resolution.toml", (1920, 1080)),
        ("scenarios/sweeps/resolution-2160.toml", (3840, 2160)),
    ] {
        let s = load(rel);
        assert_eq!(s.sequence_count(), base.sequence_count(), "{rel}");
        for i in 0..s.sequence_count() {
            let (p, q) = (s.sequence(i).unwrap(), base.sequence(i).unwrap());
            assert_eq!((p.camera.width, p.camera.height), size, "{rel}");
            assert_eq!(p.seed, q.seed, "{rel} seq {i}");
            assert_eq!(
                (p.camera.hfov_deg, p.camera.height_mm, p.tread.depth_mm),
                (q.camera.hfov_deg, q.camera.height_mm, q.tread.depth_mm),
                "{rel} seq {i}"
            );
            assert_eq!(
                (p.motion.speed_kmh, p.motion.twi_pass_at),
                (q.motion.speed_kmh, q.motion.twi_pass_at),
                "{rel} seq {i}"
            );
        }
    }
}

#[test]
fn sweeps_cover_their_ranges() {
    for (rel, key, lo, hi) in SWEEPS {
        let s = load(rel);
        let values: Vec<f64> = s
            .cells()
            .iter()
            .filter_map(|c| c.assignments.iter().find(|(k, _)| k == key))
            .filter_map(|(_, v)| v.as_f64())
            .collect();
        assert!(!values.is_empty(), "{rel}: no cell sets {key}");
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(
            (min - lo).abs() < 1e-9 && (max - hi).abs() < 1e-9,
            "{rel}: {key} from {min} to {max}"
        );
        for i in 0..s.sequence_count() {
            s.sequence(i)
                .unwrap_or_else(|e| panic!("{rel} seq {i}: {e}"));
        }
    }
}
