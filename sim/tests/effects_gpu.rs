//! The effects through the whole pipeline (scenario → model →
//! renderer → sensor pipeline → dataset files) on small images (lavapipe in
//! CI): effects off leave the render unchanged, noise adds the model's
//! variance, motion blur grows with speed × exposure, soiling lowers the
//! contrast, JPEG is written as `.jpg`, and the same seed gives the same
//! bytes.
#![allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests

mod render_support;

use std::path::Path;

use render_support::gpu;
use tireeye_sim::effects::LinearImage;
use tireeye_sim::effects::sensor::{Developed, noise_variance};
use tireeye_sim::io::dataset::{RenderRequest, render_dataset, render_options, sequence_scene};
use tireeye_sim::model::SceneModel;
use tireeye_sim::pipeline::{SensorPipeline, frame_seed};
use tireeye_sim::render::{RenderedFrame, Renderer};
use tireeye_sim::scenario::Scenario;

/// Setup I at 160×90, one sequence of four frames, fixed draws.
const BASE: &str = r#"
seed = 7
sequences = 1
[camera]
width = 160
height = 90
hfov_deg = 65.0
height_mm = 150.0
[motion]
speed_kmh = 0.6
frames = 4
twi_pass_at = 0.5
[render]
supersample = 1
"#;

fn scenario(extra: &str) -> Scenario {
    Scenario::parse(&format!("{BASE}\n{extra}"), Path::new("fx.toml")).unwrap()
}

/// Renders frame `frame` of sequence 0 and develops it.
fn develop(text: &str, frame: usize) -> (Developed, RenderedFrame, SensorPipeline) {
    develop_with(BASE, text, frame)
}

fn develop_with(
    base: &str,
    text: &str,
    frame: usize,
) -> (Developed, RenderedFrame, SensorPipeline) {
    let p = Scenario::parse(&format!("{base}\n{text}"), Path::new("fx.toml"))
        .unwrap()
        .sequence(0)
        .unwrap();
    let model = SceneModel::new(&p).unwrap();
    let mut r = Renderer::with_context(gpu().clone(), &render_options(&p)).unwrap();
    r.load_sequence(&sequence_scene(&model).unwrap()).unwrap();
    let pipe = SensorPipeline::new(&model).unwrap();
    let subs: Vec<RenderedFrame> = pipe
        .subframe_renders(&model, frame)
        .iter()
        .map(|&(t, jitter)| r.render_subframe(&model.subframe_scene(t), jitter).unwrap())
        .collect();
    let plain = r.render(&model.frame(frame).unwrap().0).unwrap();
    let d = pipe.develop(&subs, frame_seed(p.seed, frame)).unwrap();
    (d, plain, pipe)
}

fn linear(rgb: &[u8]) -> Vec<f64> {
    let img = LinearImage::from_srgb8_rgb(160, 90, rgb).unwrap();
    img.data.iter().map(|&v| f64::from(v)).collect()
}

/// Energy of vertical green-channel differences over the road band at the top
/// of the 160x90 frame: rolling moves the road along the image's vertical
/// axis, so motion blur lowers exactly these differences, while the tire's
/// outline (which barely moves) would swamp a whole-frame measure.
fn gradient_energy(rgb: &[u8]) -> f64 {
    const W: usize = 160;
    const ROAD_ROWS: usize = 30;
    let mut e = 0.0;
    for y in 0..ROAD_ROWS {
        for x in 0..W {
            let i = (y * W + x) * 3 + 1;
            e += (f64::from(rgb[i]) - f64::from(rgb[i + W * 3])).powi(2);
        }
    }
    e
}

#[test]
fn effects_off_leave_the_setup_i_render_unchanged() {
    let (d, plain, pipe) = develop("", 1);
    assert!(pipe.is_identity());
    assert!(d.jpeg().is_none());
    assert_eq!(d.image().unwrap().as_raw(), &plain.rgb);
    // Switched-off sections are off too.
    let (d2, _, _) = develop(
        "[effects.noise]\nenabled = false\n[effects.jpeg]\nenabled = false\n",
        1,
    );
    assert_eq!(d2.image().unwrap().as_raw(), &plain.rgb);
}

