//! Behavioural tests of the per-frame pipeline on drawn frames.

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

mod common;
use common::synth::Scene;
use tireeye_measure::{
    Encoding, FrameReason, GrayImage, MapSmoothing, MeasureConfig, OutlineMode, RoadSide,
    measure_frame,
};

fn dp_of(scene: &Scene) -> f64 {
    let m = measure_frame(&scene.draw(), &MeasureConfig::paper());
    assert!(m.valid, "not valid: {m:?}");
    m.dp_px.unwrap()
}

#[test]
fn flat_image_has_no_edges_and_no_groove() {
    let flat = GrayImage::filled(300, 200, 128);
    // With the adaptive Canny (the paper's curves, or the traced outline
    // asked to run it): no edge pixel at any threshold.
    for outline in [OutlineMode::Curves, OutlineMode::Path] {
        let cfg = MeasureConfig {
            outline,
            path_canny: true,
            ..MeasureConfig::paper()
        };
        let m = measure_frame(&flat, &cfg);
        assert!(!m.valid);
        assert_eq!(m.dp_px, None);
        assert_eq!(m.edge_intensity, Some(0.0));
        assert!(!m.intensity_in_range);
        assert_eq!(m.reason, Some(FrameReason::EdgeIntensityUnreachable));
    }
    // The default traced outline without it: no groove.
    let m = measure_frame(&flat, &MeasureConfig::paper());
    assert_eq!((m.valid, m.dp_px), (false, None));
    assert_eq!(m.reason, Some(FrameReason::NoGroove));
}

#[test]
fn notch_with_noise_and_blur_gives_dp_within_half_pixel() {
    for (depth, seed) in [(60.0, 1), (37.4, 2), (12.7, 3)] {
        let s = Scene {
            depth_px: depth,
            seed,
            noise_sigma: 6.0,
            blur_sigma: 1.5,
            ..Scene::basic()
        };
        let dp = dp_of(&s);
        assert!((dp - depth).abs() < 0.5, "depth {depth}: dp {dp}");
    }
}

#[test]
fn groove_centre_and_lines_are_where_drawn() {
    let s = Scene::basic();
    // The synthetic frames mix the two sides in 8-bit values, not in
    // light: read them with the linear transfer function.
    let linear = MeasureConfig {
        subpixel_encoding: Encoding::Linear,
        ..MeasureConfig::paper()
    };
    let m = measure_frame(&s.draw(), &linear);
    assert!((m.groove_center_x_px.unwrap() - 200.0).abs() < 1.5, "{m:?}");
    assert!((m.groove_width_px.unwrap() - 80.0).abs() < 3.0, "{m:?}");
    assert_eq!(m.road_side, Some(RoadSide::Top));
    // Pixel centres at integers: the drawn boundary v = 120.3 is y = 120.3.
    let t = m.tread_line.unwrap();
    assert!((t.y_at(100.0) - 120.3).abs() < 0.2, "{t:?}");
    assert!(t.b.abs() < 1e-3, "{t:?}");
    let f = m.floor_line.unwrap();
    assert!((f.y_at(200.0) - 180.3).abs() < 0.2, "{f:?}");
}

#[test]
fn rotated_notch_plus_minus_3_degrees() {
    for angle in [-3.0, 3.0] {
        let s = Scene {
            angle_deg: angle,
            ..Scene::basic()
        };
        let dp = dp_of(&s);
        assert!((dp - 60.0).abs() < 0.5, "angle {angle}: dp {dp}");
    }
}

#[test]
fn road_below_the_tire() {
    let s = Scene {
        road_top: false,
        tread_y: 180.0,
        ..Scene::basic()
    };
    let m = measure_frame(&s.draw(), &MeasureConfig::paper());
    assert_eq!(m.road_side, Some(RoadSide::Bottom), "{m:?}");
    assert!((m.dp_px.unwrap() - 60.0).abs() < 0.5, "{m:?}");
}

#[test]
fn notch_with_road_texture_behind_it() {
    let s = Scene {
        texture_amp: 30.0,
        noise_sigma: 4.0,
        ..Scene::basic()
    };
    let dp = dp_of(&s);
    assert!((dp - 60.0).abs() < 0.5, "dp {dp}");
}

