//! GPU render tests (lavapipe in CI): golden image, projection and pixel
//! conventions, shadow motion, mask and depth against an analytic ray cast.
//! All tests share one device (`render_support::gpu`).
#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests

mod render_support;

use glam::{DVec2, DVec3};
use render_support::*;
use tireeye_sim::assets::{ARCH_FILE, ArchPlacement, assets_dir, wheel_arch};
use tireeye_sim::camera::{Camera, Tilt};
use tireeye_sim::render::{RenderOptions, RenderedFrame, Renderer};
use tireeye_sim::road::{RoadKind, road_texture};
use tireeye_sim::scene::{Light, MaterialId, Mesh};

const W: u32 = 320;
const H: u32 = 180;
/// A phone-class lens: mild barrel plus a little tangential distortion.
const DIST: [f64; 5] = [-0.08, 0.02, 0.0015, -0.001, 0.0];

fn renderer(opts: RenderOptions) -> Renderer {
    Renderer::with_context(gpu().clone(), &opts).unwrap()
}

fn opts(supersample: u32) -> RenderOptions {
    RenderOptions {
        width: W,
        height: H,
        supersample,
        write_mask: true,
        write_depth: true,
        shadow_map_size: 1024,
    }
}

fn sunny(elevation_deg: f64, azimuth_deg: f64) -> Light {
    Light {
        sun_dir: sun_dir(elevation_deg, azimuth_deg),
        sun_intensity: 1.0,
        ambient: 0.35,
        exposure: 2.5,
        illuminator: 0.0,
    }
}

#[test]
fn golden_tire_like_scene_with_arch() {
    let tire = TireLike::default();
    let cam = wheel_well_camera(
        &tire,
        W,
        H,
        150.0,
        DIST,
        Tilt {
            pitch: 0.01,
            yaw: 0.0,
            roll: 0.0,
        },
    );
    let centre = DVec3::new(0.0, 0.0, tire.radius_mm);
    let place = ArchPlacement::new(centre, tire.radius_mm, tire.width_mm)
        .enclosing_camera(cam.centre_world());
    let arch = wheel_arch(&assets_dir().join(ARCH_FILE), &place).unwrap();
    let road = road_texture(RoadKind::Asphalt, 42, 256, 1.0);
    let mut r = renderer(RenderOptions {
        write_depth: false,
        ..opts(1)
    });
    r.load_sequence(&sequence(tire.mesh(720, 8), vec![arch], road))
        .unwrap();
    // Low sun from behind-left: the arch's edge shadows part of the view.
    let f = r.render(&frame(cam, &tire, sunny(30.0, 150.0))).unwrap();
    check_golden("tire_like_arch_320x180", &f, 4, 0.995);
}

/// Sub-pixel edge position of a step along a line of linear intensities:
/// `inside` is the index of a pixel fully inside, the others run outwards.
fn edge_from_coverage(values: &[f64], fg: f64, bg: f64) -> f64 {
    values
        .iter()
        .map(|v| ((v - bg) / (fg - bg)).clamp(0.0, 1.0))
        .sum()
}

/// Image x of the projected world segment p0→p1 at image row v (bisection
/// along the segment; the projection's y is monotonic along it).
fn crossing(cam: &Camera, p0: DVec3, p1: DVec3, v: f64, along_x: bool) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    let coord = |s: f64| {
        let p = cam.project(p0 + (p1 - p0) * s).unwrap();
        if along_x { (p.y, p.x) } else { (p.x, p.y) }
    };
    let increasing = coord(1.0).0 > coord(0.0).0;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if (coord(mid).0 < v) == increasing {
            lo = mid
        } else {
            hi = mid
        }
    }
    coord(0.5 * (lo + hi)).1
}

