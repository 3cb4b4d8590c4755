//! Writes a report of synthetic outcomes (no renderer, no measurement) to
//! see what the report looks like: `cargo run -p tireeye-eval --example
//! demo_report -- OUT`. Also writes PNG copies of two plots and a tuning grid.

#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: a demo; any failure should just stop it

use std::collections::BTreeMap;
use std::path::PathBuf;

use tireeye_eval::plots;
use tireeye_eval::report::{ScenarioRun, Timing, error_groups, write_report};
use tireeye_eval::tune::{TuneCell, TunedParams, score, write_tune};
use tireeye_eval::{FrameOutcome, SequenceOutcome, TWI_NOMINAL_HEIGHT_MM, TwiPass};

/// Deterministic pseudo-noise in [−1, 1].
fn noise(i: u64) -> f64 {
    let x = (i.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
    2.0 * x - 1.0
}

fn outcome(
    scenario: &str,
    cell: Option<String>,
    seq: u32,
    depth: f64,
    spread: f64,
    missing: bool,
    key: u64,
) -> SequenceOutcome {
    let dp_true = 80.0 * depth / 6.0;
    let raise = dp_true * TWI_NOMINAL_HEIGHT_MM / (depth - 0.05 * depth / 6.0);
    let h_true = TWI_NOMINAL_HEIGHT_MM + 0.05 * (1.0 + noise(key + 7));
    let dp_est = dp_true + spread * 4.0 * noise(key + 1);
    let h_est = raise * h_true / TWI_NOMINAL_HEIGHT_MM + spread * 2.0 * noise(key + 2);
    let estimate =
        (!missing).then(|| TWI_NOMINAL_HEIGHT_MM * dp_est / h_est + 0.01 * noise(key + 3));
    SequenceOutcome {
        scenario: scenario.into(),
        cell,
        sequence: seq,
        seed: key,
        params: BTreeMap::from([("depth_mm".into(), depth)]),
        true_depth_mm: depth,
        estimate_mm: estimate,
        paper_estimate_mm: estimate,
        reason: missing.then(|| "no TWI pass found".into()),
        at_legal_limit: estimate.is_some_and(|e| e <= TWI_NOMINAL_HEIGHT_MM),
        twi_heights_true_mm: vec![h_true; 6],
        passes: if missing {
            vec![]
        } else {
            vec![TwiPass {
                dp_frame: 2,
                twi_frame: 9,
                dp_px_est: dp_est,
                h_twi_px_est: h_est,
                dp_px_true: dp_true,
                twi_raise_px_true: raise * h_true / TWI_NOMINAL_HEIGHT_MM,
                twi_height_true_mm: h_true,
                exact: None,
            }]
        },
        frames: (0..30)
            .map(|i| FrameOutcome {
                index: i,
                dp_px_est: Some(dp_true + spread * 3.0 * noise(key * 100 + u64::from(i))),
                dp_px_true: dp_true,
                valid: i % 7 != 0,
                twi_in_view: (8..11).contains(&i),
                dp_px_perceived: None,
                mm_per_px: None,
            })
            .collect(),
    }
}

fn main() {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "demo-report".into()),
    );
    let mut runs = Vec::new();
    for (name, depth, spread, n) in [
        ("setup-i", 6.0, 0.3, 24u32),
        ("setup-ii", 3.2, 0.8, 24),
        ("setup-iii", 5.0, 1.6, 24),
    ] {
        runs.push(ScenarioRun {
            name: name.into(),
            sweep_keys: vec![],
            outcomes: (0..n)
                .map(|s| {
                    outcome(
                        name,
                        None,
                        s,
                        depth,
                        spread,
                        s % 11 == 5,
                        u64::from(s) * 31 + depth as u64,
                    )
                })
                .collect(),
            timing: Timing {
                render_s: 12.0,
                measure_s: 3.0,
                frames_rendered: 30 * n as usize,
                frames_measured: 30 * n as usize,
            },
            split: None,
        });
    }
    let mut sweep = Vec::new();
    for (c, depth) in [1.6, 3.0, 4.5, 6.0, 8.0].into_iter().enumerate() {
        for s in 0..6u32 {
            let seq = c as u32 * 6 + s;
            sweep.push(outcome(
                "sweep-depth",
                Some(format!("depth_mm={depth}")),
                seq,
                depth,
                0.4 + 0.1 * c as f64,
                s == 0 && c < 2,
                u64::from(seq) * 17,
            ));
        }
    }
    runs.push(ScenarioRun {
        name: "sweep-depth".into(),
        sweep_keys: vec!["depth_mm".into()],
        outcomes: sweep,
        timing: Timing::default(),
        split: None,
    });
    // a synthetic frame (grey gradient: road above, tire below) with lines over it
    let (w, h) = (640u32, 360u32);
    let frame: Vec<u8> = (0..w * h)
        .flat_map(|i| {
            let y = i / w;
            let v = if y > 180 {
                60
            } else {
                150 + (i % w / 8) as u8 % 40
            };
            [v, v, v]
        })
        .collect();
    let lines = tireeye_eval::overlay::OverlayLines {
        detected_tread: Some(tireeye_eval::overlay::FittedLine {
            a: 181.0,
            b: 0.002,
            x0: 40.0,
            x1: 600.0,
        }),
        detected_floor: Some(tireeye_eval::overlay::FittedLine {
            a: 242.0,
            b: 0.0,
            x0: 280.0,
            x1: 360.0,
        }),
        detected_outline_px: (40..600)
            .step_by(4)
            .map(|x| {
                (
                    f64::from(x),
                    if (280..360).contains(&x) {
                        242.0
                    } else {
                        181.0
                    },
                )
            })
            .collect(),
        truth_tread_px: vec![(40.0, 180.0), (600.0, 180.0)],
        truth_floor_px: vec![(280.0, 240.0), (360.0, 240.0)],
    };
    let worst = tireeye_eval::report::worst_sequences(&runs[2].outcomes, 1)[0];
    let caption = format!(
        "{} seq {} seed {}: {:+.3} mm",
        worst.scenario,
        worst.sequence,
        worst.seed,
        worst.error_mm().unwrap()
    );
    let overlay = tireeye_eval::report::OverlayImage {
        file_name: format!("{}-{:04}.png", worst.scenario, worst.sequence),
        png: tireeye_eval::overlay::overlay_png_bytes(w, h, &frame, &lines, &caption).unwrap(),
        caption,
    };
    let written = write_report(&out, &runs, &[overlay]).unwrap();
    print!("{}", tireeye_eval::report::summary_table(&written.report));

    let groups = error_groups(&runs);
    plots::png(
        &out.join("png/error-distribution.png"),
        plots::PLOT_SIZE,
        |root| plots::draw_error_distribution(root, "error per sequence", &groups),
    )
    .unwrap();
    let pts = tireeye_eval::report::sweep_points(&runs[3], "depth_mm");
    plots::png(&out.join("png/sweep-depth.png"), plots::PLOT_SIZE, |root| {
        plots::draw_sweep(root, "depth_mm", &pts)
    })
    .unwrap();

    let tune_outcomes = |spread: f64, missing: u32, key: u64| -> Vec<SequenceOutcome> {
        (0..10u32)
            .map(|s| {
                outcome(
                    "tune",
                    None,
                    s,
                    6.0,
                    spread,
                    s < missing,
                    u64::from(s) + key,
                )
            })
            .collect()
    };
    let mut cells = Vec::new();
    for (i, lo) in [0.05, 0.1, 0.2].into_iter().enumerate() {
        for (j, hi) in [0.3, 0.4, 0.6].into_iter().enumerate() {
            cells.push(TuneCell {
                values: [3.0, lo, hi],
                outcomes: tune_outcomes(0.2 + 0.2 * (i + j) as f64, i as u32 * 2, 1000),
            });
        }
    }
    let params = TunedParams::of(tireeye_measure::OutlineMode::Curves);
    let base = tune_outcomes(0.5, 0, 1000);
    let tune = score(params, &cells, ([3.0, 0.1, 0.4], &base), Some(1))
        .unwrap()
        .with_test(
            Some(2),
            &tune_outcomes(0.5, 0, 2000),
            &tune_outcomes(0.3, 1, 2000),
        )
        .unwrap();
    write_tune(&out.join("tune"), &tune).unwrap();
    let heat: Vec<plots::HeatCell> = tune
        .cells
        .iter()
        .map(|c| plots::HeatCell {
            x: c.values[1],
            y: c.values[2],
            mae_mm: c.stats.mae,
            coverage: c.stats.coverage,
        })
        .collect();
    let best = tune.winner().map(|c| (c.values[1], c.values[2]));
    plots::png(&out.join("png/tune.png"), plots::PLOT_SIZE, |root| {
        plots::draw_heatmap(
            root,
            "tuning, median 3 px",
            ("edge intensity lo", "edge intensity hi"),
            &heat,
            best,
        )
    })
    .unwrap();
    let series: Vec<plots::BlandAltmanSeries> = runs
        .iter()
        .map(|r| plots::BlandAltmanSeries {
            name: r.name.clone(),
            pairs_mm: r
                .outcomes
                .iter()
                .filter_map(|o| o.estimate_mm.map(|e| (o.true_depth_mm, e)))
                .collect(),
        })
        .collect();
    plots::png(
        &out.join("png/bland-altman.png"),
        plots::PLOT_SIZE,
        |root| plots::draw_bland_altman(root, &series),
    )
    .unwrap();
    println!("wrote {}", out.display());
}