#[test]
fn noise_adds_the_model_variance_and_is_seeded() {
    // Dim light (high ISO), the render brightened back by its exposure.
    let text = "[effects.noise]\nfull_well_e = 400.0\n[light]\nambient = 0.02\nexposure = 50.0\n";
    let (d, plain, pipe) = develop(text, 2);
    let gain = pipe.exposure().gain;
    assert!(gain > 1.0, "dim light raises the ISO: {gain}");
    let clean = linear(&plain.rgb);
    let noisy = linear(d.image().unwrap().as_raw());
    // Pixels far from black, where clipping at 0 does not cut the noise.
    let keep: Vec<usize> = (0..clean.len())
        .filter(|&i| clean[i] > 0.03 && clean[i] < 0.9)
        .collect();
    assert!(keep.len() > 1000, "{} bright pixels", keep.len());
    let n = keep.len() as f64;
    let diff: Vec<f64> = keep.iter().map(|&i| noisy[i] - clean[i]).collect();
    let mean = diff.iter().sum::<f64>() / n;
    let measured = diff.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    let cfg = tireeye_sim::effects::sensor::NoiseConfig {
        enabled: true,
        full_well_e: 400.0,
        ..Default::default()
    };
    let expected = keep
        .iter()
        .map(|&i| noise_variance(clean[i], gain, &cfg))
        .sum::<f64>()
        / n;
    let ratio = measured / expected;
    assert!(
        (0.75..1.35).contains(&ratio),
        "measured {measured} vs model {expected}"
    );
    // Same seed, same frame: same bytes; another frame: other noise.
    let (again, _, _) = develop(text, 2);
    assert_eq!(again, d);
    let (other, plain3, _) = develop(text, 3);
    let (o_img, o_clean) = (linear(other.image().unwrap().as_raw()), linear(&plain3.rgb));
    let o: Vec<f64> = keep.iter().map(|&i| o_img[i] - o_clean[i]).collect();
    assert!(o.iter().zip(&diff).any(|(a, b)| (a - b).abs() > 1e-3));
}

#[test]
fn motion_blur_grows_with_speed_times_exposure() {
    // Rolling: the road moves across the image (the tread at the grazing
    // point moves mostly along the line of sight).
    let roll = BASE.replace("frames = 4", "frames = 4\nmode = \"roll\"");
    let fx = "[effects.exposure]\nexposure_s = 0.0333\n[effects.motion_blur]\nmax_subframes = 8\n";
    let slow = develop_with(&roll, fx, 1);
    let again = develop_with(&roll, fx, 1);
    // Same scenario, speed from the base: compare against a faster copy.
    let base_fast = roll.replace("speed_kmh = 0.6", "speed_kmh = 1.8");
    let p = Scenario::parse(&format!("{base_fast}\n{fx}"), Path::new("fx.toml"))
        .unwrap()
        .sequence(0)
        .unwrap();
    let model = SceneModel::new(&p).unwrap();
    let pipe = SensorPipeline::new(&model).unwrap();
    let ratio = pipe.blur_px() / slow.2.blur_px();
    assert!((ratio - 3.0).abs() < 1e-9, "{ratio}");
    assert!(slow.2.subframes() > 1 && pipe.subframes() >= slow.2.subframes());
    let mut r = Renderer::with_context(gpu().clone(), &render_options(&p)).unwrap();
    r.load_sequence(&sequence_scene(&model).unwrap()).unwrap();
    let subs: Vec<RenderedFrame> = pipe
        .subframe_renders(&model, 1)
        .iter()
        .map(|&(t, jitter)| r.render_subframe(&model.subframe_scene(t), jitter).unwrap())
        .collect();
    let fast_img = pipe.develop(&subs, 0).unwrap().image().unwrap();
    let (e_sharp, e_slow, e_fast) = (
        gradient_energy(&slow.1.rgb),
        gradient_energy(slow.0.image().unwrap().as_raw()),
        gradient_energy(fast_img.as_raw()),
    );
    assert_eq!(again.0, slow.0, "deterministic");
    assert!(
        e_slow < e_sharp && e_fast < e_slow,
        "{e_sharp} {e_slow} {e_fast}"
    );
}

#[test]
fn soiling_veils_the_image_and_is_flagged() {
    let text = "[effects.soiling]\nfilm_fraction = 0.4\nspots = 2\n";
    let (d, plain, _) = develop(text, 0);
    let sd = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (s0, s1) = (
        sd(&linear(&plain.rgb)),
        sd(&linear(d.image().unwrap().as_raw())),
    );
    assert!(s1 < 0.8 * s0, "contrast {s0} → {s1}");
    let p = scenario(text).sequence(0).unwrap();
    let t = SceneModel::new(&p).unwrap().frame(0).unwrap().1;
    assert!(t.flags.soiling);
}

