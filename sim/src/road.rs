//! Procedural road albedo textures, precomputed once per sequence.
//!
//! Each surface kind is painted into a tileable RGBA8 texture whose texels
//! are linear-light albedo (`texel / 255`); the renderer only looks the
//! texture up (repeat addressing), so no noise is evaluated per pixel per
//! frame. Every feature wraps around the texture's edges, so the repeat is
//! seamless. All random draws come from a `ChaCha8Rng` seeded with the
//! caller's seed: the same `(kind, seed, size, texel_mm)` gives the same
//! texels on every machine.
//!
//! Texture layout follows [`RoadTexture`]: row index along world x, column
//! index along world y, `texel_mm` per texel.

use std::fmt;
use std::str::FromStr;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::scene::RoadTexture;

/// Road surface kinds of DESIGN.md's scenario table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RoadKind {
    /// Uniform grey shop floor with fine speckle (setup I).
    Floor,
    /// Dark asphalt with light and dark aggregate speckles.
    Asphalt,
    /// Light grey concrete with smooth mottling and small dark pores.
    Concrete,
    /// Rectangular pavers in running bond with dark joints.
    Paving,
    /// Loose stones with baked shading and dark gaps.
    Gravel,
}

impl RoadKind {
    /// Every kind, in DESIGN.md's order.
    pub const ALL: [RoadKind; 5] = [
        RoadKind::Floor,
        RoadKind::Asphalt,
        RoadKind::Concrete,
        RoadKind::Paving,
        RoadKind::Gravel,
    ];

    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            RoadKind::Floor => "floor",
            RoadKind::Asphalt => "asphalt",
            RoadKind::Concrete => "concrete",
            RoadKind::Paving => "paving",
            RoadKind::Gravel => "gravel",
        }
    }
}