#[test]
fn curved_outline_tread_line_from_the_adjoining_ribs() {
    // A 640 px wide frame whose outline droops 24 px toward each side: a
    // straight tread line over the whole width lies ~10 px into the tire at
    // the groove; the ribs next to the groove give a chord within ~0.4 px.
    let s = Scene {
        width: 640,
        groove_x: 320.0,
        groove_w: 40.0,
        droop_px: 24.0,
        ..Scene::basic()
    };
    let m = measure_frame(&s.draw(), &MeasureConfig::paper());
    assert!(m.valid, "{m:?}");
    let dp = m.dp_px.unwrap();
    assert!((dp - 60.0).abs() < 0.5, "dp {dp}: {m:?}");
    assert!((m.groove_width_px.unwrap() - 40.0).abs() < 3.0, "{m:?}");
    assert!((m.groove_center_x_px.unwrap() - 320.0).abs() < 1.5, "{m:?}");
    // The ribs reach to the frame's sides: the fit stops at
    // `tread_flank_widths` groove widths from each wall.
    let t = m.tread_line.unwrap();
    let reach = MeasureConfig::paper().tread_flank_widths * 40.0 + 2.0;
    assert!(
        t.x0 >= 300.0 - reach && t.x1 <= 340.0 + reach && t.x0 > 0.0 && t.x1 < 639.0,
        "fit beyond the adjoining ribs: {t:?}"
    );
}

#[test]
fn groove_off_centre_of_a_curved_outline_rotated() {
    // The outline is sloped at the groove (0.1 px/px from the droop) and the
    // scene is rotated by 2°: the chord through both ribs follows the slope.
    for (x, angle) in [(250.0, 2.0), (390.0, -2.0)] {
        let s = Scene {
            width: 640,
            groove_x: x,
            groove_w: 40.0,
            droop_px: 24.0,
            angle_deg: angle,
            ..Scene::basic()
        };
        let m = measure_frame(&s.draw(), &MeasureConfig::paper());
        assert!(m.valid, "{m:?}");
        let dp = m.dp_px.unwrap();
        assert!((dp - 60.0).abs() < 0.7, "x {x} angle {angle}: dp {dp}");
    }
}

#[test]
fn groove_touching_the_side_is_cut_off() {
    let s = Scene {
        groove_x: 10.0,
        ..Scene::basic()
    };
    let m = measure_frame(&s.draw(), &MeasureConfig::paper());
    assert!(!m.valid);
    assert_eq!(m.reason, Some(FrameReason::GrooveCutOff), "{m:?}");
}

#[test]
fn too_dark_frame_is_flagged() {
    let s = Scene {
        tire_luma: 2.0,
        road_luma: 6.0,
        noise_sigma: 0.5,
        ..Scene::basic()
    };
    let m = measure_frame(&s.draw(), &MeasureConfig::paper());
    assert_eq!(m.reason, Some(FrameReason::TooDark));
}

#[test]
fn adaptive_search_reaches_range_on_dark_bright_and_low_contrast() {
    // The traced outline skips the Canny by default: ask for it.
    let cfg = MeasureConfig {
        path_canny: true,
        ..MeasureConfig::paper()
    };
    let cases = [
        (
            "dark",
            Scene {
                tire_luma: 8.0,
                road_luma: 40.0,
                texture_amp: 8.0,
                ..Scene::basic()
            },
        ),
        (
            "bright",
            Scene {
                tire_luma: 190.0,
                road_luma: 250.0,
                texture_amp: 4.0,
                ..Scene::basic()
            },
        ),
        (
            "low contrast",
            Scene {
                tire_luma: 120.0,
                road_luma: 135.0,
                texture_amp: 5.0,
                noise_sigma: 2.0,
                ..Scene::basic()
            },
        ),
        (
            "textured",
            Scene {
                texture_amp: 40.0,
                ..Scene::basic()
            },
        ),
    ];
    for (name, s) in cases {
        let m = measure_frame(&s.draw(), &cfg);
        assert!(m.intensity_in_range, "{name}: {m:?}");
        assert!(
            m.edge_intensity
                .is_some_and(|e| e >= cfg.intensity_lo && e <= cfg.intensity_hi),
            "{name}"
        );
        assert!(m.tries >= 1 && m.tries <= cfg.max_tries, "{name}");
        assert!(m.valid, "{name}: {m:?}");
        assert!((m.dp_px.unwrap() - 60.0).abs() < 0.5, "{name}: {m:?}");
    }
}