/// Pixels whose green channel differs by more than `threshold` levels, as
/// (column, row).
fn changed_pixels(a: &[u8], b: &[u8], threshold: u8) -> Vec<(usize, usize)> {
    const W: usize = 160;
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .enumerate()
        .filter(|(_, (p, q))| p[1].abs_diff(q[1]) > threshold)
        .map(|(i, _)| (i % W, i / W))
        .collect()
}

/// Level difference that is a real change, not sRGB rounding.
const CHANGE_LEVELS: u8 = 6;

#[test]
fn snow_in_the_groove_whitens_the_groove_and_raises_the_perceived_floor() {
    let snow = "[effects.fill]\nstretches = 1\nkind = \"snow\"\nheight_mm = 3.0\nlength_min_mm = 80.0\nlength_max_mm = 80.0\n";
    let (_, plain, _) = develop("", 1);
    let (_, filled, _) = develop(snow, 1);
    let p = scenario(snow).sequence(0).unwrap();
    let t = SceneModel::new(&p).unwrap().frame(1).unwrap().1;
    assert!(t.flags.fill_in_view && t.fill_raise_px > 0.5, "{t:?}");
    assert!(t.perceived_dp_px.unwrap() < t.dp_px);
    let changed = changed_pixels(&plain.rgb, &filled.rgb, CHANGE_LEVELS);
    assert!(changed.len() > 10, "{} pixels changed", changed.len());
    // Where: inside the centred groove's columns (half the 9.5 mm groove at
    // the camera's 150 mm, plus perspective and a pixel of anti-aliasing).
    let fx = t.camera.k[0][0];
    let band_px = 1.5 * fx * 4.75 / 150.0 + 1.5;
    let u0 = t.tread_line_px[0];
    let inside = changed
        .iter()
        .filter(|&&(u, _)| (u as f64 - u0).abs() <= band_px)
        .count();
    assert!(
        inside as f64 >= 0.95 * changed.len() as f64,
        "{inside} of {} changed pixels in the groove band ±{band_px:.1} px",
        changed.len()
    );
    // Snow is white: the groove gets brighter.
    let sum = |rgb: &[u8]| -> u64 {
        changed
            .iter()
            .map(|&(u, v)| u64::from(rgb[(v * 160 + u) * 3 + 1]))
            .sum()
    };
    assert!(sum(&filled.rgb) > sum(&plain.rgb));
    // Same seed, same snow.
    let (_, again, _) = develop(snow, 1);
    assert_eq!(again.rgb, filled.rgb);
}

#[test]
fn blobs_on_the_tread_bar_show_where_their_outline_bumps_are() {
    let blobs = "[effects.tread_debris]\ncount = 6\ngrazing_fraction = 1.0\nsize_min_mm = 3.0\nsize_max_mm = 4.0\n";
    let (_, plain, _) = develop("", 1);
    let (_, dirty, _) = develop(blobs, 1);
    let p = scenario(blobs).sequence(0).unwrap();
    let t = SceneModel::new(&p).unwrap().frame(1).unwrap().1;
    assert!(t.flags.tread_debris_in_view, "{t:?}");
    assert_eq!(
        t.perceived_dp_px,
        Some(t.dp_px),
        "blobs stay off the groove"
    );
    let changed = changed_pixels(&plain.rgb, &dirty.rgb, CHANGE_LEVELS);
    assert!(!changed.is_empty());
    for b in t.tread_debris_px.iter().filter(|b| b.raise_px > 1.0) {
        // The blob covers the rubber just inside the bumped outline.
        let near = changed.iter().any(|&(u, v)| {
            (u as f64 - b.u_px).abs() <= b.half_width_px + 1.0
                && (v as f64) >= b.v_px - 1.0
                && (v as f64) <= b.v_px + b.raise_px + 3.0
        });
        assert!(near, "no change at the bump {b:?}");
    }
}

/// Mean linear green over the 3×3 pixels around `(u, v)`.
fn local_linear_green(rgb: &[u8], u: f64, v: f64) -> f64 {
    let img = linear(rgb);
    let (u, v) = (u.round() as usize, v.round() as usize);
    let mut sum = 0.0;
    for y in v - 1..=v + 1 {
        for x in u - 1..=u + 1 {
            sum += img[(y * 160 + x) * 3 + 1];
        }
    }
    sum / 9.0
}

