//! Re-runs the sequence stage on a `results.json` from `tireeye measure`
//! with another (or the current) sequence logic, without measuring the
//! frames again: `resequence results.json [measure.toml] > new.json`.
//! Prints one JSON line per sequence (`id`, `depth_mm`, `reason`,
//! `passes`, `off_track_frames`; frame positions, which are the frame
//! indices when the numbering has no gaps). For tuning the TWI logic
//! against rendered data; reads no truth.

#![allow(clippy::unwrap_used)] // reason: diagnostic tool, a panic is a failed run

use std::path::Path;
use tireeye_measure::{FrameMeasurement, MeasureConfig, Results, measure_sequence};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).unwrap();
    let results: Results = serde_json::from_str(&text).unwrap();
    let cfg = match args.get(2) {
        Some(p) => MeasureConfig::load(Path::new(p)).unwrap(),
        None => MeasureConfig::default(),
    };
    for s in &results.sequences {
        let fm: Vec<FrameMeasurement> = s.frames.iter().map(|f| f.measurement.clone()).collect();
        let est = measure_sequence(&fm, &cfg);
        let line = serde_json::json!({
            "id": s.id,
            "depth_mm": est.depth_mm,
            "reason": est.reason,
            "passes": est.passes,
            "off_track_frames": est.off_track_frames,
            "switched_frames": est.switched_frames,
        });
        println!("{line}");
    }
}