#[test]
fn adaptive_search_says_when_range_is_unreachable() {
    // A clean, noise-free notch has too few edge pixels for a 10–20 % range.
    let s = Scene {
        noise_sigma: 0.0,
        ..Scene::basic()
    };
    let cfg = MeasureConfig {
        intensity_lo: 0.1,
        intensity_hi: 0.2,
        path_canny: true,
        ..MeasureConfig::paper()
    };
    let m = measure_frame(&s.draw(), &cfg);
    assert!(!m.intensity_in_range, "{m:?}");
    assert!(m.edge_intensity.is_some_and(|e| e < 0.1));
    // It still measures with the closest thresholds, unless asked not to.
    assert!(m.valid && (m.dp_px.unwrap() - 60.0).abs() < 0.5, "{m:?}");
    let strict = MeasureConfig {
        require_intensity_in_range: true,
        ..cfg
    };
    let m = measure_frame(&s.draw(), &strict);
    assert_eq!(m.reason, Some(FrameReason::EdgeIntensityUnreachable));
}

/// A road whose texture's edges are stronger than the outline's.
fn stony_road(seed: u64) -> Scene {
    Scene {
        tire_luma: 50.0,
        road_luma: 75.0,
        texture_amp: 30.0,
        texture_cell: 5.0,
        noise_sigma: 3.0,
        seed,
        ..Scene::basic()
    }
}

#[test]
fn stony_road_whose_stones_outshine_the_outline() {
    // Road mean 25 levels above the rubber, texture ±30 around it, so the
    // texture's edges are stronger than the outline's (as setup II's
    // asphalt: road 80 ± 15.5, rubber 57).
    for seed in [4, 5, 6] {
        let dp = dp_of(&stony_road(seed));
        assert!((dp - 60.0).abs() < 0.5, "seed {seed}: dp {dp}");
    }
}

#[test]
fn lit_tire_against_a_dark_road() {
    // Dusk with an illuminator by the camera: the near tire is the brighter side.
    let s = Scene {
        tire_luma: 120.0,
        road_luma: 40.0,
        texture_amp: 15.0,
        ..Scene::basic()
    };
    let m = measure_frame(&s.draw(), &MeasureConfig::paper());
    assert_eq!(m.road_side, Some(RoadSide::Top), "{m:?}");
    assert!((m.dp_px.unwrap() - 60.0).abs() < 0.5, "{m:?}");
}

#[test]
fn traced_outline_without_the_canny_gives_the_same_groove() {
    // The traced outline reads Sobel responses only beside its paths:
    // skipping the full-frame Canny (path_canny = false, the default, which
    // also smooths only bands around the paths) changes nothing but the
    // report of thresholds and tries.
    let img = stony_road(7).draw();
    let with_cfg = MeasureConfig {
        path_canny: true,
        ..MeasureConfig::paper()
    };
    let with = measure_frame(&img, &with_cfg);
    let without_cfg = MeasureConfig::paper();
    assert!(!without_cfg.path_canny);
    let without = measure_frame(&img, &without_cfg);
    assert!(with.valid && with.tries > 0, "{with:?}");
    assert!(without.valid && without.tries == 0, "{without:?}");
    // No thresholds were chosen: null, not a number.
    assert_eq!(
        (without.low_threshold, without.edge_intensity),
        (None, None)
    );
    assert!(with.low_threshold.is_some() && with.edge_intensity.is_some());
    assert_eq!(without.dp_px, with.dp_px);
    assert_eq!(without.tread_line, with.tread_line);
    assert_eq!(without.floor_line, with.floor_line);
    assert!((without.dp_px.unwrap() - 60.0).abs() < 0.5, "{without:?}");
    // A flat frame without the Canny: no groove, and the reason does not
    // claim an edge intensity that was never measured.
    let flat = measure_frame(&GrayImage::filled(320, 240, 90), &without_cfg);
    assert_eq!(flat.reason, Some(FrameReason::NoGroove), "{flat:?}");
}