impl fmt::Display for RoadKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A surface name that is none of [`RoadKind::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown road surface {0:?}: expected one of floor, asphalt, concrete, paving, gravel")]
pub struct UnknownRoadKind(pub String);

impl FromStr for RoadKind {
    type Err = UnknownRoadKind;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        RoadKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownRoadKind(s.to_owned()))
    }
}

/// Default texture size in texels: 1024² at 0.5 mm is a 512 mm tile, larger
/// than the road patch a wheel-well camera sees, so the repeat is not visible.
pub const DEFAULT_SIZE_TEXELS: u32 = 1024;
/// Default texel size: finer than a 1080p pixel's footprint (≈ 0.2–0.6 mm at
/// 100–300 mm camera height) only where the camera is low; mipmaps handle the rest.
pub const DEFAULT_TEXEL_MM: f64 = 0.5;

/// Smallest texture edge accepted, so the noise lattices have a few cells.
const MIN_SIZE_TEXELS: u32 = 16;

/// Paints a tileable `size_texels × size_texels` albedo texture of `kind`.
/// `size_texels` is clamped to at least 16 and `texel_mm` to a positive value.
pub fn road_texture(kind: RoadKind, seed: u64, size_texels: u32, texel_mm: f64) -> RoadTexture {
    let size = size_texels.max(MIN_SIZE_TEXELS) as usize;
    let texel_mm = if texel_mm.is_finite() && texel_mm > 0.0 {
        texel_mm
    } else {
        DEFAULT_TEXEL_MM
    };
    // Mix the kind into the seed so two kinds with one seed differ.
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15_u64.wrapping_mul(kind as u64 + 1));
    let mut img = Albedo::new(size);
    match kind {
        RoadKind::Floor => paint_floor(&mut img, &mut rng, texel_mm),
        RoadKind::Asphalt => paint_asphalt(&mut img, &mut rng, texel_mm),
        RoadKind::Concrete => paint_concrete(&mut img, &mut rng, texel_mm),
        RoadKind::Paving => paint_paving(&mut img, &mut rng, texel_mm),
        RoadKind::Gravel => paint_gravel(&mut img, &mut rng, texel_mm),
    }
    RoadTexture {
        width: size as u32,
        height: size as u32,
        texel_mm,
        rgba: img.to_rgba8(),
    }
}

/// Square linear-RGB float image with wrap-around indexing.
struct Albedo {
    size: usize,
    rgb: Vec<[f32; 3]>,
}

impl Albedo {
    fn new(size: usize) -> Self {
        Self {
            size,
            rgb: vec![[0.0; 3]; size * size],
        }
    }

    fn idx(&self, row: i64, col: i64) -> usize {
        let n = self.size as i64;
        (row.rem_euclid(n) * n + col.rem_euclid(n)) as usize
    }

    fn to_rgba8(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.rgb.len() * 4);
        for c in &self.rgb {
            for v in c {
                out.push((v.clamp(0.0, 1.0) * 255.0).round() as u8);
            }
            out.push(255);
        }
        out
    }

    /// Fills every texel from `f(row, col)`.
    fn fill(&mut self, mut f: impl FnMut(usize, usize) -> [f32; 3]) {
        for r in 0..self.size {
            for c in 0..self.size {
                self.rgb[r * self.size + c] = f(r, c);
            }
        }
    }

    /// Blends a soft-edged disc (radius in texels) of colour `rgb` with
    /// opacity `alpha` centred at (row, col), wrapping at the edges.
    fn disc(&mut self, row: f64, col: f64, radius: f64, rgb: [f32; 3], alpha: f32) {
        let reach = radius.ceil() as i64 + 1;
        let (r0, c0) = (row.floor() as i64, col.floor() as i64);
        for dr in -reach..=reach {
            for dc in -reach..=reach {
                let (r, c) = (r0 + dr, c0 + dc);
                let d = ((r as f64 + 0.5 - row).powi(2) + (c as f64 + 0.5 - col).powi(2)).sqrt();
                // One-texel soft edge keeps the disc anti-aliased.
                let cover = (radius + 0.5 - d).clamp(0.0, 1.0) as f32 * alpha;
                if cover > 0.0 {
                    let i = self.idx(r, c);
                    for (dst, src) in self.rgb[i].iter_mut().zip(rgb) {
                        *dst += (src - *dst) * cover;
                    }
                }
            }
        }
    }
}

/// Periodic value noise: a random lattice of `cells × cells` values that
/// wraps, smoothly interpolated; `sample` takes texture coordinates in
/// 0..1 (any value, wrapped).
struct PeriodicNoise {
    cells: usize,
    values: Vec<f32>,
}

impl PeriodicNoise {
    fn new(rng: &mut ChaCha8Rng, cells: usize) -> Self {
        let cells = cells.max(1);
        let values = (0..cells * cells)
            .map(|_| rng.random::<f32>() * 2.0 - 1.0)
            .collect();
        Self { cells, values }
    }

    fn at(&self, i: i64, j: i64) -> f32 {
        let n = self.cells as i64;
        self.values[(i.rem_euclid(n) * n + j.rem_euclid(n)) as usize]
    }

    fn sample(&self, u: f64, v: f64) -> f32 {
        let x = u * self.cells as f64;
        let y = v * self.cells as f64;
        let (i, j) = (x.floor(), y.floor());
        let (fx, fy) = ((x - i) as f32, (y - j) as f32);
        let (sx, sy) = (smoothstep(fx), smoothstep(fy));
        let (i, j) = (i as i64, j as i64);
        let a = self.at(i, j) + (self.at(i + 1, j) - self.at(i, j)) * sx;
        let b = self.at(i, j + 1) + (self.at(i + 1, j + 1) - self.at(i, j + 1)) * sx;
        a + (b - a) * sy
    }
}

fn smoothstep(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

/// Sum of periodic noise octaves, each twice the frequency and `gain` times
/// the amplitude of the previous; result roughly in −1..1.
struct Fbm {
    octaves: Vec<PeriodicNoise>,
    gain: f32,
}

impl Fbm {
    fn new(rng: &mut ChaCha8Rng, base_cells: usize, octaves: usize, gain: f32) -> Self {
        let octaves = (0..octaves)
            .map(|o| PeriodicNoise::new(rng, base_cells << o))
            .collect();
        Self { octaves, gain }
    }

    fn sample(&self, u: f64, v: f64) -> f32 {
        let (mut sum, mut amp, mut norm) = (0.0, 1.0, 0.0);
        for o in &self.octaves {
            sum += o.sample(u, v) * amp;
            norm += amp;
            amp *= self.gain;
        }
        sum / norm
    }
}

/// Number of lattice cells across the texture for features of `feature_mm`.
fn cells_for(size: usize, texel_mm: f64, feature_mm: f64) -> usize {
    ((size as f64 * texel_mm / feature_mm).round() as usize).clamp(1, size)
}

fn grey(v: f32) -> [f32; 3] {
    [v, v, v]
}

/// Shop floor: painted concrete, albedo ≈ 0.35, faint stains (≈ 150 mm) and
/// a fine per-texel speckle.
fn paint_floor(img: &mut Albedo, rng: &mut ChaCha8Rng, texel_mm: f64) {
    const BASE: f32 = 0.35;
    let size = img.size;
    let stains = Fbm::new(rng, cells_for(size, texel_mm, 150.0), 3, 0.5);
    let speckle: Vec<f32> = (0..size * size)
        .map(|_| rng.random::<f32>() - 0.5)
        .collect();
    img.fill(|r, c| {
        let (u, v) = (r as f64 / size as f64, c as f64 / size as f64);
        let v = BASE * (1.0 + 0.06 * stains.sample(u, v)) + 0.03 * speckle[r * size + c];
        [v * 0.98, v, v * 1.02]
    });
}

/// Asphalt: bitumen ≈ 0.07 with mottling, dense aggregate chips 1–5 mm of
/// albedo 0.04–0.3.
fn paint_asphalt(img: &mut Albedo, rng: &mut ChaCha8Rng, texel_mm: f64) {
    const BASE: f32 = 0.07;
    let size = img.size;
    let mottle = Fbm::new(rng, cells_for(size, texel_mm, 40.0), 4, 0.55);
    img.fill(|r, c| {
        let v = BASE * (1.0 + 0.35 * mottle.sample(r as f64 / size as f64, c as f64 / size as f64));
        grey(v)
    });
    let area_mm2 = (size as f64 * texel_mm).powi(2);
    // About one chip per 6 mm², i.e. aggregate covers roughly half the surface.
    let chips = (area_mm2 / 6.0) as usize;
    for _ in 0..chips {
        let (row, col) = (
            rng.random::<f64>() * size as f64,
            rng.random::<f64>() * size as f64,
        );
        let radius_mm = 0.5 + 2.0 * rng.random::<f64>().powi(3);
        let shade = if rng.random::<f32>() < 0.25 {
            0.15 + 0.15 * rng.random::<f32>()
        } else {
            0.04 + 0.08 * rng.random::<f32>()
        };
        let tint = 1.0 + 0.08 * (rng.random::<f32>() - 0.5);
        img.disc(
            row,
            col,
            radius_mm / texel_mm,
            [shade * tint, shade, shade / tint],
            0.9,
        );
    }
}

/// Concrete: ≈ 0.4 grey with smooth mottling (≈ 60 mm) and small dark
/// pores 0.2–1.2 mm.
fn paint_concrete(img: &mut Albedo, rng: &mut ChaCha8Rng, texel_mm: f64) {
    const BASE: f32 = 0.4;
    let size = img.size;
    let mottle = Fbm::new(rng, cells_for(size, texel_mm, 60.0), 5, 0.5);
    let grain: Vec<f32> = (0..size * size)
        .map(|_| rng.random::<f32>() - 0.5)
        .collect();
    img.fill(|r, c| {
        let m = mottle.sample(r as f64 / size as f64, c as f64 / size as f64);
        let v = BASE * (1.0 + 0.12 * m) + 0.02 * grain[r * size + c];
        [v, v * 0.99, v * 0.96]
    });
    let area_mm2 = (size as f64 * texel_mm).powi(2);
    // One pore per ≈ 40 mm².
    for _ in 0..(area_mm2 / 40.0) as usize {
        let (row, col) = (
            rng.random::<f64>() * size as f64,
            rng.random::<f64>() * size as f64,
        );
        let radius_mm = 0.1 + 0.5 * rng.random::<f64>().powi(2);
        img.disc(row, col, radius_mm / texel_mm, grey(0.12), 0.8);
    }
}

/// Pavers ≈ 200 × 100 mm in running bond (long side across the driving
/// direction), 4 mm dark sand joints, per-paver tint and surface grain.
fn paint_paving(img: &mut Albedo, rng: &mut ChaCha8Rng, texel_mm: f64) {
    const PAVER_LONG_MM: f64 = 200.0;
    const PAVER_SHORT_MM: f64 = 100.0;
    const JOINT_MM: f64 = 4.0;
    let size = img.size;
    // Whole pavers per tile so the pattern wraps.
    let n_cols = cells_for(size, texel_mm, PAVER_LONG_MM);
    // Even row count keeps the running bond's half offset periodic.
    let n_rows = (cells_for(size, texel_mm, PAVER_SHORT_MM) / 2 * 2).max(2);
    let (pw, ph) = (size as f64 / n_cols as f64, size as f64 / n_rows as f64);
    let joint = JOINT_MM / texel_mm;
    let tints: Vec<f32> = (0..n_cols * n_rows)
        .map(|_| 0.8 + 0.4 * rng.random::<f32>())
        .collect();
    let grain = Fbm::new(rng, cells_for(size, texel_mm, 8.0), 3, 0.6);
    img.fill(|r, c| {
        let row_f = r as f64 + 0.5;
        let brick_row = (row_f / ph).floor() as usize % n_rows;
        let shift = if brick_row % 2 == 1 { 0.5 * pw } else { 0.0 };
        let col_f = (c as f64 + 0.5 + shift).rem_euclid(size as f64);
        let brick_col = (col_f / pw).floor() as usize % n_cols;
        let (in_r, in_c) = (row_f - brick_row as f64 * ph, col_f - brick_col as f64 * pw);
        // Distance to the nearest joint centre line, in texels.
        let edge = in_r.min(ph - in_r).min(in_c).min(pw - in_c);
        let g = grain.sample(r as f64 / size as f64, c as f64 / size as f64);
        if edge < 0.5 * joint {
            grey(0.1 + 0.03 * g)
        } else {
            let t = tints[brick_row * n_cols + brick_col];
            // Bevelled paver edge darkens over ≈ 2 mm.
            let bevel = ((edge - 0.5 * joint) * texel_mm / 2.0).min(1.0) as f32;
            let v = 0.3 * t * (0.75 + 0.25 * bevel) * (1.0 + 0.1 * g);
            [v * 1.1, v * 0.95, v * 0.85]
        }
    });
}

/// Gravel: packed stones 6–16 mm (periodic Voronoi cells), each a shaded
/// dome of its own albedo and hue, dark gaps between them.
fn paint_gravel(img: &mut Albedo, rng: &mut ChaCha8Rng, texel_mm: f64) {
    const STONE_MM: f64 = 11.0;
    const GAP_MM: f64 = 0.8;
    // Baked light direction (towards the light), roughly from above-front.
    const LIGHT: [f64; 3] = [0.35, 0.25, 0.9];
    let size = img.size;
    let cells = cells_for(size, texel_mm, STONE_MM);
    let cell = size as f64 / cells as f64;
    let points: Vec<(f64, f64)> = (0..cells * cells)
        .map(|_| {
            (
                0.1 + 0.8 * rng.random::<f64>(),
                0.1 + 0.8 * rng.random::<f64>(),
            )
        })
        .collect();
    let colours: Vec<[f32; 3]> = (0..cells * cells)
        .map(|_| {
            let v = 0.15 + 0.3 * rng.random::<f32>();
            let warm = 0.9 + 0.2 * rng.random::<f32>();
            [v * warm, v, v / warm]
        })
        .collect();
    let grain = Fbm::new(rng, cells_for(size, texel_mm, 3.0), 2, 0.5);
    let l_norm = (LIGHT[0] * LIGHT[0] + LIGHT[1] * LIGHT[1] + LIGHT[2] * LIGHT[2]).sqrt();
    let light = [LIGHT[0] / l_norm, LIGHT[1] / l_norm, LIGHT[2] / l_norm];
    let gap = GAP_MM / texel_mm;
    let n = cells as i64;
    img.fill(|r, c| {
        let (x, y) = (r as f64 + 0.5, c as f64 + 0.5);
        let (ci, cj) = ((x / cell).floor() as i64, (y / cell).floor() as i64);
        // Nearest and second-nearest feature points among the 5×5 neighbours.
        let (mut d1, mut d2, mut best, mut best_p) = (f64::MAX, f64::MAX, 0usize, (0.0, 0.0));
        for di in -2..=2 {
            for dj in -2..=2 {
                let (i, j) = (ci + di, cj + dj);
                let k = (i.rem_euclid(n) * n + j.rem_euclid(n)) as usize;
                let p = points[k];
                let (px, py) = ((i as f64 + p.0) * cell, (j as f64 + p.1) * cell);
                let d = ((px - x).powi(2) + (py - y).powi(2)).sqrt();
                if d < d1 {
                    d2 = d1;
                    d1 = d;
                    best = k;
                    best_p = (px, py);
                } else if d < d2 {
                    d2 = d;
                }
            }
        }
        // Half the F2−F1 gap approximates the distance to the cell border.
        let border = 0.5 * (d2 - d1);
        if border < 0.5 * gap {
            return grey(0.03);
        }
        // Dome height over the stone: the normal tilts towards its border.
        let inner = d1 + border;
        let t = (d1 / inner.max(1e-9)).min(0.999);
        let slope = t / (1.0 - t * t).sqrt() * 0.6;
        let (dx, dy) = (x - best_p.0, y - best_p.1);
        let len = (dx * dx + dy * dy).sqrt().max(1e-9);
        let normal = [slope * dx / len, slope * dy / len, 1.0];
        let nn = (normal[0].powi(2) + normal[1].powi(2) + 1.0).sqrt();
        let lambert = ((normal[0] * light[0] + normal[1] * light[1] + normal[2] * light[2]) / nn)
            .max(0.0) as f32;
        let shade = 0.35 + 0.65 * lambert;
        let g = 1.0 + 0.15 * grain.sample(r as f64 / size as f64, c as f64 / size as f64);
        let col = colours[best];
        [col[0] * shade * g, col[1] * shade * g, col[2] * shade * g]
    });
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests
mod tests {
    use super::*;

    fn mean_albedo(t: &RoadTexture) -> f64 {
        let s: u64 = t.rgba.chunks_exact(4).map(|p| u64::from(p[1])).sum();
        s as f64 / (t.rgba.len() / 4) as f64 / 255.0
    }

    #[test]
    fn same_seed_same_texels_other_seed_differs() {
        for kind in RoadKind::ALL {
            let a = road_texture(kind, 7, 64, 1.0);
            let b = road_texture(kind, 7, 64, 1.0);
            let c = road_texture(kind, 8, 64, 1.0);
            assert_eq!(a, b, "{kind}");
            assert_ne!(a.rgba, c.rgba, "{kind}");
            assert_eq!(a.rgba.len(), 64 * 64 * 4);
            assert!(a.rgba.chunks_exact(4).all(|p| p[3] == 255));
        }
    }

    #[test]
    fn asphalt_is_darker_than_concrete_and_floor() {
        let asphalt = mean_albedo(&road_texture(RoadKind::Asphalt, 1, 128, 0.5));
        let concrete = mean_albedo(&road_texture(RoadKind::Concrete, 1, 128, 0.5));
        let floor = mean_albedo(&road_texture(RoadKind::Floor, 1, 128, 0.5));
        assert!(asphalt < 0.15, "asphalt {asphalt}");
        assert!(
            concrete > 2.0 * asphalt && floor > 2.0 * asphalt,
            "{concrete} {floor}"
        );
    }

    #[test]
    fn textures_have_structure_not_a_flat_fill() {
        for kind in RoadKind::ALL {
            let t = road_texture(kind, 3, 128, 0.5);
            let vals: Vec<f64> = t.rgba.chunks_exact(4).map(|p| f64::from(p[1])).collect();
            let mean = vals.iter().sum::<f64>() / vals.len() as f64;
            let sd =
                (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / vals.len() as f64).sqrt();
            assert!(sd > 1.0, "{kind}: sd {sd}");
        }
    }

    #[test]
    fn noise_and_discs_wrap_seamlessly() {
        // Across the wrap, neighbouring rows differ no more than inside.
        let t = road_texture(RoadKind::Concrete, 5, 256, 0.5);
        let n = t.width as usize;
        let row = |r: usize| -> Vec<i32> {
            (0..n)
                .map(|c| i32::from(t.rgba[(r * n + c) * 4 + 1]))
                .collect()
        };
        let diff = |a: &[i32], b: &[i32]| -> f64 {
            a.iter()
                .zip(b)
                .map(|(x, y)| f64::from((x - y).abs()))
                .sum::<f64>()
                / n as f64
        };
        let wrap = diff(&row(n - 1), &row(0));
        let inside = diff(&row(n / 2), &row(n / 2 + 1));
        assert!(wrap < 2.0 * inside + 2.0, "wrap {wrap} inside {inside}");
    }

    #[test]
    fn names_round_trip_and_unknown_is_an_error() {
        for kind in RoadKind::ALL {
            assert_eq!(kind.name().parse::<RoadKind>(), Ok(kind));
        }
        let err = "lava".parse::<RoadKind>().unwrap_err();
        assert!(err.to_string().contains("lava"));
    }
}