#[test]
fn wet_road_in_the_suns_mirror_direction_is_brighter_than_dry() {
    // The whole asphalt road wet (patches far larger than the texture), high
    // sun.
    let wet = "[effects.wet]\npatches = 4\nradius_min_mm = 4000.0\nradius_max_mm = 4000.0\nedge_mm = 0.0\n";
    let light = |el: f64, az: f64| {
        format!(
            "[scene]\nsurface = \"asphalt\"\n[light]\nsun_elevation_deg = {el}\nsun_azimuth_deg = {az}\nsun_intensity = 1.0\nambient = 0.3\n"
        )
    };
    let front = light(80.0, 0.0);
    let (_, dry, _) = develop(&front, 0);
    let (_, glossy, _) = develop(&format!("{front}{wet}"), 0);
    let (_, matte, _) = develop(&format!("{front}{wet}specular = 0.0\n"), 0);
    // The road point whose view ray is the sun's mirror image.
    let p = scenario(&front).sequence(0).unwrap();
    let m = SceneModel::new(&p).unwrap();
    let c = m.camera().centre_world();
    let el = 80f64.to_radians();
    let l = glam::DVec3::new(el.cos(), 0.0, el.sin());
    let t = c.z / l.z;
    let mirror = glam::DVec3::new(c.x + t * l.x, c.y + t * l.y, 0.0);
    let px = m.camera().project(mirror).unwrap();
    assert!(
        px.x > 2.0 && px.x < 157.0 && px.y > 2.0 && px.y < 87.0,
        "{px:?}"
    );
    let (d, g, w) = (
        local_linear_green(&dry.rgb, px.x, px.y),
        local_linear_green(&glossy.rgb, px.x, px.y),
        local_linear_green(&matte.rgb, px.x, px.y),
    );
    assert!(g > 1.2 * d, "wet {g} vs dry {d} at the mirror point");
    assert!(
        w < 0.8 * d,
        "without the film's highlight wet is darker: {w} vs {d}"
    );
    // With the sun from the side, the same road pixel is far from the
    // mirror direction (the half vector ≈ 35° off the normal): no highlight,
    // wet is darker than dry there.
    let back = light(45.0, 90.0);
    let (_, dry_b, _) = develop(&back, 0);
    let (_, wet_b, _) = develop(&format!("{back}{wet}"), 0);
    let (db, wb) = (
        local_linear_green(&dry_b.rgb, px.x, px.y),
        local_linear_green(&wet_b.rgb, px.x, px.y),
    );
    assert!(wb < 0.8 * db, "sun from the side: wet {wb} vs dry {db}");
    // The tire is not wet: its pixels are unchanged.
    let changed_on_tire = dry
        .rgb
        .chunks_exact(3)
        .zip(glossy.rgb.chunks_exact(3))
        .enumerate()
        .filter(|(i, (a, b))| i / 160 > 60 && a != b)
        .count();
    assert!(
        changed_on_tire < 160,
        "{changed_on_tire} tire pixels changed"
    );
}

/// The groove's opening in row `y` within `reach` columns of `u` (every
/// pixel that is not tread rubber: its walls and floor, a TWI, or the road
/// seen through the notch): their mean column.
fn groove_centroid(mask: &[u8], y: usize, u: f64, reach: f64) -> f64 {
    const TREAD_ID: u8 = 1; // MaterialId::Tread
    let cols: Vec<f64> = (0..160usize)
        .filter(|&x| mask[y * 160 + x] != TREAD_ID && (x as f64 - u).abs() <= reach)
        .map(|x| x as f64)
        .collect();
    assert!(!cols.is_empty(), "no groove pixels in row {y} near {u}");
    cols.iter().sum::<f64>() / cols.len() as f64
}

/// Image column of the centred groove's centre line (the crown continued
/// across it, turned by the steer) where it crosses the centre of row `y`:
/// bisection on the world angle θ above the front.
fn groove_line_u(model: &SceneModel, fs: &tireeye_sim::scene::FrameScene, y: usize) -> f64 {
    let g = model.geometry();
    let gy = g.grooves()[model.params().camera.groove].centre_mm;
    let r = g.surface_radius(gy);
    let turn = glam::DMat3::from_rotation_z(fs.steer_rad);
    let at = |theta: f64| {
        let p = fs.wheel_centre + turn * glam::DVec3::new(r * theta.cos(), gy, r * theta.sin());
        fs.camera.project(p).unwrap()
    };
    // Rows grow from the grazing point (θ = 0) into the tire (θ up).
    let (mut lo, mut hi) = (0.0f64, 0.8f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if at(mid).y < y as f64 {
            lo = mid
        } else {
            hi = mid
        }
    }
    at(0.5 * (lo + hi)).x
}

