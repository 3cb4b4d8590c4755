//! Tests of the report: figures, JSON fields, tables, CSV and the written
//! files (a small fixture of three scenarios, one a sweep).

use super::*;
use crate::outcome::fixtures::sequence;

/// Every `href` target of an HTML page, in order.
fn links(html: &str) -> Vec<&str> {
    html.match_indices("href=\"")
        .map(|(at, m)| {
            let tail = &html[at + m.len()..];
            &tail[..tail.find('"').unwrap()]
        })
        .collect()
}

/// The value of attribute `name` in the first tag after `from`.
fn attr<'a>(html: &'a str, from: usize, name: &str) -> &'a str {
    let key = format!(" {name}=\"");
    let at = from + html[from..].find(&key).unwrap() + key.len();
    &html[at..at + html[at..].find('"').unwrap()]
}

fn runs() -> Vec<ScenarioRun> {
    let setup = |name: &str, truth: f64, errs: &[Option<f64>]| ScenarioRun {
        name: name.to_owned(),
        sweep_keys: vec![],
        outcomes: errs
            .iter()
            .enumerate()
            .map(|(i, e)| sequence(name, i as u32, truth, e.map(|e| truth + e)))
            .collect(),
        timing: Timing {
            render_s: 2.0,
            measure_s: 0.5,
            frames_rendered: 40,
            frames_measured: 40,
        },
        split: Some(crate::split::SplitSeed {
            split: crate::split::Split::Test,
            seed: 77,
        }),
    };
    let mut sweep = ScenarioRun {
        name: "sweep-depth".into(),
        sweep_keys: vec!["depth_mm".into()],
        outcomes: vec![],
        timing: Timing::default(),
        split: None,
    };
    for (i, (d, e)) in [
        (1.6, Some(0.1)),
        (1.6, None),
        (4.0, Some(-0.2)),
        (4.0, Some(0.3)),
        (8.0, Some(0.5)),
    ]
    .into_iter()
    .enumerate()
    {
        let mut o = sequence("sweep-depth", i as u32, d, e.map(|e| d + e));
        o.cell = Some(format!("depth_mm={d}"));
        o.reason = Some("note, with \"quotes\"".into());
        sweep.outcomes.push(o);
    }
    vec![
        setup("setup-i", 6.0, &[Some(0.05), Some(-0.1), Some(0.02), None]),
        setup("setup-iii", 5.0, &[Some(0.6), Some(-0.4)]),
        sweep,
    ]
}

#[test]
fn paper_figures_match_by_numeral() {
    assert_eq!(paper_figure("setup-i"), Some(("I", 0.07)));
    assert_eq!(paper_figure("ci-setup-ii-small"), Some(("II", 0.21)));
    assert_eq!(paper_figure("Setup-III"), Some(("III", 0.57)));
    assert_eq!(paper_figure("setup-iv"), None);
    assert_eq!(paper_figure("sweep-depth"), None);
}

#[test]
fn report_figures_and_cells() {
    let r = build_report(&runs()).unwrap();
    let s1 = &r.scenarios[0];
    assert_eq!((s1.sequences, s1.metrics.estimated), (4, 3));
    assert!((s1.metrics.coverage.unwrap() - 0.75).abs() < 1e-12);
    assert!((s1.metrics.mae_mm.unwrap() - 0.17 / 3.0).abs() < 1e-12);
    assert_eq!(s1.paper_mae_mm, Some(0.07));
    assert!((s1.timing.render_fps.unwrap() - 20.0).abs() < 1e-12);
    let sweep = &r.scenarios[2];
    let names: Vec<_> = sweep.cells.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["depth_mm=1.6", "depth_mm=4", "depth_mm=8"]);
    assert_eq!(sweep.cells[0].params["depth_mm"], 1.6);
    assert!((sweep.cells[0].metrics.coverage.unwrap() - 0.5).abs() < 1e-12);
    assert!((sweep.cells[1].metrics.bias_mm.unwrap() - 0.05).abs() < 1e-12);
    // decomposition: fixtures follow the formula exactly → all perspective
    let d = &s1.decomposition;
    assert_eq!(d.sequences, 3);
    assert!(d.edge_localisation_mm.mean_abs.unwrap() > 0.0);
    assert!(d.remainder_mm.mean_abs.unwrap() < 1e-9);
}

