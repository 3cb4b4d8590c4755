//! Draws what the measurement saw on one image, for diagnosis:
//! `cargo run -p tireeye-measure --example debug_frame -- IN.jpg OUT.png [measure.toml]`.
//! Kept curve pixels are green, the fitted tread line red, the floor line blue;
//! the traced paths as listed below. `DEBUG_COLUMNS=x0,x1` also prints each
//! refined path's rows over those columns (every 4th).

#![allow(clippy::unwrap_used)] // reason: a diagnostic tool, a panic is a failed run

use tireeye_measure::curves::link;
use tireeye_measure::image::GrayImage;
use tireeye_measure::outline::{Polarity, trace};
use tireeye_measure::{MeasureConfig, Measurer};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: debug_frame IN.png|IN.jpg OUT.png [measure.toml]");
        std::process::exit(2);
    }
    let gray = GrayImage::load(std::path::Path::new(&args[1])).unwrap();
    let (w, h) = (gray.width() as u32, gray.height() as u32);
    let cfg = match args.get(3) {
        Some(p) => MeasureConfig::load(std::path::Path::new(p)).unwrap(),
        None => MeasureConfig::default(),
    };
    let mut m = Measurer::new();
    let r = m.measure(&gray, &cfg);
    println!("{}", serde_json::to_string_pretty(&r).unwrap());
    if let Ok(cols) = std::env::var("DEBUG_COLUMNS") {
        // DEBUG_COLUMNS=x0,x1: each refined path's rows over those columns.
        let v: Vec<usize> = cols.split(',').filter_map(|c| c.parse().ok()).collect();
        for (k, path) in m.outline().paths.iter().enumerate() {
            let rows: Vec<String> = (v[0]..v[1])
                .step_by(4)
                .map(|x| format!("{:.0}", path[x]))
                .collect();
            println!("path {k}: {}", rows.join(" "));
        }
    }
    let curves = link(
        &m.hysteresis.edges,
        gray.width(),
        cfg.gap_px,
        cfg.min_curve_px(gray.height()),
    );
    let mut rgb: Vec<u8> = gray
        .data()
        .iter()
        .flat_map(|&v| [v / 2, v / 2, v / 2])
        .collect();
    for &p in &curves.pixels {
        let i = p as usize * 3;
        rgb[i..i + 3].copy_from_slice(&[0, 255, 0]);
    }
    // The traced outlines (road above: yellow, road below: magenta,
    // either: cyan under them), on
    // the map of the frame the measurement traces (`outline_map_smoothing`).
    let op = cfg.outline_params(gray.height());
    let map_input = match cfg.outline_map_smoothing {
        tireeye_measure::MapSmoothing::None => gray.clone(),
        tireeye_measure::MapSmoothing::Gaussian => {
            tireeye_measure::blur::gaussian_blur(&gray, cfg.gaussian_sigma)
        }
        tireeye_measure::MapSmoothing::Full => tireeye_measure::blur::gaussian_blur(
            &tireeye_measure::median::median_filter(&gray, cfg.median_size),
            cfg.gaussian_sigma,
        ),
    };
    let c = op.boundary_map(&map_input);

    // A map's traced paths in the given colours.
    let mut draw = |map: &tireeye_measure::outline::BoundaryMap,
                    label: &str,
                    paths: &[(Polarity, [u8; 3])]| {
        for &(pol, colour) in paths {
            if let Some(t) = trace(map, pol, op) {
                println!("{label}{pol:?} score {}", t.score);
                for x in 0..gray.width() {
                    if let Some(Some(y)) = t.rows.get(x / t.stride) {
                        let i = (*y as usize * gray.width() + x) * 3;
                        rgb[i..i + 3].copy_from_slice(&colour);
                    }
                }
            }
        }
    };
    draw(
        &c,
        "",
        &[
            (Polarity::Either, [0, 255, 255]),
            (Polarity::BrighterAbove, [255, 255, 0]),
            (Polarity::BrighterBelow, [255, 0, 255]),
        ],
    );
    // The texture image's paths (road above: white, below: orange).
    if let Some(radius) = op.texture_radius {
        let mut texture = GrayImage::default();
        tireeye_measure::outline::texture_image_into(&map_input, radius, &mut texture);
        draw(
            &op.boundary_map(&texture),
            "texture ",
            &[
                (Polarity::BrighterAbove, [255, 255, 255]),
                (Polarity::BrighterBelow, [255, 128, 0]),
            ],
        );
    }
    for (line, colour) in [(r.tread_line, [255, 0, 0]), (r.floor_line, [0, 128, 255])] {
        if let Some(l) = line {
            for x in 0..gray.width() {
                let y = l.y_at(x as f64).round();
                if y >= 0.0 && (y as usize) < gray.height() {
                    let i = (y as usize * gray.width() + x) * 3;
                    rgb[i..i + 3].copy_from_slice(&colour);
                }
            }
        }
    }
    image::save_buffer(&args[2], &rgb, w, h, image::ExtendedColorType::Rgb8).unwrap();
}
