//! Prints the figures quoted in the notes: mesh size and silhouette error of
//! a scenario's tire, truth solve time per frame, and the perspective error of
//! the paper's formula from perfect pixels.
//!
//! `cargo run -p tireeye-sim --release --example tire_figures [SCENARIO]`
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests, benches and examples fail loudly"
)]

use std::path::PathBuf;
use std::time::Instant;

use tireeye_sim::model::SceneModel;
use tireeye_sim::scenario::Scenario;
use tireeye_sim::truth::tangent_estimate_2d;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-i.toml"),
        PathBuf::from,
    );
    let scenario = Scenario::load(&path)?;
    let p = scenario.sequence(0)?;
    let model = SceneModel::new(&p)?;
    let t0 = Instant::now();
    let mesh = model.tire_mesh();
    let mesh_s = t0.elapsed().as_secs_f64();
    println!(
        "mesh: {} vertices, {} triangles, built in {:.3} s; silhouette error {:.5} mm (tolerance 0.005)",
        mesh.positions.len(),
        mesh.indices.len() / 3,
        mesh_s,
        model.geometry().max_silhouette_error_mm()
    );
    let t0 = Instant::now();
    let n = model.frame_count();
    let mut twi_frames = 0;
    for i in 0..n {
        let (_, t) = model.frame(i)?;
        twi_frames += usize::from(t.flags.twi_in_view);
    }
    println!(
        "truth: {:.2} ms per frame over {n} frames ({twi_frames} with a TWI raising the floor line)",
        1e3 * t0.elapsed().as_secs_f64() / n as f64
    );
    println!("2-D tangent geometry, R = 318.4 mm: estimate - depth");
    for (d, h) in [(7.0, 95.0), (6.0, 120.0), (7.0, 300.0)] {
        println!(
            "  {d} mm at {h} mm: {:+.3} mm",
            tangent_estimate_2d(318.4, h, d, 1.6) - d
        );
    }
    println!("perspective error per sequence (3-D solver, this scenario):");
    for i in 0..scenario.sequence_count() {
        let m = SceneModel::new(&scenario.sequence(i)?)?;
        let t = m.sequence_truth()?;
        println!(
            "  seq {i:3}: height {:6.1} mm, dp {:6.2} px, dp_twi {:6.2} px, estimate {:.3} mm, error {:+.3} mm",
            m.params().camera.height_mm,
            t.perspective.dp_px,
            t.perspective.dp_twi_px,
            t.perspective.estimate_mm,
            t.perspective.error_mm
        );
    }
    Ok(())
}