#[test]
fn steered_wheel_moves_the_groove_where_the_geometry_puts_it() {
    let mut moved = Vec::new();
    for steer in [0.0, 4.0] {
        let base = BASE
            .replace(
                "[render]\nsupersample = 1\n",
                "[render]\nsupersample = 1\nwrite_mask = true\n",
            )
            .replace("[motion]\n", &format!("[motion]\nsteer_deg = {steer}\n"));
        let (_, frame, _) = develop_with(&base, "", 1);
        let p = Scenario::parse(&base, Path::new("fx.toml"))
            .unwrap()
            .sequence(0)
            .unwrap();
        let m = SceneModel::new(&p).unwrap();
        let (fs, t) = m.frame(1).unwrap();
        assert_eq!(t.flags.steer_deg, steer);
        let mask = frame.mask.expect("mask");
        // Rows just inside the tread line: the groove's opening on the crown.
        let row0 = t.tread_line_px[1].ceil() as usize + 2;
        let (mut seen, mut want) = (0.0, 0.0);
        for y in row0..row0 + 3 {
            let u = groove_line_u(&m, &fs, y);
            let c = groove_centroid(&mask, y, u, 6.0);
            assert!(
                (c - u).abs() < 1.5,
                "steer {steer}, row {y}: groove at {c}, geometry {u}"
            );
            seen += c / 3.0;
            want += u / 3.0;
        }
        assert!(
            (seen - want).abs() < 0.75,
            "steer {steer}: {seen} vs {want}"
        );
        moved.push((seen, want, t.tread_line_px[0]));
    }
    // Steering moved the groove by many pixels, in the render as in the
    // geometry, and the truth column moved with it.
    let (render, geometry, truth) = (
        moved[1].0 - moved[0].0,
        moved[1].1 - moved[0].1,
        moved[1].2 - moved[0].2,
    );
    assert!(geometry.abs() > 10.0, "{geometry}");
    assert!(
        (render - geometry).abs() < 1.0,
        "render {render} vs geometry {geometry}"
    );
    assert!(
        truth.signum() == geometry.signum() && truth.abs() > 10.0,
        "truth {truth}"
    );
}

#[test]
fn dataset_writes_jpeg_where_the_sensor_compresses() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("jpeg.toml");
    std::fs::write(&file, format!("{BASE}\n[effects.jpeg]\nquality = 80\n")).unwrap();
    let out = dir.path().join("out");
    render_dataset(&RenderRequest {
        scenario: file,
        out: out.clone(),
        sequences: None,
        shard: None,
        seed: None,
        progress: false,
    })
    .unwrap();
    let frames = out.join("sequences/0000/frames");
    let names: Vec<String> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 4);
    assert!(names.iter().all(|n| n.ends_with(".jpg")), "{names:?}");
    let bytes = std::fs::read(frames.join("000000.jpg")).unwrap();
    assert_eq!(&bytes[..2], &[0xFF, 0xD8]);
    let img = image::load_from_memory(&bytes).unwrap();
    assert_eq!((img.width(), img.height()), (160, 90));
}

#[test]
fn illuminator_at_the_camera_lights_the_near_tire_more_than_the_far_road() {
    // Dusk (low ambient), then the same with a lamp beside the lens: the
    // tire (a few hundred mm away, facing the camera) gains more than the
    // road beyond it (inverse square and grazing incidence).
    let dark = "[light]\nambient = 0.05\n";
    let lit = "[light]\nambient = 0.05\nilluminator = 0.5\n";
    let (_, a, _) = develop(dark, 0);
    let (_, b, _) = develop(lit, 0);
    let mean = |rgb: &[u8], rows: std::ops::Range<usize>| {
        let img = linear(rgb);
        let img = &img;
        let n = rows.len() * 160;
        rows.flat_map(|y| (0..160).map(move |x| img[(y * 160 + x) * 3 + 1]))
            .sum::<f64>()
            / n as f64
    };
    let (tire_a, tire_b) = (mean(&a.rgb, 70..90), mean(&b.rgb, 70..90));
    let (road_a, road_b) = (mean(&a.rgb, 0..15), mean(&b.rgb, 0..15));
    let (gain_tire, gain_road) = (tire_b / tire_a, road_b / road_a);
    assert!(gain_tire > 1.5, "tire {tire_a} -> {tire_b}");
    assert!(
        gain_tire > 1.3 * gain_road,
        "tire gains {gain_tire}, road {gain_road}"
    );
    // Off, the render is the plain dusk one.
    let (_, off, _) = develop("[light]\nambient = 0.05\nilluminator = 0.0\n", 0);
    assert_eq!(off.rgb, a.rgb);
}
