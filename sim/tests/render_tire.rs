//! GPU tests of the real tire: the rendered material mask
//! of the `tests/fixtures/tiny.toml` scenario's tire against the analytic
//! truth lines, and a 320×180 golden image of that scene.
//!
//! Sub-pixel comparison: the mask is rendered by a camera with the same
//! pose and intrinsics scaled 4× (width, height, fx, fy × 4; cx, cy →
//! (c + 0.5)·4 − 0.5, so that output pixel areas map onto 4 × 4 blocks), and
//! the road → tire transition down a column is located to ±½ fine pixel =
//! ±⅛ output pixel. The mask takes the material of the multisample nearest
//! each fine pixel's centre (up to 0.375 fine px away), so the transition
//! lies within 0.22 output px of the truth when the geometry is right; the
//! tolerance is 0.25 px. The scaling is exact for a distortion-free lens,
//! which the tiny scenario has (checked).
#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests

mod render_support;

use std::path::Path;

use glam::{DVec2, DVec3};
use render_support::*;
use tireeye_sim::camera::{Camera, Intrinsics};
use tireeye_sim::io::dataset::sequence_scene;
use tireeye_sim::model::SceneModel;
use tireeye_sim::render::{RenderOptions, RenderedFrame, Renderer};
use tireeye_sim::scenario::Scenario;
use tireeye_sim::scene::{FrameScene, MaterialId};
use tireeye_sim::tire::TwiMode;
use tireeye_sim::truth::{OutlineSolver, OutlineSurface, Pose, outlines};

/// Linear scale of the fine camera.
const SCALE: u32 = 4;
/// Largest allowed distance of the mask transition from the truth, output px.
const TOLERANCE_PX: f64 = 0.25;
/// TWI raise of the floor line that counts as "a TWI at the grazing line", px.
const TWI_RAISE_MIN_PX: f64 = 0.5;
/// Rows searched above the truth for road pixels, fine px.
const SEARCH_FINE_PX: f64 = 24.0;

fn tiny_model() -> SceneModel {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/tiny.toml");
    let scenario = Scenario::load(&path).unwrap();
    SceneModel::new(&scenario.sequence(0).unwrap()).unwrap()
}

/// Output pixel coordinate → fine pixel coordinate.
fn to_fine(v: f64) -> f64 {
    (v + 0.5) * f64::from(SCALE) - 0.5
}

fn fine_camera(c: &Camera) -> Camera {
    let k = c.intrinsics;
    let s = f64::from(SCALE);
    Camera {
        intrinsics: Intrinsics {
            width: k.width * SCALE,
            height: k.height * SCALE,
            fx: k.fx * s,
            fy: k.fy * s,
            cx: to_fine(k.cx),
            cy: to_fine(k.cy),
            dist: k.dist,
        },
        ..*c
    }
}

fn is_tire(id: u8) -> bool {
    [
        MaterialId::Tread,
        MaterialId::Groove,
        MaterialId::Twi,
        MaterialId::Sidewall,
    ]
    .iter()
    .any(|m| *m as u8 == id)
}

/// Fine-pixel row of the road → tire transition in column `u` (the boundary
/// between the last road row and the first tire row), scanning down from
/// `from` fine px; panics unless road lies above it.
fn mask_transition(f: &RenderedFrame, u: u32, from: f64) -> f64 {
    let mask = f.mask.as_ref().unwrap();
    let at = |v: u32| mask[(v * f.width + u) as usize];
    let v0 = from.floor().max(0.0) as u32;
    assert_eq!(
        at(v0),
        MaterialId::Road as u8,
        "column {u} row {v0}: expected road above the outline"
    );
    let first_tire = (v0..f.height)
        .find(|&v| is_tire(at(v)))
        .unwrap_or_else(|| panic!("column {u}: no tire below row {v0}"));
    assert_eq!(
        at(first_tire - 1),
        MaterialId::Road as u8,
        "column {u}: the tire does not border the road at row {first_tire}"
    );
    f64::from(first_tire) - 0.5
}

/// First hit of the full tread surface (TWIs on) scanning down column `u`
/// of `pose`'s camera from `v_miss`.
fn tread_outline(solver: &OutlineSolver, pose: &Pose, u: f64, v_miss: f64) -> f64 {
    solver
        .outline_scan(
            pose,
            OutlineSurface::Tread(TwiMode::On),
            u,
            v_miss,
            v_miss + 2.0 * SEARCH_FINE_PX,
        )
        .unwrap()
}