#[test]
fn duplicate_and_invalid_inputs_are_errors() {
    let mut r = runs();
    r.push(r[0].clone());
    assert!(matches!(build_report(&r), Err(EvalError::Duplicate { .. })));
    let mut r = runs();
    r[1].outcomes[0].true_depth_mm = f64::NAN;
    assert!(
        build_report(&r)
            .unwrap_err()
            .to_string()
            .contains("setup-iii")
    );
}

#[test]
fn json_has_design_fields_and_round_trips() {
    let r = build_report(&runs()).unwrap();
    let v: serde_json::Value = serde_json::to_value(&r).unwrap();
    let s = &v["scenarios"][0];
    for key in [
        "name",
        "sequences",
        "estimated",
        "coverage",
        "mae_mm",
        "rmse_mm",
        "bias_mm",
        "median_abs_mm",
        "p95_abs_mm",
        "max_abs_mm",
        "frame",
        "timing",
    ] {
        assert!(s.get(key).is_some(), "missing {key}");
    }
    for key in ["frames", "coverage", "mae_mm", "p95_abs_mm", "px"] {
        assert!(s["frame"].get(key).is_some(), "missing frame.{key}");
    }
    for key in ["render_s", "measure_s", "render_fps", "measure_fps"] {
        assert!(s["timing"].get(key).is_some(), "missing timing.{key}");
    }
    assert!(v["scenarios"][2]["cells"][0].get("mae_mm").is_some());
    let back: Report = serde_json::from_value(v).unwrap();
    assert_eq!(back, r);
}

#[test]
fn split_seed_and_gross_errors_are_recorded_in_every_format() {
    let mut r = runs();
    // Two gross errors (|e| > 0.5 mm) in the first scenario, one exactly 0.5.
    let truth = r[0].outcomes[0].true_depth_mm;
    let n = r[0].outcomes.len() as u32;
    let first = r[0].name.clone();
    for (i, e) in [0.7, -0.9, 0.5].into_iter().enumerate() {
        r[0].outcomes
            .push(sequence(&first, n + i as u32, truth, Some(truth + e)));
    }
    let written = {
        let dir = tempfile::tempdir().unwrap();
        let w = crate::report::write_report(dir.path(), &r, &[]).unwrap();
        let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
        let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
                .unwrap();
        (w, md, html, json)
    };
    let (w, md, html, json) = written;
    let s = &json["scenarios"][0];
    assert_eq!(s["split"], "test");
    assert_eq!(s["seed"], 77);
    assert_eq!(s["gross_errors"], 2);
    assert_eq!(json["gross_error_mm"], 0.5);
    // Outcomes not from a rendered scenario record none.
    assert!(json["scenarios"][2]["split"].is_null() && json["scenarios"][2]["seed"].is_null());
    let name = &w.report.scenarios[0].name;
    let row = format!("| {name} | test | 77 | {} |", r[0].outcomes.len());
    assert!(
        md.contains("## Split and gross errors") && md.contains(&row),
        "{md}"
    );
    assert!(md.contains("|e\\| > 0.5 mm"), "{md}");
    assert!(html.contains("<th>|e| &gt; 0.5 mm</th>") && html.contains("<td>test</td><td>77</td>"));
    let table = summary_table(&w.report);
    assert!(
        table.contains("|e| > 0.5 mm") && table.contains(" test "),
        "{table}"
    );
    // Older reports without the fields still read.
    let mut old = json.clone();
    old.as_object_mut().unwrap().remove("gross_error_mm");
    for s in old["scenarios"].as_array_mut().unwrap() {
        let s = s.as_object_mut().unwrap();
        s.remove("split");
        s.remove("seed");
        s.remove("gross_errors");
    }
    let back: Report = serde_json::from_value(old).unwrap();
    assert_eq!(back.gross_error_mm, 0.5);
    assert_eq!(back.scenarios[0].metrics.gross_errors, 0);
}

#[test]
fn empty_scenario_is_null_not_nan() {
    let run = ScenarioRun {
        name: "setup-ii".into(),
        sweep_keys: vec![],
        outcomes: vec![sequence("setup-ii", 0, 3.2, None)],
        timing: Timing::default(),
        split: None,
    };
    let r = build_report(std::slice::from_ref(&run)).unwrap();
    let json = serde_json::to_string(&r).unwrap();
    assert!(!json.contains("NaN") && !json.contains("inf"));
    assert!(json.contains("\"mae_mm\":null") && json.contains("\"coverage\":0.0"));
    assert!(json.contains("\"render_fps\":null"));
    assert!(summary_table(&r).contains("0.0 %"));
}

