#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use glam::DVec3;

use crate::camera::Camera;
use crate::tire::{TireGeometry, TireSpec, TwiMode};

use super::*;
use crate::camera::{Intrinsics, Tilt};
use crate::tire::TreadParams;

fn geometry(depth: f64, crown_drop: f64) -> TireGeometry {
    let spec = TireSpec::parse("205/50 R17").unwrap();
    let mut p = TreadParams::passenger(&spec, depth);
    p.crown_drop_mm = crown_drop;
    TireGeometry::new(spec, p).unwrap()
}

fn pose(
    geom: &TireGeometry,
    groove: usize,
    h: f64,
    tilt: Tilt,
    dist: [f64; 5],
    alpha: f64,
) -> Pose {
    let centre = DVec3::new(0.0, 0.0, geom.max_radius_mm());
    let gp = grazing_point(geom, groove, centre);
    let intr = Intrinsics::from_hfov(1920, 1080, 65.0, dist).unwrap();
    Pose {
        camera: Camera::look_down(intr, gp + DVec3::new(0.0, 0.0, h), tilt),
        wheel_centre: centre,
        wheel_angle: alpha,
        steer_rad: 0.0,
    }
}

/// An angle where no TWI of groove 1 is near the grazing line.
const OFF_TWI: f64 = 0.5;

#[test]
fn design_perspective_figures_2d() {
    // DESIGN.md: +0.5 mm (7 mm, 95 mm), +0.25 mm (6 mm, 120 mm),
    // +0.06 mm (7 mm, 300 mm), for the 205/50 R17's 318.4 mm radius.
    let r = 318.4;
    let cases = [(7.0, 95.0, 0.53), (6.0, 120.0, 0.254), (7.0, 300.0, 0.063)];
    for (d, h, expected) in cases {
        let err = tangent_estimate_2d(r, h, d, 1.6) - d;
        assert!((err - expected).abs() < 0.005, "{d} mm at {h} mm: {err}");
    }
}

#[test]
fn solver_matches_2d_geometry_on_a_cylinder() {
    for (d, h) in [(7.0, 95.0), (6.0, 120.0), (7.0, 300.0)] {
        let g = geometry(d, 0.0);
        let p = pose(&g, 1, h, Tilt::default(), [0.0; 5], OFF_TWI);
        let pt = perspective(&g, 1, &p, 1.6).unwrap();
        let closed = tangent_estimate_2d(g.max_radius_mm(), h, d, 1.6);
        assert!(
            (pt.estimate_mm - closed).abs() < 1e-4,
            "{} vs {closed}",
            pt.estimate_mm
        );
        assert!(pt.error_mm > 0.0);
    }
}

#[test]
fn uneven_wear_truth_uses_each_grooves_own_depth() {
    // A cylinder-like crown (no crown drop) worn unevenly: at each
    // groove the column's plane y = c cuts circles of the surface and
    // floor radii there, so the 2-D closed form holds with that groove's
    // own depth, and the perspective error is measured against it.
    let spec = TireSpec::parse("205/50 R17").unwrap();
    let mut p = TreadParams::passenger(&spec, 6.0);
    p.crown_drop_mm = 0.0;
    p.wear_gradient_mm = 0.8;
    p.wear_reference_y_mm = p.grooves.centres_mm[1];
    let g = TireGeometry::new(spec, p).unwrap();
    for groove in [0, 3] {
        let d = g.groove_depth_mm(groove);
        assert!((d - 6.0).abs() > 0.1, "groove {groove} differs: {d}");
        let ps = pose(&g, groove, 150.0, Tilt::default(), [0.0; 5], OFF_TWI);
        let pt = perspective(&g, groove, &ps, 1.6).unwrap();
        let r = g.surface_radius(g.grooves()[groove].centre_mm);
        let closed = tangent_estimate_2d(r, 150.0, d, 1.6);
        assert!(
            (pt.estimate_mm - closed).abs() < 1e-4,
            "groove {groove}: {} vs {closed}",
            pt.estimate_mm
        );
        assert!((pt.error_mm - (pt.estimate_mm - d)).abs() < 1e-12);
        let o = outlines(&g, groove, &ps).unwrap();
        let s = OutlineSolver::new(&g);
        for (surf, v) in [
            (OutlineSurface::Crown, o.tread_v_px),
            (OutlineSurface::Tread(TwiMode::Off), o.bare_floor_v_px),
        ] {
            assert!(s.pixel_clearance(&ps, surf, o.u_px, v).abs() < 1e-5);
        }
    }
    let (_, grooves) = tire_truth(&g);
    for (i, gt) in grooves.iter().enumerate() {
        assert_eq!(gt.depth_mm, g.groove_depth_mm(i));
    }
    assert!((grooves[3].depth_mm - grooves[0].depth_mm - 0.8).abs() < 1e-12);
}

