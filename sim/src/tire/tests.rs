#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use std::f64::consts::TAU;

use super::*;
use crate::SimError;
use crate::scene::MaterialId;

fn setup_i() -> TireGeometry {
    let spec = TireSpec::parse("205/50 R17").unwrap();
    let params = TreadParams::passenger(&spec, 6.0);
    TireGeometry::new(spec, params).unwrap()
}

#[test]
fn iso_size_maths() {
    let s = TireSpec::parse("205/50 R17").unwrap();
    assert_eq!(
        (s.section_width_mm, s.aspect_ratio, s.rim_in),
        (205.0, 50.0, 17.0)
    );
    assert!((s.sidewall_mm() - 102.5).abs() < 1e-12);
    assert!((s.outer_diameter_mm() - 636.8).abs() < 1e-9);
    let m = TireSpec::parse("185/60R14").unwrap();
    assert!((m.outer_diameter_mm() - (2.0 * 111.0 + 355.6)).abs() < 1e-9);
    let z = TireSpec::parse(" 225/50 ZR17 ").unwrap();
    assert!((z.outer_radius_mm() - 328.4).abs() < 1e-9);
}

#[test]
fn malformed_sizes_name_the_value() {
    for bad in [
        "205-50 R17",
        "205/50 17",
        "abc/50 R17",
        "205/ R17",
        "205/50 R",
        "20/50 R17",
        "205/50 R17x",
    ] {
        let e = TireSpec::parse(bad).unwrap_err();
        assert!(matches!(e, SimError::TireSize { .. }), "{bad}");
        assert!(e.to_string().contains(bad), "{e}");
    }
}

#[test]
fn groove_depth_and_twi_placement() {
    let g = setup_i();
    assert_eq!(g.grooves().len(), 4);
    for gi in 0..4 {
        assert!((g.groove_depth_mm(gi) - 6.0).abs() < 1e-9);
        let c = g.grooves()[gi].centre_mm;
        // Floor at the centre off a TWI, surface on the rib beside.
        let (r, m) = g.tread_radius(0.3, c, TwiMode::On);
        assert!((r - g.grooves()[gi].floor_radius_mm).abs() < 1e-12);
        assert_eq!(m, MaterialId::Groove);
        let twis: Vec<_> = g.groove_twis(gi).collect();
        assert_eq!(twis.len(), 6);
        for (k, t) in twis.iter().enumerate() {
            // Equally spaced.
            let expected = wrap_angle(TAU * k as f64 / 6.0);
            assert!((t.angle_rad - expected).abs() < 1e-12);
            let (r, m) = g.tread_radius(t.angle_rad, c, TwiMode::On);
            assert!((r - g.grooves()[gi].floor_radius_mm - 1.6).abs() < 1e-12);
            assert_eq!(m, MaterialId::Twi);
            // Half-way up the ramp, and zero beyond the TWI's length.
            let fr = g.grooves()[gi].floor_radius_mm;
            let mid_ramp = t.angle_rad + (6.0 - 1.25) / fr;
            assert!((g.twi_height(gi, mid_ramp) - 0.8).abs() < 1e-9);
            assert_eq!(g.twi_height(gi, t.angle_rad + 6.001 / fr), 0.0);
        }
    }
}

#[test]
fn twis_are_flush_at_the_legal_minimum() {
    let spec = TireSpec::parse("205/50 R17").unwrap();
    let mut params = TreadParams::passenger(&spec, 1.6);
    params.twi.heights_mm[1][0] = 1.65;
    let g = TireGeometry::new(spec, params).unwrap();
    let c = g.grooves()[1].centre_mm;
    let (r, _) = g.tread_radius(0.0, c, TwiMode::On);
    assert!(
        (r - g.surface_radius(c)).abs() < 1e-9,
        "TWI must not stand above the worn surface"
    );
}

#[test]
fn impossible_geometry_is_rejected() {
    let spec = TireSpec::parse("205/50 R17").unwrap();
    let deep = TreadParams::passenger(&spec, 9.0);
    let e = TireGeometry::new(spec.clone(), deep).unwrap_err();
    assert!(e.to_string().contains("tire.depth_mm"), "{e}");
    let mut wide = TreadParams::passenger(&spec, 6.0);
    wide.grooves.width_mm = 40.0;
    let e = TireGeometry::new(spec.clone(), wide).unwrap_err();
    assert!(e.to_string().contains("tire.grooves.width_mm"), "{e}");
    let mut fillet = TreadParams::passenger(&spec, 6.0);
    fillet.grooves.fillet_mm = 5.0;
    assert!(TireGeometry::new(spec, fillet).is_err());
}

