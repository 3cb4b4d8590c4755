//! The adaptive threshold search against a brute-force scan of all thresholds.

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

mod common;
use common::synth::Scene;
use tireeye_measure::adaptive::{STEPS_PER_UNIT, SearchParams, search};
use tireeye_measure::blur::gaussian_blur;
use tireeye_measure::canny::{Hysteresis, sobel, suppress};
use tireeye_measure::median::median5;

#[test]
fn search_finds_a_threshold_in_range_exactly_when_one_exists() {
    let scenes = [
        Scene {
            width: 160,
            height: 120,
            tread_y: 50.2,
            depth_px: 30.0,
            groove_x: 80.0,
            groove_w: 40.0,
            ..Scene::basic()
        },
        Scene {
            width: 160,
            height: 120,
            tread_y: 50.2,
            depth_px: 30.0,
            groove_x: 80.0,
            groove_w: 40.0,
            texture_amp: 40.0,
            ..Scene::basic()
        },
        Scene {
            width: 160,
            height: 120,
            tread_y: 50.2,
            depth_px: 30.0,
            groove_x: 80.0,
            groove_w: 40.0,
            tire_luma: 100.0,
            road_luma: 110.0,
            noise_sigma: 4.0,
            ..Scene::basic()
        },
    ];
    for (k, scene) in scenes.iter().enumerate() {
        let img = gaussian_blur(&median5(&scene.draw()), 1.4);
        let g = sobel(&img);
        let s = suppress(&g);
        let n = (img.width() * img.height()) as f64;
        let mut hy = Hysteresis::default();
        // Brute force over the whole grid, from high to low: intensity never decreases.
        let mut prev = 0usize;
        let mut curve = Vec::new();
        for t in (STEPS_PER_UNIT..=400 * STEPS_PER_UNIT).rev() {
            let tv = t as f64 / STEPS_PER_UNIT as f64;
            let c = hy.run(&g, &s, 0.5 * tv, tv);
            assert!(c >= prev, "scene {k}: intensity not monotone at T {tv}");
            prev = c;
            curve.push((tv, c));
        }
        for (lo, hi) in [(0.005, 0.02), (0.02, 0.05), (0.05, 0.06), (0.3, 0.4)] {
            let exists = curve
                .iter()
                .any(|&(_, c)| c as f64 >= (lo * n).ceil() && c as f64 <= (hi * n).floor());
            let p = SearchParams {
                lo,
                hi,
                ratio: 0.5,
                max_tries: 32,
            };
            let r = search(&g, &s, p, &mut hy);
            assert_eq!(r.in_range, exists, "scene {k} range [{lo}, {hi}]: {r:?}");
            // The edge map left behind is the chosen thresholds'.
            let again = hy.edges.len();
            assert_eq!(again as f64 / n, r.edge_intensity);
            if r.in_range {
                assert!(r.edge_intensity >= lo && r.edge_intensity <= hi);
                assert!(r.tries <= 12, "scene {k}: {} tries", r.tries);
            }
            eprintln!("scene {k} [{lo}, {hi}]: exists {exists}, {r:?}");
        }
    }
}