#[test]
fn summary_table_shows_paper_figures() {
    let t = summary_table(&build_report(&runs()).unwrap());
    let line = t.lines().find(|l| l.starts_with("setup-iii")).unwrap();
    assert!(
        line.contains("100.0 %") && line.contains("0.500") && line.contains("0.57 (setup III)"),
        "{t}"
    );
    assert!(
        t.lines()
            .find(|l| l.starts_with("setup-i "))
            .unwrap()
            .contains("75.0 %")
    );
    assert!(
        t.lines()
            .find(|l| l.starts_with("sweep-depth"))
            .unwrap()
            .trim_end()
            .ends_with('–')
    );
}

#[test]
fn csv_has_one_row_per_sequence_with_seed() {
    let csv = samples_csv(&runs());
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 4 + 2 + 5);
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[3], "seed");
    assert!(header.contains(&"param:depth_mm"));
    assert!(lines[1].starts_with("setup-i,,0,1000,6,"));
    assert!(
        csv.contains("\"note, with \"\"quotes\"\"\""),
        "quoted reason"
    );
}

#[test]
fn sweep_points_group_by_value() {
    let r = runs();
    let pts = sweep_points(&r[2], "depth_mm");
    assert_eq!(pts.iter().map(|p| p.x).collect::<Vec<_>>(), [1.6, 4.0, 8.0]);
    assert_eq!((pts[0].sequences, pts[0].estimated), (2, 1));
    assert!((pts[1].mean_abs_mm.unwrap() - 0.25).abs() < 1e-12);
}

#[test]
fn written_report_is_complete_and_html_shows_everything_inline() {
    let dir = tempfile::tempdir().unwrap();
    let overlay = OverlayImage {
        file_name: "setup-iii-0000.png".into(),
        caption: "setup-iii seq 0: +0.6 mm".into(),
        png: crate::overlay::encode_png(2, 2, &[0u8; 12]).unwrap(),
    };
    let w = write_report(dir.path(), &runs(), &[overlay]).unwrap();
    assert_eq!(w.files.last().unwrap().file_name().unwrap(), "report.json");
    for rel in [
        "report.json",
        "report.md",
        "report.html",
        "samples.csv",
        "plots/error-distribution.svg",
        "plots/bland-altman.svg",
        "plots/sweep-sweep-depth-depth_mm.svg",
        "overlays/setup-iii-0000.png",
    ] {
        assert!(dir.path().join(rel).is_file(), "missing {rel}");
    }
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(html.matches("<svg").count() >= 3, "inline SVG plots");
    assert!(html.contains("data:image/jpeg;base64,"), "inline thumbnail");
    // everything shown is inline; links lead only to files written beside it
    for attr in ["src=", "url("] {
        for (at, _) in html.match_indices(attr) {
            let target = html[at + attr.len()..].trim_start_matches(['"', '\'', '(']);
            assert!(
                target.starts_with("data:") || target.starts_with('#'),
                "external reference: {}",
                &html[at..(at + 60).min(html.len())]
            );
        }
    }
    let links = links(&html);
    assert_eq!(links, ["overlays/setup-iii-0000.png"]);
    for l in &links {
        assert!(dir.path().join(l).is_file(), "dangling link {l}");
    }
    assert!(!html.contains("<link") && !html.contains("<script"));
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(
        md.contains("| setup-i | 4 | 3 | 75.0 % |"),
        "coverage beside MAE in the table"
    );
    assert!(md.contains("(plots/bland-altman.svg)"));
    assert!(
        md.contains("| median \\|e\\| mm |"),
        "pipes in headers escaped"
    );
    // every table line of the summary has the header's column count
    let cols = |l: &str| l.replace("\\|", "").matches('|').count();
    let summary: Vec<&str> = md
        .lines()
        .skip_while(|l| !l.starts_with("| scenario"))
        .take(5)
        .collect();
    assert!(
        summary.iter().all(|l| cols(l) == cols(summary[0])),
        "{summary:?}"
    );
    let json: Report =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    // serde_json's default float parser may differ in the last ulp: compare figures, not bits
    assert_eq!(json.scenarios.len(), w.report.scenarios.len());
    for (a, b) in json.scenarios.iter().zip(&w.report.scenarios) {
        assert_eq!(
            (&a.name, a.sequences, a.cells.len()),
            (&b.name, b.sequences, b.cells.len())
        );
        assert!((a.metrics.mae_mm.unwrap() - b.metrics.mae_mm.unwrap()).abs() < 1e-12);
    }
    // the gate reads it
    let g = crate::gate::GateReport::load(&dir.path().join("report.json")).unwrap();
    assert_eq!(g.scenarios.len(), 3);
}

