#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use super::*;
use crate::scenario::Scenario;
use crate::truth::Pose;
use std::path::Path;

fn setup_i_seq(i: usize) -> SequenceParams {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-i.toml");
    Scenario::load(&path).unwrap().sequence(i).unwrap()
}

#[test]
fn trigger_windows_hold_one_twi_pass_each() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-i-revolution.toml");
    let p = Scenario::load(&path).unwrap().sequence(0).unwrap();
    let m = SceneModel::new(&p).unwrap();
    let (w, n) = (p.motion.twi_windows, p.motion.window_frames());
    assert_eq!(w * n, m.frame_count());
    let raises: Vec<f64> = (0..m.frame_count())
        .map(|i| m.frame(i).unwrap().1.twi_raise_px)
        .collect();
    for k in 0..w {
        let frames = k * n..(k + 1) * n;
        // Consecutive at the frame rate inside a window.
        let t0 = m.time_s(k * n);
        for (j, i) in frames.clone().enumerate() {
            assert!((m.time_s(i) - t0 - j as f64 / p.motion.fps).abs() < 1e-12);
            assert_eq!(m.frame(i).unwrap().1.trigger_window, Some(k));
        }
        // A TWI raises the floor inside, not at the window's ends.
        let r = &raises[frames];
        assert!(r.iter().any(|&x| x > 1.0), "window {k}: {r:?}");
        assert!(
            r[0] < 0.5 * r.iter().copied().fold(0.0, f64::max),
            "window {k}: {r:?}"
        );
    }
}

#[test]
fn camera_sits_above_the_grazing_point() {
    let p = setup_i_seq(0);
    let m = SceneModel::new(&p).unwrap();
    let g = m.geometry();
    let y = g.grooves()[p.camera.groove].centre_mm;
    let c = m.camera().centre_world();
    assert!((c.x - g.surface_radius(y)).abs() < 1e-9);
    assert!((c.y - y).abs() < 1e-9);
    assert!((c.z - g.max_radius_mm() - p.camera.height_mm).abs() < 1e-9);
}

#[test]
fn every_sequence_passes_a_twi_and_the_raise_dips_over_frames() {
    let p = setup_i_seq(3);
    let m = SceneModel::new(&p).unwrap();
    let truths: Vec<FrameTruth> = (0..m.frame_count())
        .map(|i| m.frame(i).unwrap().1)
        .collect();
    let raised = truths.iter().filter(|t| t.flags.twi_in_view).count();
    assert!(raised >= 2, "only {raised} frames with a raised floor");
    let dp_max = truths.iter().map(|t| t.dp_px).fold(0.0, f64::max);
    let dp_min = truths.iter().map(|t| t.dp_px).fold(f64::INFINITY, f64::min);
    // The TWI takes 1.6 of the 6 mm: dp dips by roughly a quarter.
    assert!(
        dp_min < 0.85 * dp_max && dp_min > 0.6 * dp_max,
        "{dp_min} / {dp_max}"
    );
    // Wheel angle grows with time at v / R.
    let r = m.geometry().max_radius_mm();
    let da = (truths[1].wheel_angle_deg - truths[0].wheel_angle_deg).to_radians();
    assert!((da - p.motion.speed_kmh * KMH_TO_MM_PER_S / p.motion.fps / r).abs() < 1e-12);
}