#[test]
fn a_second_notch_is_kept_as_an_alternative() {
    // An 800 px wide frame: the drawn 60 px groove at x = 400 and, drawn
    // alike (same noise), a 30 px deep, 40 px wide notch at x = 150,
    // merged (the road is the brighter side): the deeper is measured, the
    // other is an alternative with its own dp.
    let wide = Scene {
        width: 800,
        groove_x: 400.0,
        ..Scene::basic()
    };
    let second = Scene {
        groove_x: 150.0,
        groove_w: 40.0,
        depth_px: 30.0,
        ..wide.clone()
    }
    .draw();
    let mut img = wide.draw();
    for (p, q) in img.data_mut().iter_mut().zip(second.data()) {
        *p = (*p).max(*q);
    }
    let m = measure_frame(&img, &MeasureConfig::paper());
    assert!(m.valid, "{m:?}");
    assert!((m.groove_center_x_px.unwrap() - 400.0).abs() < 3.0, "{m:?}");
    let alt = m
        .alternatives
        .iter()
        .find(|a| (a.groove_center_x_px - 150.0).abs() < 4.0)
        .unwrap_or_else(|| panic!("{m:?}"));
    assert_eq!(alt.road_side, RoadSide::Top);
    assert!((alt.dp_px - 30.0).abs() < 1.0, "{alt:?}");
    // Without the painted notch, no alternative holds a groove there.
    let plain = measure_frame(&wide.draw(), &MeasureConfig::paper());
    assert!(
        plain
            .alternatives
            .iter()
            .all(|a| (a.groove_center_x_px - 150.0).abs() > 20.0),
        "{plain:?}"
    );
}

#[test]
fn band_smoothing_gives_the_frame_smoothings_groove() {
    // With a boundary map of the raw or Gaussian frame and no Canny, the
    // refinement smooths only bands around the paths (`band`): the same
    // groove as with the whole frame smoothed for the Canny.
    let img = stony_road(11).draw();
    for map in [MapSmoothing::None, MapSmoothing::Gaussian] {
        let banded = MeasureConfig {
            outline_map_smoothing: map,
            ..MeasureConfig::paper()
        };
        let whole = MeasureConfig {
            path_canny: true,
            ..banded.clone()
        };
        let (b, w) = (measure_frame(&img, &banded), measure_frame(&img, &whole));
        assert!(b.valid && b.tries == 0 && w.tries > 0, "{map:?}: {b:?}");
        assert_eq!(b.dp_px, w.dp_px, "{map:?}");
        assert_eq!(b.tread_line, w.tread_line, "{map:?}");
        assert_eq!(b.alternatives, w.alternatives, "{map:?}");
        assert!((b.dp_px.unwrap() - 60.0).abs() < 0.5, "{map:?}: {b:?}");
    }
}

/// The same scene drawn at 480×270 and at four times that (1920×1080),
/// the optical blur with it: a groove 30 px wide and 6 px deep in the
/// small frame, 120 × 24 px in the large one. Both measure the groove,
/// its dp and width four times as large. (A notch only a few rows deep
/// is traced with its corners cut by the outline's boxes, more so in
/// pixels the larger the frame: `groove.rs` tests the thresholds' scale
/// on outlines.)
#[test]
fn the_same_scene_at_two_resolutions_gives_the_same_groove() {
    let small = Scene {
        width: 480,
        height: 270,
        tread_y: 100.3,
        depth_px: 6.0,
        groove_x: 240.0,
        groove_w: 30.0,
        blur_sigma: 0.8,
        noise_sigma: 2.0,
        ..Scene::basic()
    };
    // Pixel centres at integers: a point u of the small frame is at
    // (u + 0.5) · 4 − 0.5 in the large one.
    let up = |u: f64| (u + 0.5) * 4.0 - 0.5;
    let large = Scene {
        width: 1920,
        height: 1080,
        tread_y: up(small.tread_y),
        depth_px: 4.0 * small.depth_px,
        groove_x: up(small.groove_x),
        groove_w: 4.0 * small.groove_w,
        blur_sigma: 4.0 * small.blur_sigma,
        ..small.clone()
    };
    let cfg = MeasureConfig::paper();
    let (a, b) = (
        measure_frame(&small.draw(), &cfg),
        measure_frame(&large.draw(), &cfg),
    );
    assert!(a.valid && b.valid, "{a:?}\n{b:?}");
    let (dp_a, dp_b) = (a.dp_px.unwrap(), b.dp_px.unwrap());
    assert!((dp_a - 6.0).abs() < 0.3, "{a:?}");
    assert!((dp_b / dp_a - 4.0).abs() < 0.4, "dp {dp_a} and {dp_b}");
    let (w_a, w_b) = (a.groove_width_px.unwrap(), b.groove_width_px.unwrap());
    assert!((w_b / w_a - 4.0).abs() < 0.4, "width {w_a} and {w_b}");
    let c_b = up(a.groove_center_x_px.unwrap());
    assert!(
        (b.groove_center_x_px.unwrap() - c_b).abs() < 4.0,
        "{a:?}\n{b:?}"
    );
}