/// Row offset from the principal row of the 2-D grazing ray to a circle
/// of radius `rho` (same axis) for a camera `h` above the front point of
/// a cylinder of radius `r`, looking straight down: `fy·tan β` with
/// `β = atan(r/h) − asin(ρ/|C|)` (positive towards the tire).
fn grazing_row_2d(fy: f64, r: f64, h: f64, rho: f64) -> f64 {
    fy * (r.atan2(h) - (rho / r.hypot(h)).asin()).tan()
}

#[test]
fn perceived_floor_under_mud_is_the_raised_floor_of_the_2d_geometry() {
    let g = geometry(6.0, 0.0);
    let h = 150.0;
    let p = pose(&g, 1, h, Tilt::default(), [0.0; 5], OFF_TWI);
    let fill_h = 2.0;
    // A long stretch of mud centred on the front (world θ = 0 ⇔ ψ = α).
    let mud = g
        .clone()
        .with_fills(vec![crate::tire::GrooveFill {
            groove: 1,
            angle_rad: OFF_TWI,
            length_mm: 200.0,
            ramp_mm: 3.0,
            height_mm: fill_h,
        }])
        .unwrap();
    let o = outlines(&mud, 1, &p).unwrap();
    // The rubber is unchanged by the mud: the true outlines are the clean
    // tire's.
    let clean = outlines(&g, 1, &p).unwrap();
    assert!((o.dp_px() - clean.dp_px()).abs() < 1e-6);
    let perceived = perceived_floor_v(&mud, 1, &p, &o).unwrap();
    let r = g.max_radius_mm();
    let fy = p.camera.intrinsics.fy;
    let fr = g.grooves()[1].floor_radius_mm;
    let dp_true = grazing_row_2d(fy, r, h, fr);
    let dp_seen = grazing_row_2d(fy, r, h, fr + fill_h);
    assert!(
        (o.dp_px() - dp_true).abs() < 1e-4,
        "{} vs {dp_true}",
        o.dp_px()
    );
    let perceived_dp = perceived - o.tread_v_px;
    assert!(
        (perceived_dp - dp_seen).abs() < 1e-4,
        "{perceived_dp} vs {dp_seen}"
    );
    assert!(perceived_dp < o.dp_px() - 5.0);
    // Without mud, or with it far from the grazing line, nothing changes.
    assert_eq!(
        perceived_floor_v(&g, 1, &p, &clean).unwrap(),
        clean.floor_v_px
    );
    let far = g
        .with_fills(vec![crate::tire::GrooveFill {
            groove: 1,
            angle_rad: OFF_TWI + 1.5,
            length_mm: 40.0,
            ramp_mm: 3.0,
            height_mm: fill_h,
        }])
        .unwrap();
    let of = outlines(&far, 1, &p).unwrap();
    assert_eq!(perceived_floor_v(&far, 1, &p, &of).unwrap(), of.floor_v_px);
}

