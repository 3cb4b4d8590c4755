//! Measures a dataset directory and prints one line per frame
//! (`sequence index dp_px tread_y floor_y centre_x width_px`), then the
//! sequence estimates: `measure_dir DIR [measure.toml]`. For diagnosis
//! against rendered data; reads images only.

#![allow(clippy::unwrap_used)] // reason: diagnostic tool, a panic is a failed run

use std::path::Path;
use tireeye_measure::{MeasureConfig, measure_dataset};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = Path::new(args.get(1).map(String::as_str).unwrap_or("."));
    let cfg = match args.get(2) {
        Some(p) => MeasureConfig::load(Path::new(p)).unwrap(),
        None => MeasureConfig::default(),
    };
    let r = measure_dataset(dir, &cfg, false).unwrap();
    println!("{}", serde_json::to_string(&r).unwrap());
}