#[test]
fn uneven_wear_is_recorded_per_groove_and_the_centred_groove_stays_exact() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-i.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("wear_gradient_mm = 0.0", "wear_gradient_mm = 0.8");
    let p = Scenario::parse(&text, &path).unwrap().sequence(0).unwrap();
    let m = SceneModel::new(&p).unwrap();
    let t = m.sequence_truth().unwrap();
    assert_eq!(t.tire.wear_gradient_mm, 0.8);
    let d: Vec<f64> = t.grooves.iter().map(|g| g.depth_mm).collect();
    assert!((d[3] - d[0] - 0.8).abs() < 1e-9, "{d:?}");
    assert!((t.depth_mm - p.tread.depth_mm).abs() < 1e-12);
    assert_eq!(t.depth_mm, d[p.camera.groove]);
    assert!((t.perspective.error_mm - (t.perspective.estimate_mm - t.depth_mm)).abs() < 1e-12);
    // The frames' outlines are still grazing rays of the tilted surfaces.
    let (fs, ft) = m.frame(0).unwrap();
    let pose = Pose {
        camera: fs.camera,
        wheel_centre: fs.wheel_centre,
        wheel_angle: fs.wheel_angle,
        steer_rad: fs.steer_rad,
    };
    let s = truth::OutlineSolver::new(m.geometry());
    let crown = truth::OutlineSurface::Crown;
    let (u, v) = (ft.tread_line_px[0], ft.tread_line_px[1]);
    assert!(s.pixel_clearance(&pose, crown, u, v).abs() < 1e-5);
    assert!(s.pixel_clearance(&pose, crown, u, v - 0.05) > 0.0);
    // The wheel rests on the crown's highest point.
    assert!((fs.wheel_centre.z - m.geometry().max_radius_mm()).abs() < 1e-12);
}

#[test]
fn truth_is_deterministic_and_serialises_one_line() {
    let p = setup_i_seq(1);
    let a = SceneModel::new(&p).unwrap().frame(5).unwrap().1;
    let b = SceneModel::new(&p).unwrap().frame(5).unwrap().1;
    assert_eq!(a, b);
    let line = serde_json::to_string(&a).unwrap();
    assert!(!line.contains('\n'));
    for key in [
        "\"K\"",
        "\"R\"",
        "\"dist\"",
        "\"t\"",
        "tread_line_px",
        "floor_line_px",
        "dp_px",
        "twi_raise_px",
        "twi_in_view",
    ] {
        assert!(line.contains(key), "{key} missing in {line}");
    }
    assert_eq!(line, serde_json::to_string(&b).unwrap());
    let back: FrameTruth = serde_json::from_str(&line).unwrap();
    assert_eq!((back.index, back.flags), (a.index, a.flags));
    assert!((back.dp_px - a.dp_px).abs() < 1e-9);
}

#[test]
fn sequence_truth_records_geometry_and_perspective() {
    let p = setup_i_seq(2);
    let m = SceneModel::new(&p).unwrap();
    let t = m.sequence_truth().unwrap();
    assert_eq!(t.grooves.len(), 4);
    assert!(
        t.grooves
            .iter()
            .all(|g| g.twis.len() == 6 && (g.depth_mm - 6.0).abs() < 1e-9)
    );
    // Camera 120–300 mm above: the formula over-reads by 0.05–0.3 mm.
    assert!(
        t.perspective.error_mm > 0.03 && t.perspective.error_mm < 0.35,
        "{:?}",
        t.perspective
    );
    let json = serde_json::to_string(&t).unwrap();
    assert!(json.contains("outer_radius_mm") && json.contains("heights_mm"));
}

#[test]
fn rolling_moves_the_road() {
    let mut p = setup_i_seq(0);
    p.motion.mode = MotionMode::Roll;
    let m = SceneModel::new(&p).unwrap();
    let f = m.frame_scene(10).unwrap();
    let d = p.motion.speed_kmh * KMH_TO_MM_PER_S * 10.0 / p.motion.fps;
    assert!((f.road_offset.x + d).abs() < 1e-9);
    assert!(m.frame_scene(p.motion.frames).is_err());
}

/// Triangles of the tire mesh in world coordinates near a world point.
fn world_triangles(mesh: &Mesh, fs: &FrameScene, near: DVec3, radius: f64) -> Vec<[DVec3; 3]> {
    let rot = glam::DMat3::from_rotation_y(fs.wheel_angle);
    let world: Vec<DVec3> = mesh
        .positions
        .iter()
        .map(|p| {
            fs.wheel_centre + rot * DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))
        })
        .collect();
    mesh.indices
        .chunks_exact(3)
        .map(|t| {
            [
                world[t[0] as usize],
                world[t[1] as usize],
                world[t[2] as usize],
            ]
        })
        .filter(|t| t.iter().any(|p| (*p - near).length() < radius))
        .collect()
}