#[test]
fn blob_on_the_tread_bar_bumps_the_outline_by_the_2d_tangent() {
    // Camera above a rib point of a cylinder; a sphere of radius a with
    // its centre 0.5·a outside the surface at the front: in the column
    // plane the outer tangent to its circle leaves the camera at
    // φ + asin(a/|S − C|) from the vertical, φ the direction of S.
    let g = geometry(6.0, 0.0);
    let h = 150.0;
    let y_rib = g.grooves()[1].wall_tops_mm[1] + 4.0;
    let centre = DVec3::new(0.0, 0.0, g.max_radius_mm());
    let r = g.surface_radius(y_rib);
    let intr = Intrinsics::from_hfov(1920, 1080, 65.0, [0.0; 5]).unwrap();
    let p = Pose {
        camera: Camera::look_down(intr, centre + DVec3::new(r, y_rib, h), Tilt::default()),
        wheel_centre: centre,
        wheel_angle: OFF_TWI,
        steer_rad: 0.0,
    };
    let a = 1.5;
    let sphere = Sphere {
        centre: centre + DVec3::new(r + 0.5 * a, y_rib, 0.0),
        radius_mm: a,
    };
    let bump = blob_bump(&g, &p, 4, &sphere, intr.cy).unwrap().unwrap();
    let phi = (0.5 * a).atan2(h);
    let beta = phi + (a / (0.5 * a).hypot(h)).asin();
    let expected = intr.fy * beta.tan();
    assert!(
        (bump.raise_px - expected).abs() < 1e-4,
        "{} vs {expected}",
        bump.raise_px
    );
    assert_eq!(bump.blob, 4);
    assert!((bump.u_px - intr.cx).abs() < 1e-6);
    assert!((bump.v_px - (intr.cy - expected)).abs() < 1e-4);
    assert!((bump.half_width_px - intr.fx * a / h).abs() < 0.05 * intr.fx * a / h);
    // Well above the grazing line it is seen against the tread: no bump.
    let up = 0.3_f64;
    let top = Sphere {
        centre: centre + DVec3::new((r + 0.5 * a) * up.cos(), y_rib, (r + 0.5 * a) * up.sin()),
        radius_mm: a,
    };
    assert!(blob_bump(&g, &p, 0, &top, intr.cy).unwrap().is_none());
}

#[test]
fn grazing_ray_touches_and_neighbours_miss_or_hit() {
    let g = geometry(6.0, 3.0);
    let tilt = Tilt {
        pitch: 0.003,
        yaw: -0.004,
        roll: 0.002,
    };
    let p = pose(
        &g,
        1,
        150.0,
        tilt,
        [-0.05, 0.01, 0.0005, -0.0003, 0.0],
        OFF_TWI,
    );
    let s = OutlineSolver::new(&g);
    let o = outlines(&g, 1, &p).unwrap();
    for (surf, v) in [
        (OutlineSurface::Crown, o.tread_v_px),
        (OutlineSurface::Tread(TwiMode::Off), o.bare_floor_v_px),
        (OutlineSurface::Tread(TwiMode::On), o.floor_v_px),
    ] {
        let at = s.pixel_clearance(&p, surf, o.u_px, v);
        assert!(
            at.abs() < 1e-5,
            "{surf:?}: clearance {at} mm at the outline"
        );
        // 0.05 px toward the road misses, 0.05 px toward the tire hits.
        assert!(s.pixel_clearance(&p, surf, o.u_px, v - 0.05) > 0.0);
        assert!(s.pixel_clearance(&p, surf, o.u_px, v + 0.05) < 0.0);
    }
    assert!(o.dp_px() > 10.0);
    assert_eq!(o.twi_raise_px(), 0.0);
}

#[test]
fn untilted_tread_line_is_at_the_principal_point() {
    let g = geometry(6.0, 3.0);
    let p = pose(&g, 1, 200.0, Tilt::default(), [0.0; 5], OFF_TWI);
    let o = outlines(&g, 1, &p).unwrap();
    let c = p.camera.intrinsics;
    assert!((o.u_px - c.cx).abs() < 1e-9);
    // Tangent to the crown at the camera's foot: the central row (the
    // crown curvature across y does not move it at the groove centre).
    assert!((o.tread_v_px - c.cy).abs() < 1e-3, "{}", o.tread_v_px);
}