#[test]
fn real_tire_mask_matches_the_truth_lines_subpixel() {
    let model = tiny_model();
    assert_eq!(
        model.camera().intrinsics.dist,
        [0.0; 5],
        "the 4× camera needs a distortion-free lens"
    );
    let geom = model.geometry();
    let groove = model.params().camera.groove;
    // The frame where the passing TWI raises the floor line most, and the
    // same frame turned by half the TWI spacing (no TWI near the grazing
    // line), with its truth solved by `truth::outlines`.
    let (scene, truth) = (0..model.frame_count())
        .map(|i| model.frame(i).unwrap())
        .max_by(|a, b| a.1.twi_raise_px.total_cmp(&b.1.twi_raise_px))
        .unwrap();
    assert!(
        truth.twi_raise_px > TWI_RAISE_MIN_PX,
        "tiny.toml should pass a TWI across the grazing line (raise {} px)",
        truth.twi_raise_px
    );
    let twi_count = geom.groove_twis(groove).count();
    assert!(twi_count > 0);
    let turned = FrameScene {
        wheel_angle: scene.wheel_angle + std::f64::consts::PI / twi_count as f64,
        ..scene
    };
    let turned_pose = Pose {
        camera: turned.camera,
        wheel_centre: turned.wheel_centre,
        wheel_angle: turned.wheel_angle,
        steer_rad: turned.steer_rad,
    };
    let bare = outlines(geom, groove, &turned_pose).unwrap();
    assert_eq!(bare.twi_raise_px(), 0.0, "turned frame still sees a TWI");
    let cases = [
        (
            "TWI at the grazing line",
            scene,
            truth.floor_line_px,
            truth.tread_line_px,
        ),
        (
            "no TWI",
            turned,
            [bare.u_px, bare.floor_v_px],
            [bare.u_px, bare.tread_v_px],
        ),
    ];

    let k = model.camera().intrinsics;
    let mut r = Renderer::with_context(
        gpu().clone(),
        &RenderOptions {
            width: k.width * SCALE,
            height: k.height * SCALE,
            supersample: 1,
            write_mask: true,
            write_depth: false,
            shadow_map_size: 1024,
        },
    )
    .unwrap();
    r.load_sequence(&sequence_scene(&model).unwrap()).unwrap();
    let solver = OutlineSolver::new(geom);
    // Rib centres either side of the groove (ascending y).
    let ys: Vec<f64> = geom.grooves().iter().map(|g| g.centre_mm).collect();
    let ribs: Vec<f64> = [groove.checked_sub(1), Some(groove + 1)]
        .into_iter()
        .flatten()
        .filter_map(|j| ys.get(j))
        .map(|y| 0.5 * (y + ys[groove]))
        .collect();
    assert_eq!(ribs.len(), 2, "the groove should have ribs on both sides");

    let mut worst = 0.0f64;
    for (i, scene, floor_line_px, tread_line_px) in &cases {
        let fine = FrameScene {
            camera: fine_camera(&scene.camera),
            ..*scene
        };
        let f = r.render(&fine).unwrap();
        let pose = Pose {
            camera: fine.camera,
            wheel_centre: scene.wheel_centre,
            wheel_angle: scene.wheel_angle,
            steer_rad: scene.steer_rad,
        };

        // Floor line at the groove centre column, solved at that fine column's
        // centre (the truth's u is fractional) and checked against the truth.
        let [u, v] = *floor_line_px;
        let (u4, v4) = (to_fine(u), to_fine(v));
        let col = u4.round();
        let floor = tread_outline(&solver, &pose, col, v4 - SEARCH_FINE_PX);
        assert!(
            (floor - v4).abs() < 1.0,
            "{i}: floor outline {floor:.3} at column {col} vs scaled truth {v4:.3}"
        );
        let got = mask_transition(&f, col as u32, v4 - SEARCH_FINE_PX);
        let err_px = (got - floor) / f64::from(SCALE);
        eprintln!("{i}: floor line mask {got:.2} vs truth {floor:.3} fine px: {err_px:+.3} px");
        assert!(
            err_px.abs() <= TOLERANCE_PX,
            "{i}: floor line off by {err_px:.3} px"
        );
        worst = worst.max(err_px.abs());

        // Tread line at the adjacent rib columns.
        for &y in &ribs {
            let p = scene.wheel_centre + DVec3::new(geom.surface_radius(y), y, 0.0);
            let px: DVec2 = pose.camera.project(p).unwrap();
            let col = px.x.round();
            let crown = solver
                .outline_v(&pose, OutlineSurface::Crown, col, px.y)
                .unwrap();
            let tread = tread_outline(&solver, &pose, col, crown - SEARCH_FINE_PX);
            let got = mask_transition(&f, col as u32, crown - SEARCH_FINE_PX);
            let err_px = (got - tread) / f64::from(SCALE);
            eprintln!(
                "{i}: rib y = {y:.1} mm tread line mask {got:.2} vs truth {tread:.3} (crown {crown:.3}) fine px: {err_px:+.3} px"
            );
            assert!(
                err_px.abs() <= TOLERANCE_PX,
                "{i}, rib at y = {y} mm: tread line off by {err_px:.3} px"
            );
            worst = worst.max(err_px.abs());
        }
        // The tread line of the truth, scaled, agrees with the crown solve at
        // the groove centre column (same solver, other camera): a check of the
        // scaling itself.
        let [tu, tv] = *tread_line_px;
        let crown = solver
            .outline_v(&pose, OutlineSurface::Crown, to_fine(tu), to_fine(tv))
            .unwrap();
        assert!(
            (crown - to_fine(tv)).abs() < 0.05,
            "{i}: scaled tread line {:.3} vs fine-camera solve {crown:.3}",
            to_fine(tv)
        );
    }
    eprintln!("worst mask-vs-truth distance {worst:.3} px");
}

#[test]
fn golden_real_tire_tiny_scenario() {
    let model = tiny_model();
    let k = model.camera().intrinsics;
    let mut r = Renderer::with_context(
        gpu().clone(),
        &RenderOptions {
            width: k.width,
            height: k.height,
            supersample: 1,
            write_mask: false,
            write_depth: false,
            shadow_map_size: 1024,
        },
    )
    .unwrap();
    assert_eq!((k.width, k.height), (320, 180));
    r.load_sequence(&sequence_scene(&model).unwrap()).unwrap();
    let f = r.render(&model.frame_scene(0).unwrap()).unwrap();
    check_golden("tiny_real_tire_320x180", &f, 4, 0.995);
}