/// Renders a bright square on a dark road and compares its anti-aliased
/// edges with `Camera::project`: checks K, R, t, distortion, the pixel-centre
/// convention and that coverage is integrated in linear light.
fn square_edge_errors(supersample: u32, dist: [f64; 5], tilt: Tilt) -> Vec<f64> {
    let tire = TireLike::default();
    let cam = wheel_well_camera(&tire, W, H, 150.0, dist, tilt);
    let c = cam.centre_world();
    let (x0, x1, y0, y1, z) = (c.x - 60.0, c.x + 45.0, c.y - 80.0, c.y + 70.0, 0.5);
    let square = Mesh {
        positions: vec![
            [x0 as f32, y0 as f32, z],
            [x1 as f32, y0 as f32, z],
            [x1 as f32, y1 as f32, z],
            [x0 as f32, y1 as f32, z],
        ],
        normals: vec![[0.0, 0.0, 1.0]; 4],
        materials: vec![MaterialId::Debris as u8; 4],
        indices: vec![0, 1, 2, 0, 2, 3],
    };
    let mut seq = sequence(Mesh::default(), vec![square], flat_road(26));
    seq.albedo[MaterialId::Debris as usize] = [0.7, 0.7, 0.7];
    let mut r = renderer(RenderOptions {
        write_mask: false,
        write_depth: false,
        ..opts(supersample)
    });
    r.load_sequence(&seq).unwrap();
    let light = Light {
        sun_dir: DVec3::Z,
        sun_intensity: 0.0,
        ambient: 1.0,
        exposure: 1.0,
        illuminator: 0.0,
    };
    let f = r.render(&frame(cam, &tire, light)).unwrap();
    let lin = |x: usize, y: usize| srgb_to_linear(f.rgb[(y * W as usize + x) * 3 + 1]);
    let (fg, bg) = (0.7, 26.0 / 255.0);
    let centre_px = cam
        .project(DVec3::new(0.5 * (x0 + x1), 0.5 * (y0 + y1), z as f64))
        .unwrap();
    let (mx, my) = (centre_px.x.round() as usize, centre_px.y.round() as usize);
    let mut errors = Vec::new();
    // Rows: the left edge is world y1 (image x = −y), the right edge y0.
    for v in (my - 20)..=(my + 20) {
        let vf = v as f64;
        let left = crossing(
            &cam,
            DVec3::new(x0, y1, z as f64),
            DVec3::new(x1, y1, z as f64),
            vf,
            true,
        );
        let right = crossing(
            &cam,
            DVec3::new(x0, y0, z as f64),
            DVec3::new(x1, y0, z as f64),
            vf,
            true,
        );
        let a = left.floor() as usize - 4;
        let b = right.ceil() as usize + 4;
        let left_vals: Vec<f64> = (a..=mx).map(|x| lin(x, v)).collect();
        let right_vals: Vec<f64> = (mx..=b).map(|x| lin(x, v)).collect();
        let e_left = mx as f64 + 0.5 - edge_from_coverage(&left_vals, fg, bg);
        let e_right = mx as f64 - 0.5 + edge_from_coverage(&right_vals, fg, bg);
        errors.push(e_left - left);
        errors.push(e_right - right);
    }
    // Columns: the top edge is world x1 (image y = −x), the bottom x0.
    for u in (mx - 30)..=(mx + 30) {
        let uf = u as f64;
        let top = crossing(
            &cam,
            DVec3::new(x1, y0, z as f64),
            DVec3::new(x1, y1, z as f64),
            uf,
            false,
        );
        let bottom = crossing(
            &cam,
            DVec3::new(x0, y0, z as f64),
            DVec3::new(x0, y1, z as f64),
            uf,
            false,
        );
        let a = top.floor() as usize - 4;
        let b = bottom.ceil() as usize + 4;
        let top_vals: Vec<f64> = (a..=my).map(|y| lin(u, y)).collect();
        let bottom_vals: Vec<f64> = (my..=b).map(|y| lin(u, y)).collect();
        errors.push(my as f64 + 0.5 - edge_from_coverage(&top_vals, fg, bg) - top);
        errors.push(my as f64 - 0.5 + edge_from_coverage(&bottom_vals, fg, bg) - bottom);
    }
    errors
}

fn summarise(errors: &[f64]) -> (f64, f64, f64) {
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let mean_abs = errors.iter().map(|e| e.abs()).sum::<f64>() / n;
    let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    (mean, mean_abs, max)
}

#[test]
fn square_edges_match_camera_project_subpixel() {
    let tilt = Tilt {
        pitch: 0.03,
        yaw: -0.02,
        roll: 0.05,
    };
    let (mean, mean_abs, max) = summarise(&square_edge_errors(4, DIST, tilt));
    eprintln!(
        "supersample 4, distorted: bias {mean:+.4} px, mean |e| {mean_abs:.4} px, max {max:.4} px"
    );
    assert!(
        mean.abs() < 0.02 && mean_abs < 0.04 && max < 0.1,
        "edge errors {mean} {mean_abs} {max}"
    );
    let (mean, mean_abs, max) = summarise(&square_edge_errors(1, [0.0; 5], tilt));
    eprintln!(
        "4x MSAA only, undistorted: bias {mean:+.4} px, mean |e| {mean_abs:.4} px, max {max:.4} px"
    );
    assert!(
        mean.abs() < 0.03 && mean_abs < 0.08 && max < 0.2,
        "edge errors {mean} {mean_abs} {max}"
    );
}