#[test]
fn uneven_wear_tilts_the_groove_depths_linearly() {
    let spec = TireSpec::parse("205/50 R17").unwrap();
    let mut p = TreadParams::passenger(&spec, 6.0);
    p.wear_gradient_mm = 0.8;
    p.wear_reference_y_mm = p.grooves.centres_mm[1];
    let g = TireGeometry::new(spec.clone(), p.clone()).unwrap();
    let c: Vec<f64> = g.grooves().iter().map(|gr| gr.centre_mm).collect();
    let d: Vec<f64> = (0..4).map(|i| g.groove_depth_mm(i)).collect();
    // The reference (centred) groove keeps depth_mm, the last is 0.8 mm
    // deeper than the first, and depth is linear in the centre's y.
    assert!((d[1] - 6.0).abs() < 1e-12, "{d:?}");
    assert!((d[3] - d[0] - 0.8).abs() < 1e-12, "{d:?}");
    for i in 0..4 {
        let lin = 6.0 + 0.8 * (c[i] - c[1]) / (c[3] - c[0]);
        assert!((d[i] - lin).abs() < 1e-12, "groove {i}: {} vs {lin}", d[i]);
        // The floor stays where the new tread put it; the radius function
        // has it at the centre and the worn surface on the rib beside.
        let (r, m) = g.tread_radius(0.3, c[i], TwiMode::On);
        assert!((r - g.grooves()[i].floor_radius_mm).abs() < 1e-12);
        assert_eq!(m, MaterialId::Groove);
        // (Inner ribs: the shoulder ribs carry lateral grooves.)
        if i < 3 {
            let rib = g.grooves()[i].wall_tops_mm[1] + 1.0;
            let r = g.tread_radius(0.3, rib, TwiMode::Off).0;
            assert!(
                (r - g.surface_radius(rib)).abs() < 1e-12,
                "rib right of {i}: {r}"
            );
        }
    }
    // The wheel rests on the worn crown's highest point.
    let half = 0.5 * p.tread_width_mm;
    let sampled = (0..=2000)
        .map(|k| g.surface_radius(-half + p.tread_width_mm * f64::from(k) / 2000.0))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(g.max_radius_mm() >= sampled - 1e-12);
    assert!(g.max_radius_mm() - sampled < 1e-6);
    assert!(g.max_radius_mm() > g.surface_radius(0.0));
    // TWIs are still flush at 1.6 mm where the groove wears down to it.
    let mut flush = TreadParams::passenger(&spec, 1.7);
    flush.wear_gradient_mm = -0.3;
    flush.wear_reference_y_mm = flush.grooves.centres_mm[0];
    let gf = TireGeometry::new(spec.clone(), flush).unwrap();
    assert!(gf.groove_depth_mm(3) < 1.6);
    let c3 = gf.grooves()[3].centre_mm;
    let (r, _) = gf.tread_radius(0.0, c3, TwiMode::On);
    assert!((r - gf.surface_radius(c3)).abs() < 1e-12);
    check_mesh_exact(&g);
    // Impossible: the worn surface above the new tread, or one groove.
    let mut high = p.clone();
    high.wear_gradient_mm = 5.0;
    let e = TireGeometry::new(spec.clone(), high).unwrap_err();
    assert!(e.to_string().contains("tire.wear_gradient_mm"), "{e}");
    let mut one = p;
    one.grooves.centres_mm = vec![0.0];
    one.twi.heights_mm = vec![vec![1.6; 6]];
    let e = TireGeometry::new(spec, one).unwrap_err();
    assert!(e.to_string().contains("two grooves"), "{e}");
}