/// A groove narrower than the outline's boxes (17 × 12 px on a 4 px grid,
/// unscaled: a 16 px groove, 12 px deep, as a 130° lens sees it at 1080
/// rows): one pass cuts across it or short, the second, finer pass
/// (`outline_fine_scale`) follows it, dp within half a pixel.
#[test]
fn a_groove_narrower_than_the_boxes_is_read_by_the_finer_pass() {
    let s = Scene {
        depth_px: 12.0,
        groove_w: 16.0,
        blur_sigma: 0.8,
        noise_sigma: 2.0,
        ..Scene::basic()
    };
    let img = s.draw();
    let coarse = MeasureConfig {
        outline_scale_rows: 0,
        outline_fine_scale: 0.0,
        ..MeasureConfig::paper()
    };
    let one = measure_frame(&img, &coarse);
    let boxes = (2 * coarse.outline_half_width_px + 1) as f64;
    assert!(
        !one.valid || one.groove_width_px.unwrap() < boxes,
        "one pass: {one:?}"
    );
    let fine = MeasureConfig {
        outline_fine_scale: 0.5,
        ..coarse
    };
    let two = measure_frame(&img, &fine);
    assert!(two.valid, "{two:?}");
    let dp = two.dp_px.unwrap();
    assert!((dp - 12.0).abs() < 0.5, "dp {dp}: {two:?}");
    assert!(
        (two.groove_center_x_px.unwrap() - 200.0).abs() < 2.0,
        "{two:?}"
    );
    assert!((two.groove_width_px.unwrap() - 16.0).abs() < 4.0, "{two:?}");
}

/// The basic scene under a shadow edge that falls across the groove:
/// left of the groove's centre the road is shaded (darker than the
/// rubber), right of it sunlit (brighter), so the outline's brighter side
/// changes in the middle of the notch's floor.
fn shadow_across_the_groove() -> GrayImage {
    let lit = |road_luma| {
        Scene {
            tire_luma: 100.0,
            road_luma,
            texture_amp: 15.0,
            noise_sigma: 2.0,
            ..Scene::basic()
        }
        .draw()
    };
    let (shaded, sunlit) = (lit(40.0), lit(160.0));
    let (w, h) = (shaded.width(), shaded.height());
    let data = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if x < 200 {
                shaded.get(x, y)
            } else {
                sunlit.get(x, y)
            }
        })
        .collect();
    GrayImage::from_raw(w, h, data).unwrap()
}

#[test]
fn a_shadow_edge_across_the_groove_is_read_on_the_either_path() {
    let img = shadow_across_the_groove();
    let either = MeasureConfig {
        outline_either_path: true,
        ..MeasureConfig::paper()
    };
    let m = measure_frame(&img, &either);
    assert!(m.valid, "{m:?}");
    assert!((m.dp_px.unwrap() - 60.0).abs() < 0.5, "{m:?}");
    assert!((m.groove_center_x_px.unwrap() - 200.0).abs() < 2.0, "{m:?}");
    // Without it (the default) neither signed path holds the whole floor.
    let m = measure_frame(&img, &MeasureConfig::paper());
    assert!(
        !m.valid || (m.dp_px.unwrap() - 60.0).abs() > 2.0,
        "the signed paths alone read it: {m:?}"
    );
}