/// Mean linear luminance of road pixels in image columns [x0, x1).
fn road_luminance(f: &RenderedFrame, x0: u32, x1: u32) -> f64 {
    let mask = f.mask.as_ref().unwrap();
    let (mut sum, mut n) = (0.0, 0usize);
    for y in H / 2..H {
        for x in x0..x1 {
            let i = (y * W + x) as usize;
            if mask[i] == MaterialId::Road as u8 {
                sum += srgb_to_linear(f.rgb[i * 3 + 1]);
                n += 1;
            }
        }
    }
    assert!(n > 100, "too few road pixels ({n}) in columns {x0}..{x1}");
    sum / n as f64
}

#[test]
fn tire_shadow_follows_the_sun_azimuth() {
    let tire = TireLike::default();
    // High enough that the road beside the tire shows in the image's lower half.
    let cam = wheel_well_camera(&tire, W, H, 300.0, [0.0; 5], Tilt::default());
    let mut r = renderer(RenderOptions {
        write_depth: false,
        ..opts(1)
    });
    r.load_sequence(&sequence(tire.mesh(360, 4), vec![], flat_road(90)))
        .unwrap();
    // Sun from the left (+y, image left) casts the tire's shadow to the
    // image right, and vice versa.
    let from_left = r.render(&frame(cam, &tire, sunny(35.0, 90.0))).unwrap();
    let from_right = r.render(&frame(cam, &tire, sunny(35.0, -90.0))).unwrap();
    let (l1, r1) = (
        road_luminance(&from_left, 0, W / 6),
        road_luminance(&from_left, 5 * W / 6, W),
    );
    let (l2, r2) = (
        road_luminance(&from_right, 0, W / 6),
        road_luminance(&from_right, 5 * W / 6, W),
    );
    eprintln!("sun from +y: left {l1:.3} right {r1:.3}; from -y: left {l2:.3} right {r2:.3}");
    assert!(r1 < 0.6 * l1, "sun from +y: right side should be shadowed");
    assert!(l2 < 0.6 * r2, "sun from -y: left side should be shadowed");
    // The lit sides agree (same sun elevation).
    assert!((l1 - r2).abs() < 0.05 * l1);
}

#[test]
fn mask_and_depth_match_the_analytic_ray_cast() {
    let tire = TireLike::default();
    let tilt = Tilt {
        pitch: 0.02,
        yaw: 0.015,
        roll: -0.02,
    };
    let cam = wheel_well_camera(&tire, W, H, 120.0, DIST, tilt);
    let mut r = renderer(opts(1));
    r.load_sequence(&sequence(tire.mesh(2048, 4), vec![], flat_road(90)))
        .unwrap();
    let f = r.render(&frame(cam, &tire, sunny(50.0, 30.0))).unwrap();
    let (mask, depth) = (f.mask.as_ref().unwrap(), f.depth.as_ref().unwrap());
    let centre = DVec3::new(0.0, 0.0, tire.radius_mm);
    let origin = cam.centre_world();
    let (mut agree, mut depth_ok, mut counts) = (0usize, 0usize, [0usize; 8]);
    for y in 0..H {
        for x in 0..W {
            let i = (y * W + x) as usize;
            let dir = cam.ray_world(DVec2::new(f64::from(x), f64::from(y)));
            let (t, m) = tire.ray_cast(centre, origin, dir);
            counts[mask[i] as usize] += 1;
            if mask[i] == m as u8 {
                agree += 1;
            }
            if (f64::from(depth[i]) - t).abs() < 0.05 {
                depth_ok += 1;
            }
        }
    }
    let n = (W * H) as f64;
    eprintln!(
        "mask agreement {:.4}, depth within 0.05 mm {:.4}, counts {counts:?}",
        agree as f64 / n,
        depth_ok as f64 / n
    );
    for m in [MaterialId::Tread, MaterialId::Groove, MaterialId::Road] {
        assert!(counts[m as usize] > 200, "{m:?} barely visible: {counts:?}");
    }
    assert!(
        agree as f64 / n > 0.99,
        "mask agreement {}",
        agree as f64 / n
    );
    assert!(
        depth_ok as f64 / n > 0.98,
        "depth agreement {}",
        depth_ok as f64 / n
    );
}