#[test]
fn fill_shows_in_the_visible_surface_and_mesh_but_not_in_the_rubber() {
    let g = setup_i();
    let gr = g.grooves()[1];
    let fill = GrooveFill {
        groove: 1,
        angle_rad: 0.5,
        length_mm: 40.0,
        ramp_mm: 3.0,
        height_mm: 2.0,
    };
    let g = g.with_fills(vec![fill]).unwrap();
    let c = gr.centre_mm;
    // On the plateau: the fill's top, material Fill; the rubber is the floor.
    let (r, m) = g.visible_radius(0.5, c, TwiMode::On);
    assert!((r - gr.floor_radius_mm - 2.0).abs() < 1e-12);
    assert_eq!(m, MaterialId::Fill);
    assert!((g.tread_radius(0.5, c, TwiMode::On).0 - gr.floor_radius_mm).abs() < 1e-12);
    assert!((g.groove_depth_mm(1) - 6.0).abs() < 1e-12);
    // Half-way up a ramp, beyond the stretch, and in another groove.
    let mid_ramp = 0.5 + (20.0 - 1.5) / gr.floor_radius_mm;
    assert!((g.fill_height(1, mid_ramp) - 1.0).abs() < 1e-9);
    assert_eq!(g.fill_height(1, 0.5 + 20.01 / gr.floor_radius_mm), 0.0);
    assert_eq!(g.fill_height(2, 0.5), 0.0);
    // Between the walls at the fill's height it spans the groove.
    let s = g.wall_offset_at_height(&gr, 2.0).unwrap();
    assert_eq!(
        g.visible_radius(0.5, c + 0.99 * s, TwiMode::On).1,
        MaterialId::Fill
    );
    let mesh = g.mesh();
    assert!(mesh.materials.contains(&(MaterialId::Fill as u8)));
    check_mesh_exact(&g);
    // A fill over a TWI covers it where it is higher.
    let over_twi = setup_i()
        .with_fills(vec![GrooveFill {
            angle_rad: 0.0,
            height_mm: 2.5,
            ..fill
        }])
        .unwrap();
    assert_eq!(
        over_twi.visible_radius(0.0, c, TwiMode::On).1,
        MaterialId::Fill
    );
    for bad in [
        GrooveFill { groove: 7, ..fill },
        GrooveFill {
            height_mm: 0.0,
            ..fill
        },
        GrooveFill {
            ramp_mm: 25.0,
            ..fill
        },
    ] {
        let e = setup_i().with_fills(vec![bad]).unwrap_err();
        assert!(e.to_string().contains("effects.fill"), "{e}");
    }
}

#[test]
fn silhouette_error_below_tolerance() {
    let g = setup_i();
    let e = g.max_silhouette_error_mm();
    assert!(e < SILHOUETTE_TOLERANCE_MM, "sagitta {e} mm");
    // And the mesh really is that close: chord midpoints of the crown row.
    let mesh = g.mesh();
    let mut worst = 0.0_f64;
    // The tread row nearest the crown centre.
    let y_row = mesh
        .positions
        .iter()
        .map(|p| p[1])
        .min_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap();
    let mut crown: Vec<(f64, f64)> = mesh
        .positions
        .iter()
        .filter(|p| p[1] == y_row)
        .map(|p| {
            (
                f64::from(p[2]).atan2(f64::from(p[0])),
                f64::from(p[0]).hypot(f64::from(p[2])),
            )
        })
        .collect();
    crown.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(crown.len() > 600);
    let r_true = g.surface_radius(f64::from(y_row));
    for w in crown.windows(2) {
        if (w[0].1 - r_true).abs() > 1e-3 || (w[1].1 - r_true).abs() > 1e-3 {
            continue; // a sipe or groove column
        }
        let da = w[1].0 - w[0].0;
        let mid = 0.5 * (w[0].1 + w[1].1) * (0.5 * da).cos();
        worst = worst.max(r_true - mid);
    }
    assert!(
        worst < SILHOUETTE_TOLERANCE_MM && worst > 0.0,
        "mesh chord error {worst}"
    );
}