#[test]
fn twi_at_grazing_point_raises_floor_to_the_plateau_outline() {
    let g = geometry(6.0, 3.0);
    let h = 150.0;
    let base = pose(&g, 1, h, Tilt::default(), [0.0; 5], OFF_TWI);
    let pt = perspective(&g, 1, &base, 1.6).unwrap();
    // Scan wheel angles around TWI 0's pass: the smallest dp equals the
    // raised-floor outline (the plateau covers the grazing point).
    let twi = g.groove_twis(1).next().copied().unwrap();
    let fr = g.grooves()[1].floor_radius_mm;
    let mut min_dp = f64::INFINITY;
    let mut raised_frames = 0;
    for k in -60..=60 {
        let alpha = twi.angle_rad + f64::from(k) * 0.5 / fr;
        let p = Pose {
            wheel_angle: alpha,
            steer_rad: 0.0,
            ..base
        };
        let o = outlines(&g, 1, &p).unwrap();
        min_dp = min_dp.min(o.dp_px());
        if o.twi_raise_px() > TWI_IN_VIEW_PX {
            raised_frames += 1;
        }
    }
    let expected = pt.dp_twi_px; // passenger TWIs are nominal
    assert!((min_dp - expected).abs() < 0.02, "{min_dp} vs {expected}");
    // The raise extends over tens of mm of arc (DESIGN.md), more than the
    // TWI's own 12 mm.
    assert!(f64::from(raised_frames) * 0.5 > 15.0, "{raised_frames}");
}

#[test]
fn depth_shallower_gives_smaller_dp() {
    let a = geometry(6.0, 3.0);
    let b = geometry(3.0, 3.0);
    let oa = outlines(
        &a,
        1,
        &pose(&a, 1, 150.0, Tilt::default(), [0.0; 5], OFF_TWI),
    )
    .unwrap();
    let ob = outlines(
        &b,
        1,
        &pose(&b, 1, 150.0, Tilt::default(), [0.0; 5], OFF_TWI),
    )
    .unwrap();
    assert!(ob.dp_px() < oa.dp_px() && ob.dp_px() > 0.0);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(12))]
    /// For any camera the scenarios allow, every outline is a grazing
    /// ray: zero clearance, a miss just towards the road, a hit just
    /// towards the tire.
    #[test]
    fn outlines_are_tangent_for_random_cameras(
        h in 100.0..300.0f64,
        depth in 1.7..8.0f64,
        tilt in proptest::array::uniform3(-0.01..0.01f64),
        k1 in -0.1..0.1f64,
        alpha in 0.0..std::f64::consts::TAU,
    ) {
        let g = geometry(depth, 3.0);
        let t = Tilt { pitch: tilt[0], yaw: tilt[1], roll: tilt[2] };
        let p = pose(&g, 2, h, t, [k1, 0.0, 0.0, 0.0, 0.0], alpha);
        let s = OutlineSolver::new(&g);
        let o = outlines(&g, 2, &p).unwrap();
        for (surf, v) in [
            (OutlineSurface::Crown, o.tread_v_px),
            (OutlineSurface::Tread(TwiMode::Off), o.bare_floor_v_px),
            (OutlineSurface::Tread(TwiMode::On), o.floor_v_px),
        ] {
            proptest::prop_assert!(s.pixel_clearance(&p, surf, o.u_px, v).abs() < 1e-5);
            proptest::prop_assert!(s.pixel_clearance(&p, surf, o.u_px, v - 0.05) > 0.0);
            proptest::prop_assert!(s.pixel_clearance(&p, surf, o.u_px, v + 0.05) < 0.0);
        }
        proptest::prop_assert!(o.floor_v_px <= o.bare_floor_v_px + RAISE_NOISE_PX);
        proptest::prop_assert!(o.tread_v_px < o.floor_v_px);
    }
}