/// Möller–Trumbore: does the ray hit any triangle?
fn ray_hits(tris: &[[DVec3; 3]], o: DVec3, d: DVec3) -> bool {
    tris.iter().any(|[a, b, c]| {
        let (e1, e2) = (*b - *a, *c - *a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-15 {
            return false;
        }
        let s = o - *a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        u >= 0.0 && v >= 0.0 && u + v <= 1.0 && e2.dot(q) / det > 0.0
    })
}

fn mesh_outline_v(tris: &[[DVec3; 3]], cam: &Camera, u: f64, mut miss: f64, mut hit: f64) -> f64 {
    let o = cam.centre_world();
    assert!(!ray_hits(tris, o, cam.ray_world(DVec2::new(u, miss))));
    assert!(ray_hits(tris, o, cam.ray_world(DVec2::new(u, hit))));
    for _ in 0..40 {
        let mid = 0.5 * (miss + hit);
        if ray_hits(tris, o, cam.ray_world(DVec2::new(u, mid))) {
            hit = mid
        } else {
            miss = mid
        }
    }
    0.5 * (miss + hit)
}

#[test]
fn mesh_outline_agrees_with_the_analytic_truth() {
    // Rendering the mesh must show the truth's lines: ray-cast the mesh
    // placed as the renderer places it (wheel centre + rot_y(α)).
    let p = setup_i_seq(6);
    let m = SceneModel::new(&p).unwrap();
    let mesh = m.tire_mesh();
    let truths: Vec<FrameTruth> = (0..m.frame_count())
        .map(|i| m.frame(i).unwrap().1)
        .collect();
    let twi_frame = truths
        .iter()
        .max_by(|a, b| a.twi_raise_px.total_cmp(&b.twi_raise_px))
        .unwrap()
        .index;
    let plain_frame = truths.iter().find(|t| t.twi_raise_px == 0.0).unwrap().index;
    assert!(truths[twi_frame].twi_raise_px > 5.0);
    let g = m.geometry();
    let yg = g.grooves()[p.camera.groove].centre_mm;
    let gp = DVec3::new(g.surface_radius(yg), yg, g.max_radius_mm());
    for i in [twi_frame, plain_frame] {
        let (fs, t) = m.frame(i).unwrap();
        let tris = world_triangles(&mesh, &fs, gp, 40.0);
        let [u, v_floor] = t.floor_line_px;
        let v_mesh = mesh_outline_v(
            &tris,
            &fs.camera,
            u,
            t.tread_line_px[1] - 2.0,
            v_floor + 2.0,
        );
        // 0.005 mm of silhouette error is ~0.05 px at these distances
        // (measured: floor 0.0015 px, crown 0.027 px).
        assert!(
            (v_mesh - v_floor).abs() < 0.06,
            "frame {i}: mesh {v_mesh} vs truth {v_floor}"
        );
    }
    // The tread line: the crown over the rib beside the groove (rib
    // centre between grooves 1 and 2 at y = 0) against the crown outline.
    let (fs, _) = m.frame(plain_frame).unwrap();
    let pose = Pose {
        camera: fs.camera,
        wheel_centre: fs.wheel_centre,
        wheel_angle: fs.wheel_angle,
        steer_rad: fs.steer_rad,
    };
    let rib = DVec3::new(g.surface_radius(0.0), 0.0, g.max_radius_mm());
    let u = fs.camera.project(rib).unwrap().x;
    let solver = truth::OutlineSolver::new(g);
    let v_crown = solver
        .outline_v(
            &pose,
            truth::OutlineSurface::Crown,
            u,
            fs.camera.project(rib).unwrap().y,
        )
        .unwrap();
    let tris = world_triangles(&mesh, &fs, rib, 40.0);
    let v_mesh = mesh_outline_v(&tris, &fs.camera, u, v_crown - 2.0, v_crown + 2.0);
    assert!(
        (v_mesh - v_crown).abs() < 0.06,
        "crown: mesh {v_mesh} vs truth {v_crown}"
    );
}

#[test]
fn vibration_moves_the_truth_like_a_moved_camera() {
    let mut p = setup_i_seq(4);
    // Untilted: the optical axis is world −z.
    p.camera.tilt_deg = crate::scenario::TiltDeg {
        pitch: 0.0,
        yaw: 0.0,
        roll: 0.0,
    };
    let m = SceneModel::new(&p).unwrap();
    // Along the optical axis away from the road: 10 mm up.
    let vib = Vibration {
        dz_mm: -10.0,
        ..Vibration::default()
    };
    let (fs, t) = m.frame_with_vibration(3, vib).unwrap();
    assert_eq!(t.vibration, vib);
    assert!((fs.camera.centre_world().z - m.camera().centre_world().z - 10.0).abs() < 1e-9);
    // Same as a sequence whose camera is mounted 10 mm higher.
    let mut higher = p.clone();
    higher.camera.height_mm += 10.0;
    let mh = SceneModel::new(&higher).unwrap();
    let pose = Pose {
        camera: *mh.camera(),
        wheel_centre: fs.wheel_centre,
        wheel_angle: fs.wheel_angle,
        steer_rad: fs.steer_rad,
    };
    let o = outlines(m.geometry(), p.camera.groove, &pose).unwrap();
    assert!(
        (o.dp_px() - t.dp_px).abs() < 1e-6,
        "{} vs {}",
        o.dp_px(),
        t.dp_px
    );
    // Farther away, the groove looks shallower.
    assert!(t.dp_px < m.frame(3).unwrap().1.dp_px);
}

#[test]
fn vibration_rotation_moves_the_truth_lines_by_the_projected_amount() {
    let p = setup_i_seq(5);
    let m = SceneModel::new(&p).unwrap();
    let (_, t0) = m.frame(7).unwrap();
    let vib = Vibration {
        pitch_deg: 0.08,
        roll_deg: -0.05,
        ..Vibration::default()
    };
    let (fs, t1) = m.frame_with_vibration(7, vib).unwrap();
    // A rotation about the camera centre keeps the tangent points: each
    // truth point moves to where the rotated camera projects its ray.
    let c = m.camera().centre_world();
    for (a, b) in [
        (t0.tread_line_px, t1.tread_line_px),
        (t0.floor_line_px, t1.floor_line_px),
    ] {
        let ray = m.camera().ray_world(DVec2::new(a[0], a[1]));
        let q = fs.camera.project(c + 200.0 * ray).unwrap();
        // The truth column is fixed in the image; compare the row there.
        let shift_v = q.y - a[1];
        assert!(shift_v.abs() > 1.0, "pitch moves the rows: {shift_v}");
        let dv = (b[1] - a[1]) - shift_v;
        let slope_err = (q.x - b[0]).abs() * 0.05; // lines are near-horizontal
        assert!(
            dv.abs() < 0.05 + slope_err,
            "row {} vs {}",
            b[1] - a[1],
            shift_v
        );
    }
    assert!(
        (t1.dp_px - t0.dp_px).abs() < 0.05,
        "{} vs {}",
        t1.dp_px,
        t0.dp_px
    );
}

#[test]
fn sequence_vibration_is_seeded_and_recorded() {
    let mut p = setup_i_seq(0);
    p.effects.vibration = crate::effects::vibration::VibrationConfig::setup_iii();
    let a = SceneModel::new(&p).unwrap();
    let b = SceneModel::new(&p).unwrap();
    let (ta, tb) = (a.frame(4).unwrap().1, b.frame(4).unwrap().1);
    assert_eq!(ta, tb);
    assert!(ta.vibration.dz_mm.abs() > 1e-6);
    assert!(ta.vibration != a.frame(5).unwrap().1.vibration);
    let plain = SceneModel::new(&setup_i_seq(0))
        .unwrap()
        .frame(4)
        .unwrap()
        .1;
    assert_eq!(plain.vibration, Vibration::default());
    assert!((ta.dp_px - plain.dp_px).abs() > 1e-6);
}

#[test]
fn speed_profile_integrates_into_the_wheel_angle() {
    let mut p = setup_i_seq(0);
    p.motion.profile = crate::scenario::SpeedProfile::Stop;
    p.motion.profile_at = 0.25;
    p.motion.accel_mps2 = 0.5;
    let m = SceneModel::new(&p).unwrap();
    let n = m.frame_count();
    let r = m.geometry().max_radius_mm();
    let step = |i: usize| (m.wheel_angle(i + 1) - m.wheel_angle(i)) * r;
    let v0 = p.motion.speed_kmh * KMH_TO_MM_PER_S / p.motion.fps;
    assert!((step(0) - v0).abs() < 1e-9);
    assert!(step(n - 2) < step(0), "braking slows the wheel");
    assert!(step(n - 2) >= 0.0);
    // Travelled = ∫ v dt, trapezoid check over the sequence.
    let dt = 1e-4;
    let steps = (p.motion.duration_s() / dt) as usize;
    let integral: f64 = (0..steps)
        .map(|k| p.motion.speed_mm_s((k as f64 + 0.5) * dt) * dt)
        .sum();
    let travelled = (m.wheel_angle(n - 1) - m.wheel_angle(0)) * r;
    assert!(
        (integral - travelled).abs() < 0.05,
        "{integral} vs {travelled}"
    );
}

#[test]
fn stones_at_the_grazing_line_raise_the_perceived_floor() {
    let clean = setup_i_seq(2);
    let mut p = clean.clone();
    p.effects.stones = crate::effects::dirt::StoneConfig {
        count: 3,
        size_min_mm: 5.0,
        size_max_mm: 6.0,
        grazing_fraction: 1.0,
    };
    let m = SceneModel::new(&p).unwrap();
    let plain = SceneModel::new(&clean).unwrap();
    assert!(!m.stone_tris.is_empty());
    let mut raised = 0;
    for i in 0..m.frame_count() {
        let t = m.frame(i).unwrap().1;
        let c = plain.frame(i).unwrap().1;
        // The rubber truth is the clean tire's.
        assert_eq!((t.dp_px, t.floor_line_px), (c.dp_px, c.floor_line_px));
        let seen = t.perceived_dp_px.unwrap();
        assert!(
            seen <= t.dp_px + 1e-9,
            "frame {i}: a stone never lowers the floor"
        );
        if seen < t.dp_px - truth::RAISE_NOISE_PX {
            raised += 1;
            assert!(t.flags.debris_in_view, "frame {i}: raised but not flagged");
            // The ray just short of the perceived floor misses every
            // stone; the one at it hits (the bisection's bracket).
            let pose = Pose {
                camera: m.vibrated_camera(&t.vibration),
                wheel_centre: DVec3::from_array(t.wheel_centre_mm),
                wheel_angle: t.wheel_angle_deg.to_radians(),
                steer_rad: 0.0,
            };
            let v = t.perceived_floor_line_px.unwrap()[1];
            let short = truth::stone_floor_v(
                &m.stone_tris,
                &pose,
                t.tread_line_px[0],
                t.tread_line_px[1],
                v - 0.01,
            );
            assert_eq!(short, None, "frame {i}");
        }
    }
    assert!(raised > 0, "no frame saw a stone at the grazing line");
}

#[test]
fn ray_triangle_hits_inside_and_misses_outside() {
    let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
    let o = DVec3::new(0.25, 0.25, 1.0);
    assert!((truth::ray_triangle(o, -DVec3::Z, &tri).unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(truth::ray_triangle(o, DVec3::Z, &tri), None, "behind");
    let outside = DVec3::new(0.8, 0.8, 1.0);
    assert_eq!(truth::ray_triangle(outside, -DVec3::Z, &tri), None);
}

#[test]
fn mud_and_tread_debris_are_seeded_flagged_and_leave_the_rubber_truth() {
    let clean = setup_i_seq(2);
    let mut p = clean.clone();
    p.effects.fill = crate::effects::dirt::FillConfig {
        stretches: 1,
        height_mm: 2.5,
        length_min_mm: 30.0,
        length_max_mm: 30.0,
        ..crate::effects::dirt::FillConfig::default()
    };
    p.effects.tread_debris = crate::effects::dirt::TreadDebrisConfig {
        count: 4,
        grazing_fraction: 1.0,
        ..crate::effects::dirt::TreadDebrisConfig::default()
    };
    let m = SceneModel::new(&p).unwrap();
    let plain = SceneModel::new(&clean).unwrap();
    assert_eq!(m.geometry().fills().len(), 1);
    assert_eq!(m.tread_debris().len(), 4);
    let again = SceneModel::new(&p).unwrap();
    assert_eq!(m.geometry().fills(), again.geometry().fills());
    assert_eq!(m.tread_debris(), again.tread_debris());
    let (mut filled, mut bumped) = (0, 0);
    for i in 0..m.frame_count() {
        let t = m.frame(i).unwrap().1;
        let c = plain.frame(i).unwrap().1;
        // The rubber truth is the clean tire's.
        assert_eq!((t.dp_px, t.floor_line_px), (c.dp_px, c.floor_line_px));
        assert_eq!(c.perceived_dp_px, Some(c.dp_px));
        assert!(c.tread_debris_px.is_empty() && !c.flags.fill_in_view);
        let seen = t.perceived_dp_px.unwrap();
        assert!((t.dp_px - seen - t.fill_raise_px).abs() < 1e-9);
        if t.flags.fill_in_view {
            filled += 1;
            assert!(seen < t.dp_px, "mud raises the visible floor");
        } else {
            assert_eq!(seen, t.dp_px);
        }
        assert_eq!(t.flags.tread_debris_in_view, !t.tread_debris_px.is_empty());
        for b in &t.tread_debris_px {
            bumped += 1;
            assert!(b.raise_px > 0.0 && b.blob < 4);
            // On a rib: away from the groove's truth column.
            assert!((b.u_px - t.tread_line_px[0]).abs() > b.half_width_px);
        }
    }
    assert!(filled > 0 && filled < m.frame_count(), "{filled}");
    assert!(bumped > 0, "no blob reached the outline");
    // truth.json records them; the mesh carries the fill and the blobs.
    let st = m.sequence_truth().unwrap();
    assert_eq!(st.fills.len(), 1);
    assert_eq!(st.tread_debris.len(), 4);
    assert_eq!(st.depth_mm, plain.sequence_truth().unwrap().depth_mm);
    let scene_mesh = m.tire_mesh();
    assert!(scene_mesh.materials.contains(&(MaterialId::Fill as u8)));
    let mut with_blobs = scene_mesh.clone();
    m.add_blobs(&mut with_blobs);
    let n = (SPHERE_RINGS + 1) * SPHERE_SEGMENTS;
    assert_eq!(
        with_blobs.positions.len(),
        scene_mesh.positions.len() + 4 * n
    );
    for (k, b) in m.tread_debris().iter().enumerate() {
        let c = b.centre_tire_mm();
        let start = scene_mesh.positions.len() + k * n;
        for q in &with_blobs.positions[start..start + n] {
            let d = DVec3::new(f64::from(q[0]), f64::from(q[1]), f64::from(q[2])) - c;
            assert!((d.length() - 0.5 * b.size_mm).abs() < 1e-4);
        }
    }
    // Outward winding: each face's normal agrees with its vertices'.
    let first = scene_mesh.positions.len() as u32;
    for t in with_blobs.indices.chunks(3).filter(|t| t[0] >= first) {
        let v = |i: u32| DVec3::from(with_blobs.positions[i as usize].map(f64::from));
        let n = (v(t[1]) - v(t[0])).cross(v(t[2]) - v(t[0]));
        let vn = DVec3::from(with_blobs.normals[t[0] as usize].map(f64::from));
        assert!(n.dot(vn) > 0.0, "inward blob face");
    }
}

#[test]
fn steered_wheel_truth_is_the_steered_tires_grazing_rays() {
    let straight = setup_i_seq(1);
    let mut p = straight.clone();
    p.motion.steer_deg = 3.0;
    let m = SceneModel::new(&p).unwrap();
    let m0 = SceneModel::new(&straight).unwrap();
    let s = truth::OutlineSolver::new(m.geometry());
    let (fs, t) = m.frame(2).unwrap();
    let t0 = m0.frame(2).unwrap().1;
    assert_eq!(t.flags.steer_deg, 3.0);
    assert_eq!(fs.steer_rad, 3f64.to_radians());
    let pose = Pose {
        camera: fs.camera,
        wheel_centre: fs.wheel_centre,
        wheel_angle: fs.wheel_angle,
        steer_rad: fs.steer_rad,
    };
    let u = t.tread_line_px[0];
    for (surf, v) in [
        (truth::OutlineSurface::Crown, t.tread_line_px[1]),
        (
            truth::OutlineSurface::Tread(crate::tire::TwiMode::On),
            t.floor_line_px[1],
        ),
    ] {
        assert!(s.pixel_clearance(&pose, surf, u, v).abs() < 1e-5);
        assert!(s.pixel_clearance(&pose, surf, u, v - 0.05) > 0.0);
        assert!(s.pixel_clearance(&pose, surf, u, v + 0.05) < 0.0);
        // The straight tire's surface is elsewhere: not tangent there.
        let flat = Pose {
            steer_rad: 0.0,
            ..pose
        };
        assert!(s.pixel_clearance(&flat, surf, u, v).abs() > 1e-3);
    }
    // The column follows the groove's grazing point turned about the
    // vertical: x·sinδ sideways, towards +y for a positive steer.
    let g = m.geometry();
    let gy = g.grooves()[p.camera.groove].centre_mm;
    let turned = fs.wheel_centre
        + glam::DMat3::from_rotation_z(fs.steer_rad) * DVec3::new(g.surface_radius(gy), gy, 0.0);
    let expected_u = fs.camera.project(turned).unwrap().x;
    assert!((u - expected_u).abs() < 1e-9);
    assert!(
        (u - t0.tread_line_px[0]).abs() > 5.0,
        "{u} vs {}",
        t0.tread_line_px[0]
    );
    // The body-mounted camera now looks into the groove from the side
    // (the column's rays lean by atan(R·sinδ / h)): the floor's grazing
    // point lies lower, where the leaning rays have reached the wall,
    // so the outline at the column shows less of the groove's depth.
    assert!(
        t.dp_px > 0.0 && t.dp_px < t0.dp_px,
        "{} vs {}",
        t.dp_px,
        t0.dp_px
    );
    assert_eq!(m0.frame(2).unwrap().0.steer_rad, 0.0);
}

#[test]
fn stones_turn_with_the_tire_and_flag_debris() {
    let mut p = setup_i_seq(2);
    p.effects.stones = crate::effects::dirt::StoneConfig {
        count: 3,
        grazing_fraction: 1.0,
        ..crate::effects::dirt::StoneConfig::default()
    };
    let m = SceneModel::new(&p).unwrap();
    assert_eq!(m.stones().len(), 3);
    let flagged = (0..m.frame_count())
        .filter(|&i| m.frame(i).unwrap().1.flags.debris_in_view)
        .count();
    assert!(flagged > 0 && flagged < m.frame_count(), "{flagged}");
    let plain = SceneModel::new(&setup_i_seq(2)).unwrap();
    assert!((0..plain.frame_count()).all(|i| !plain.frame(i).unwrap().1.flags.debris_in_view));
    let stone = crate::assets::load_obj(
        &crate::assets::assets_dir().join(STONES_FILE),
        MaterialId::Debris,
    )
    .unwrap();
    let mesh = m.tire_mesh_with_stones(&stone);
    let base = m.tire_mesh();
    assert_eq!(
        mesh.positions.len(),
        base.positions.len() + 3 * stone.positions.len()
    );
    // Each stone's vertices lie around its centre, above the groove floor.
    let g = &m.geometry().grooves()[p.camera.groove];
    let extra = &mesh.positions[base.positions.len()..];
    for q in extra {
        let r = f64::from(q[0]).hypot(f64::from(q[2]));
        assert!(
            r > g.floor_radius_mm - 0.5 && r < g.floor_radius_mm + 7.0,
            "{r}"
        );
    }
}