#[test]
fn pipelined_frames_come_back_in_order() {
    let tire = TireLike::default();
    let cam = wheel_well_camera(&tire, W, H, 150.0, [0.0; 5], Tilt::default());
    let mut r = renderer(RenderOptions {
        write_mask: false,
        write_depth: false,
        ..opts(1)
    });
    r.load_sequence(&sequence(
        tire.mesh(360, 4),
        vec![],
        road_texture(RoadKind::Paving, 1, 256, 1.0),
    ))
    .unwrap();
    // The road moves by a paver per frame: each frame differs, and
    // submitting five before collecting (more than the readback slots)
    // still returns them in order.
    let frames: Vec<_> = (0..5)
        .map(|i| {
            let mut f = frame(cam, &tire, sunny(40.0, 20.0));
            f.road_offset = DVec2::new(37.0 * f64::from(i), 0.0);
            f
        })
        .collect();
    let sync: Vec<RenderedFrame> = frames.iter().map(|f| r.render(f).unwrap()).collect();
    for f in &frames {
        r.submit(f).unwrap();
    }
    assert_eq!(r.in_flight(), 5);
    for (i, expect) in sync.iter().enumerate() {
        let got = r.collect().unwrap();
        assert_eq!(&got, expect, "frame {i} out of order or different");
    }
    assert!(r.collect().is_err(), "nothing left in flight");
    assert_ne!(sync[0].rgb, sync[1].rgb);
}

#[test]
fn wrong_resolution_and_missing_sequence_are_errors() {
    let tire = TireLike::default();
    let mut r = renderer(opts(1));
    let cam = wheel_well_camera(&tire, W, H, 150.0, [0.0; 5], Tilt::default());
    assert!(
        r.submit(&frame(cam, &tire, sunny(40.0, 0.0))).is_err(),
        "no sequence loaded"
    );
    r.load_sequence(&sequence(tire.mesh(64, 1), vec![], flat_road(90)))
        .unwrap();
    let other = wheel_well_camera(&tire, 2 * W, H, 150.0, [0.0; 5], Tilt::default());
    let err = r
        .submit(&frame(other, &tire, sunny(40.0, 0.0)))
        .unwrap_err();
    assert!(err.to_string().contains("640"), "{err}");
    let mut bad = tire.mesh(64, 1);
    bad.indices.push(1_000_000);
    assert!(
        r.load_sequence(&sequence(bad, vec![], flat_road(90)))
            .is_err()
    );
}

/// 8-bit sRGB → linear light.
fn linear(v: u8) -> f64 {
    let c = f64::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[test]
fn jittered_single_sample_subframes_average_to_the_multisampled_frame() {
    use tireeye_sim::effects::motion_blur::subframe_jitter;
    let tire = TireLike::default();
    let cam = wheel_well_camera(&tire, W, H, 150.0, DIST, Tilt::default());
    let road = road_texture(RoadKind::Asphalt, 42, 256, 1.0);
    let mut r = renderer(opts(1));
    r.load_sequence(&sequence(tire.mesh(720, 8), vec![], road))
        .unwrap();
    let scene = frame(cam, &tire, sunny(30.0, 150.0));
    let ms = r.render(&scene).unwrap();
    // Five sub-frames of a still scene: the middle multisampled, four
    // jittered over the 4× pattern.
    let subs: Vec<RenderedFrame> = (0..5)
        .map(|i| r.render_subframe(&scene, subframe_jitter(5, i)).unwrap())
        .collect();
    assert_eq!(subs[2].rgb, ms.rgb, "the middle sub-frame is the frame");
    assert_eq!(subs[2].mask, ms.mask);
    let jittered: Vec<&RenderedFrame> = subs
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != 2)
        .map(|(_, f)| f)
        .collect();
    // Mean |difference| in linear light, and the share of channels more
    // than 4 % of full scale apart, against the multisampled frame.
    let compare = |img: &dyn Fn(usize) -> f64| {
        let n = ms.rgb.len();
        let diffs: Vec<f64> = (0..n).map(|k| (img(k) - linear(ms.rgb[k])).abs()).collect();
        let mean = diffs.iter().sum::<f64>() / n as f64;
        let far = diffs.iter().filter(|d| **d > 0.04).count() as f64 / n as f64;
        (mean, far)
    };
    let average = |k: usize| jittered.iter().map(|f| linear(f.rgb[k])).sum::<f64>() / 4.0;
    let (avg_mean, avg_far) = compare(&average);
    let (one_mean, one_far) = compare(&|k: usize| linear(jittered[0].rgb[k]));
    eprintln!(
        "average of 4: mean {avg_mean:.5} far {avg_far:.5}; one: mean {one_mean:.5} far {one_far:.5}"
    );
    assert!(
        avg_mean < 0.003 && avg_far < 0.001,
        "4 jittered renders against 4× MSAA: mean {avg_mean}, far {avg_far}"
    );
    assert!(
        one_far > 10.0 * avg_far && one_mean > 2.0 * avg_mean,
        "one single-sample render aliases (far {one_far}, mean {one_mean}) where \
         the average does not (far {avg_far}, mean {avg_mean})"
    );
    // Each jitter samples elsewhere: no two jittered renders are equal.
    for (a, b) in [(0, 1), (1, 2), (2, 3)] {
        assert_ne!(jittered[a].rgb, jittered[b].rgb);
    }
}
