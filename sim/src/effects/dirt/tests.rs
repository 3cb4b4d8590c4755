#![allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]

use super::*;

#[test]
fn dust_off_keeps_the_albedo_and_on_has_the_mean_coverage() {
    let off = DustField::new(&DustConfig::default(), 1).unwrap();
    let p = DVec3::new(300.0, 20.0, -5.0);
    assert_eq!(off.albedo_at([0.04; 3], p), [0.04; 3]);
    let cfg = DustConfig {
        coverage: 0.4,
        ..DustConfig::default()
    };
    let f = DustField::new(&cfg, 1).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let n = 20_000;
    let (mut sum, mut lo, mut hi) = (0.0, 1.0f64, 0.0f64);
    for _ in 0..n {
        let q = DVec3::new(
            rng.random::<f64>(),
            rng.random::<f64>(),
            rng.random::<f64>(),
        ) * 2000.0;
        let c = f.coverage_at(q);
        sum += c;
        lo = lo.min(c);
        hi = hi.max(c);
    }
    let mean = sum / f64::from(n);
    assert!((mean - 0.4).abs() < 0.02, "mean coverage {mean}");
    assert!(lo < 0.3 && hi > 0.5, "varies over the tread: {lo}..{hi}");
    // Smooth: nearby points have nearly the same coverage.
    let (c0, c1) = (f.coverage_at(p), f.coverage_at(p + DVec3::splat(0.01)));
    assert!((c0 - c1).abs() < 0.01);
    // Dust lightens black rubber.
    assert!(f.albedo_at([0.04; 3], p)[0] > 0.04);
    assert_eq!(f, DustField::new(&cfg, 1).unwrap());
    assert_ne!(
        f.coverage_at(p),
        DustField::new(&cfg, 2).unwrap().coverage_at(p)
    );
}

#[test]
fn wet_mask_has_patches_wraps_and_darkens() {
    let cfg = WetConfig {
        patches: 3,
        ..WetConfig::default()
    };
    let (w, h, texel) = (128u32, 96u32, 4.0);
    let m = wet_mask(&cfg, w, h, texel, 5).unwrap();
    let frac = m.wet_fraction();
    assert!(frac > 0.02 && frac < 0.9, "wet fraction {frac}");
    assert!(m.wetness.iter().all(|&v| (0.0..=1.0).contains(&v)));
    assert_eq!(m, wet_mask(&cfg, w, h, texel, 5).unwrap());
    assert_ne!(m, wet_mask(&cfg, w, h, texel, 6).unwrap());
    assert_eq!(
        wet_mask(&WetConfig::default(), w, h, texel, 5)
            .unwrap()
            .wet_fraction(),
        0.0
    );
    // One patch centred anywhere: its area matches πr² (wrapping keeps
    // all of it in the texture).
    let one = WetConfig {
        patches: 1,
        radius_min_mm: 60.0,
        radius_max_mm: 60.0,
        edge_mm: 0.0,
        ..cfg
    };
    for seed in 0..4 {
        let m = wet_mask(&one, w, h, texel, seed).unwrap();
        let area_mm2 = m.wet_fraction() * f64::from(w * h) * texel * texel;
        let disc = std::f64::consts::PI * 60.0 * 60.0;
        assert!(
            area_mm2 >= disc * 0.95 && area_mm2 <= disc * 2.0,
            "area {area_mm2} vs {disc}"
        );
    }
    // Darkening.
    let mut road = RoadTexture {
        width: w,
        height: h,
        texel_mm: texel,
        rgba: vec![200; (w * h * 4) as usize],
    };
    wet_road(&mut road, &m, &cfg).unwrap();
    for (px, &wv) in road.rgba.chunks_exact(4).zip(&m.wetness) {
        if wv == 1.0 {
            assert_eq!(px[..3], [100, 100, 100]);
        } else if wv == 0.0 {
            assert_eq!(px[..3], [200, 200, 200]);
        }
    }
    assert!((cfg.specular(1.0) - 1.0).abs() < 1e-6 && cfg.specular(0.0) == 0.0);
    for (px, &wv) in road.rgba.chunks_exact(4).zip(&m.wetness) {
        let expected = (255.0 * (1.0 - wv)).round() as u8;
        assert_eq!(px[3], expected);
    }
    assert!(road.rgba.chunks_exact(4).any(|p| p[3] == 0));
    assert!(road.rgba.chunks_exact(4).any(|p| p[3] == 255));
    let wrong = WetMask {
        width: 2,
        height: 2,
        wetness: vec![0.0; 4],
    };
    assert!(wet_road(&mut road, &wrong, &cfg).is_err());
}