#[test]
fn mesh_is_outward_and_reasonably_sized() {
    let g = setup_i();
    let mesh = g.mesh();
    let n = mesh.positions.len();
    assert!(n < 400_000, "{n} vertices");
    assert_eq!(mesh.normals.len(), n);
    assert_eq!(mesh.materials.len(), n);
    assert!(mesh.indices.iter().all(|&i| (i as usize) < n));
    // Crown vertices' normals point away from the axis, face winding agrees.
    let mut checked = 0;
    for t in mesh.indices.chunks(3).step_by(97) {
        let p: Vec<[f64; 3]> = t
            .iter()
            .map(|&i| mesh.positions[i as usize].map(f64::from))
            .collect();
        let u = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
        let v = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
        let nrm = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let all_tread = t
            .iter()
            .all(|&i| mesh.materials[i as usize] == MaterialId::Tread as u8);
        let radial = [p[0][0], 0.0, p[0][2]];
        let rlen = (radial[0] * radial[0] + radial[2] * radial[2]).sqrt();
        if all_tread && p.iter().all(|q| q[1].abs() < 10.0) && rlen > g.surface_radius(10.0) - 1e-3
        {
            let dot = nrm[0] * radial[0] + nrm[2] * radial[2];
            assert!(dot > 0.0, "inward face");
            let vn = mesh.normals[t[0] as usize];
            assert!(f64::from(vn[0]) * radial[0] + f64::from(vn[2]) * radial[2] > 0.0);
            checked += 1;
        }
    }
    assert!(checked > 10);
    for m in [
        MaterialId::Tread,
        MaterialId::Groove,
        MaterialId::Twi,
        MaterialId::Sidewall,
    ] {
        assert!(mesh.materials.contains(&(m as u8)), "{m:?} missing");
    }
}

#[test]
fn mesh_is_exact_at_features() {
    let spec = TireSpec::parse("225/50 R17").unwrap();
    let mut vertical = TreadParams::passenger(&spec, 3.2);
    vertical.grooves.draft_deg = 0.0;
    vertical.lateral.ribs = LateralRibs::All;
    vertical.sipes.per_pitch = 2;
    for g in [setup_i(), TireGeometry::new(spec, vertical).unwrap()] {
        check_mesh_exact(&g);
    }
}

fn check_mesh_exact(g: &TireGeometry) {
    let mesh = g.mesh();
    assert!(g.max_silhouette_error_mm() < SILHOUETTE_TOLERANCE_MM);
    // Every vertex on a tread row lies on the radius function evaluated
    // at (or beside) its own coordinates.
    let half = g.params.tread_width_mm / 2.0;
    let mut on_twi_top = 0;
    for (p, &m) in mesh.positions.iter().zip(&mesh.materials).step_by(7) {
        let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        if y.abs() > half - 1e-3 || m == MaterialId::Sidewall as u8 {
            continue;
        }
        let psi = z.atan2(x);
        let r = x.hypot(z);
        // The vertex must lie between the surface's one-sided values
        // around its (f32-rounded) coordinates: on it where smooth, on
        // the wall where the surface steps.
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for dp in [-1e-7, 0.0, 1e-7] {
            for dy in [-1e-5, 0.0, 1e-5] {
                let v = g.visible_radius(psi + dp, y + dy, TwiMode::On).0;
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        let ok = r > lo - 2e-4 && r < hi + 2e-4;
        assert!(ok, "vertex {p:?} off the surface");
        if m == MaterialId::Twi as u8 && (r - g.grooves()[0].floor_radius_mm - 1.6).abs() < 1e-3 {
            on_twi_top += 1;
        }
    }
    assert!(on_twi_top > 0);
    // Feature edges are vertices: each groove's wall tops on the worn
    // surface, and each TWI's plateau ends at plateau height.
    let has_vertex = |y: f64, psi: Option<f64>, r: f64| {
        mesh.positions.iter().any(|p| {
            let (x, py, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            (py - y).abs() < 1e-4
                && (x.hypot(z) - r).abs() < 1e-3
                && psi.is_none_or(|a| wrap_angle(z.atan2(x) - a).abs() < 1e-6)
        })
    };
    for (gi, gr) in g.grooves().iter().enumerate() {
        for y in gr.wall_tops_mm {
            assert!(
                has_vertex(y, None, g.surface_radius(y)),
                "groove {gi} wall top {y}"
            );
        }
        for t in g.groove_twis(gi) {
            let plateau = (0.5 * t.length_mm - t.ramp_mm) / gr.floor_radius_mm;
            for a in [t.angle_rad - plateau, t.angle_rad + plateau] {
                let top = (gr.floor_radius_mm + t.height_mm).min(g.surface_radius(gr.centre_mm));
                assert!(
                    has_vertex(gr.centre_mm, Some(a), top),
                    "TWI {} of groove {gi}",
                    t.index
                );
            }
        }
    }
}