/// A 1080p camera-like frame (gradients and fine texture) with an overlay
/// drawn over it, as `run.rs` produces for the worst sequences.
fn full_hd_overlay(file_name: &str) -> OverlayImage {
    let (w, h) = (1920u32, 1080u32);
    let mut state = 0x2545_f491_u32;
    let mut rgb = Vec::with_capacity((w * h * 3) as usize);
    for y in 0..h {
        for x in 0..w {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let grain = (state >> 28) as u8;
            let v = ((x / 8 + y / 5) % 160) as u8 + grain;
            rgb.extend([v, v.wrapping_add(10), v / 2]);
        }
    }
    let lines = crate::overlay::OverlayLines {
        detected_tread: Some(crate::overlay::FittedLine {
            a: 500.0,
            b: 0.01,
            x0: 200.0,
            x1: 1700.0,
        }),
        truth_tread_px: vec![(200.0, 505.0), (1700.0, 520.0)],
        ..Default::default()
    };
    let caption = format!("{file_name}: +0.6 mm");
    OverlayImage {
        file_name: file_name.to_owned(),
        png: crate::overlay::overlay_png_bytes(w, h, &rgb, &lines, &caption).unwrap(),
        caption,
    }
}

#[test]
fn html_links_full_size_overlays_and_inlines_small_jpeg_thumbnails() {
    let dir = tempfile::tempdir().unwrap();
    let overlays = [
        full_hd_overlay("setup-i-0001.png"),
        full_hd_overlay("setup-iii-0000.png"),
    ];
    write_report(dir.path(), &runs(), &overlays).unwrap();
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert_eq!(
        links(&html),
        ["overlays/setup-i-0001.png", "overlays/setup-iii-0000.png"]
    );
    for (o, (at, _)) in overlays.iter().zip(html.match_indices("<a href=")) {
        // the link leads to the full-size PNG, written beside the report
        let full = std::fs::read(dir.path().join(attr(&html, at, "href"))).unwrap();
        assert_eq!(full, o.png);
        assert_eq!(image::load_from_memory(&full).unwrap().width(), 1920);
        // the thumbnail inside the link is a small JPEG of the stated size
        let src = attr(&html, at, "src");
        let jpeg = base64::decode(src.strip_prefix("data:image/jpeg;base64,").unwrap()).unwrap();
        assert_eq!(
            image::guess_format(&jpeg).unwrap(),
            image::ImageFormat::Jpeg
        );
        let thumb = image::load_from_memory(&jpeg).unwrap();
        assert_eq!((thumb.width(), thumb.height()), (THUMBNAIL_WIDTH_PX, 270));
        assert_eq!(attr(&html, at, "width"), "480");
        assert_eq!(attr(&html, at, "height"), "270");
        assert!(
            jpeg.len() < 64 * 1024 && jpeg.len() * 10 < o.png.len(),
            "thumbnail {} bytes, full size {} bytes",
            jpeg.len(),
            o.png.len()
        );
    }
    assert!(
        html.len() < 200 * 1024,
        "report.html is {} bytes",
        html.len()
    );
}

#[test]
fn thumbnails_never_scale_up_and_reject_what_is_not_png() {
    let small = OverlayImage {
        file_name: "tiny.png".into(),
        caption: String::new(),
        png: crate::overlay::encode_png(2, 2, &[200u8; 12]).unwrap(),
    };
    let t = thumbnail(&small).unwrap();
    assert_eq!((t.width, t.height), (2, 2));
    assert_eq!(
        image::guess_format(&t.jpeg).unwrap(),
        image::ImageFormat::Jpeg
    );
    let broken = OverlayImage {
        png: b"not a png".to_vec(),
        ..small
    };
    let err = thumbnail(&broken).unwrap_err();
    assert!(err.to_string().contains("overlays/tiny.png"), "{err}");
}