#[test]
fn fills_and_blobs_are_seeded_and_placed_where_asked() {
    let cfg = FillConfig {
        stretches: 6,
        grazing_fraction: 0.5,
        ..FillConfig::default()
    };
    let (vis, graz) = ((-0.4, 0.4), (0.05, 0.07));
    let f = place_fills(&cfg, vis, graz, 9).unwrap();
    assert_eq!(f, place_fills(&cfg, vis, graz, 9).unwrap());
    assert_ne!(f, place_fills(&cfg, vis, graz, 10).unwrap());
    assert_eq!(f.iter().filter(|p| p.at_grazing).count(), 3);
    for p in &f {
        let (a0, a1) = if p.at_grazing { graz } else { vis };
        assert!(p.angle_rad >= a0 && p.angle_rad <= a1);
        assert!((20.0..=60.0).contains(&p.length_mm) && p.height_mm == 2.0);
    }
    assert!(
        place_fills(&FillConfig::default(), vis, graz, 9)
            .unwrap()
            .is_empty()
    );
    let bad = FillConfig {
        ramp_mm: 15.0,
        length_min_mm: 20.0,
        ..cfg
    };
    assert!(matches!(
        bad.validate(),
        Err(EffectError::InvalidParameter {
            name: "length_min_mm",
            ..
        })
    ));
    let d = TreadDebrisConfig {
        count: 30,
        ..TreadDebrisConfig::default()
    };
    let ribs = RibSpan {
        left_mm: (-40.0, -22.0),
        right_mm: (-12.0, 12.0),
    };
    let surf = |y: f64| 310.0 - 0.001 * y * y;
    let b = place_tread_debris(&d, &ribs, &surf, vis, graz, 4).unwrap();
    assert_eq!(
        b,
        place_tread_debris(&d, &ribs, &surf, vis, graz, 4).unwrap()
    );
    assert_eq!(b.iter().filter(|p| p.at_grazing).count(), 15);
    let (mut left, mut right) = (0, 0);
    for p in &b {
        let h = 0.5 * p.size_mm;
        let on_left = p.y_mm - h >= -34.0 - 1e-9 && p.y_mm + h <= -22.0 + 1e-9;
        let on_right = p.y_mm - h >= -12.0 - 1e-9 && p.y_mm + h <= 0.0 + 1e-9;
        assert!(on_left || on_right, "{p:?} off the ribs within reach");
        left += usize::from(on_left);
        right += usize::from(on_right);
        let sunk = surf(p.y_mm) - (p.radius_mm - h);
        assert!((sunk - BLOB_EMBED_FRACTION * p.size_mm).abs() < 1e-9);
        let c = p.centre_tire_mm();
        assert!((c.x.hypot(c.z) - p.radius_mm).abs() < 1e-9);
        assert!((c.z.atan2(c.x) - p.angle_rad).abs() < 1e-12);
    }
    assert!(left > 0 && right > 0);
}

#[test]
fn stones_sit_on_the_groove_floor() {
    let cfg = StoneConfig {
        count: 40,
        size_max_mm: 12.0,
        ..StoneConfig::default()
    };
    let groove = GrooveSpec {
        centre_y_mm: 15.0,
        width_mm: 10.0,
        floor_radius_mm: 300.0,
    };
    let (vis, graz) = ((-0.5, 0.5), (0.1, 0.12));
    let s = place_stones(&cfg, &groove, vis, graz, 3).unwrap();
    assert_eq!(s.len(), 40);
    assert_eq!(s.iter().filter(|p| p.at_grazing).count(), 20);
    for p in &s {
        assert!(p.size_mm >= 2.0 && p.size_mm <= 10.0, "{p:?}");
        assert!(
            (p.y_mm - 15.0).abs() + 0.5 * p.size_mm <= 5.0 + 1e-9,
            "outside the walls: {p:?}"
        );
        assert!((p.radius_mm - (300.0 + 0.5 * p.size_mm)).abs() < 1e-12);
        let (a0, a1) = if p.at_grazing { graz } else { vis };
        assert!(p.angle_rad >= a0 && p.angle_rad <= a1, "{p:?}");
        let c = p.centre_tire_mm();
        assert!((c.x.hypot(c.z) - p.radius_mm).abs() < 1e-9 && c.y == p.y_mm);
    }
    assert_eq!(s, place_stones(&cfg, &groove, vis, graz, 3).unwrap());
    assert!(place_stones(&cfg, &groove, (1.0, 0.0), graz, 3).is_err());
    assert!(
        place_stones(&StoneConfig::default(), &groove, vis, graz, 3)
            .unwrap()
            .is_empty()
    );
}
