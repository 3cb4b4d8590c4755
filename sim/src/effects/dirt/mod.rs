//! Dirt and debris that the scene model turns into geometry and albedo
//! (DESIGN.md setup III: "dusty tire, stones in the groove
//! in some runs", surfaces with "wet patches, dirt"). Pure functions only:
//! the model applies the results to meshes and textures.
//!
//! * **Dusty tread** ([`DustField`]): a dry dust layer lightens the black
//!   rubber towards the dust's albedo. Coverage varies smoothly over the
//!   tread (seeded 3-D value noise in the tire frame, feature size
//!   `patch_mm`), with mean `coverage`; the model evaluates it per vertex
//!   (or per texel) and mixes the tread albedo: `a = (1 − c)·a_rubber +
//!   c·a_dust`.
//! * **Wet road patches** ([`wet_mask`]): seeded blobs (each a cluster of
//!   soft discs) in the repeating road texture, as a per-texel wetness in
//!   0..1. Water filling the pores darkens a rough surface (internal
//!   reflection in the film; wet asphalt reflects roughly half of its dry
//!   diffuse light) and adds a specular film: [`WetConfig::albedo_factor`]
//!   and [`WetConfig::specular`] per texel; [`wet_road`] applies the
//!   first to a [`RoadTexture`]'s colour and writes the second into its
//!   alpha for the renderer's sun highlight.
//! * **Stones in the groove** ([`place_stones`]): positions and sizes on a
//!   main groove's floor in the tire frame, some at tire angles that pass
//!   the camera's grazing line (where they disturb the groove-floor outline
//!   the measurement reads).
//! * **Snow or mud in the groove** ([`place_fills`]): stretches of the
//!   centred groove's floor filled to a flat top `height_mm` above the floor
//!   between the walls, with linear ramps at both ends (the tire geometry's
//!   [`crate::tire::GrooveFill`]); some cross the grazing line, where the
//!   visible floor outline rises although the rubber depth is unchanged.
//! * **Debris on the tread bar** ([`place_tread_debris`]): small spherical
//!   blobs (grit, mud lumps) stuck on the ribs beside the centred groove,
//!   sunk by [`BLOB_EMBED_FRACTION`] of their diameter into the tread; at
//!   the grazing line they put bumps on the tread bar's outline.
//!
//! Angles of fills and blobs are tire-frame ψ (as the TWIs': from +x
//! towards +z); stones keep their own sense (see [`StonePlacement`]).
//!
//! Seeds: sub-seeds `SALT_DUST`, `SALT_WET`, `SALT_STONES`, `SALT_FILL`,
//! `SALT_TREAD_DEBRIS` of the sequence seed (see [`super::sub_seed`]).

use std::f64::consts::TAU;

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{
    EffectError, SALT_DUST, SALT_FILL, SALT_STONES, SALT_TREAD_DEBRIS, SALT_WET, check_range,
    splitmix64, sub_seed,
};
use crate::scene::RoadTexture;

// ---------------------------------------------------------------------------
// Dusty tread
// ---------------------------------------------------------------------------

/// Dust on the tread; `Default` is off (coverage 0).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct DustConfig {
    /// Mean fraction of the tread covered, 0..1.
    pub coverage: f64,
    /// Peak-to-mean variation of the coverage over the tread, 0..1.
    pub variation: f64,
    /// Feature size of the variation, mm.
    pub patch_mm: f64,
    /// Linear albedo of the dust (light grey-brown road dust).
    pub dust_albedo_linear: [f32; 3],
}

impl Default for DustConfig {
    fn default() -> Self {
        Self {
            coverage: 0.0,
            variation: 0.5,
            patch_mm: 15.0,
            dust_albedo_linear: [0.30, 0.27, 0.22],
        }
    }
}

impl DustConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range("coverage", self.coverage, 0.0, 1.0, "in [0, 1]")?;
        check_range("variation", self.variation, 0.0, 1.0, "in [0, 1]")?;
        check_range("patch_mm", self.patch_mm, 0.01, 1e4, "in (0, 1e4] mm")?;
        for v in self.dust_albedo_linear {
            check_range("dust_albedo_linear", f64::from(v), 0.0, 1.0, "in [0, 1]")?;
        }
        Ok(())
    }
}

/// The drawn dust field of one sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DustField {
    cfg: DustConfig,
    key: u64,
}

/// Smoothstep-interpolated lattice value noise in [0, 1], keyed by `key`.
fn value_noise(key: u64, p: DVec3) -> f64 {
    let base = p.floor();
    let f = p - base;
    let s = f * f * (DVec3::splat(3.0) - 2.0 * f);
    let lattice = |dx: i64, dy: i64, dz: i64| {
        let (ix, iy, iz) = (base.x as i64 + dx, base.y as i64 + dy, base.z as i64 + dz);
        let h =
            splitmix64(key ^ splitmix64(ix as u64 ^ splitmix64(iy as u64 ^ splitmix64(iz as u64))));
        (h >> 11) as f64 / (1u64 << 53) as f64
    };
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let x00 = lerp(lattice(0, 0, 0), lattice(1, 0, 0), s.x);
    let x10 = lerp(lattice(0, 1, 0), lattice(1, 1, 0), s.x);
    let x01 = lerp(lattice(0, 0, 1), lattice(1, 0, 1), s.x);
    let x11 = lerp(lattice(0, 1, 1), lattice(1, 1, 1), s.x);
    lerp(lerp(x00, x10, s.y), lerp(x01, x11, s.y), s.z)
}

impl DustField {
    /// The field of `cfg` for the sequence seed.
    pub fn new(cfg: &DustConfig, seed: u64) -> Result<Self, EffectError> {
        cfg.validate()?;
        Ok(Self {
            cfg: *cfg,
            key: sub_seed(seed, SALT_DUST),
        })
    }

    /// Dust coverage in 0..1 at a point of the tread, tire frame, mm:
    /// `coverage · (1 + variation · 2(n − ½))`, clipped, with `n` the value
    /// noise at `p / patch_mm`.
    pub fn coverage_at(&self, p_tire_mm: DVec3) -> f64 {
        if self.cfg.coverage == 0.0 {
            return 0.0;
        }
        let n = value_noise(self.key, p_tire_mm / self.cfg.patch_mm);
        (self.cfg.coverage * (1.0 + self.cfg.variation * 2.0 * (n - 0.5))).clamp(0.0, 1.0)
    }

    /// The dusty albedo at `p_tire_mm` of a surface of clean linear albedo
    /// `base`.
    pub fn albedo_at(&self, base: [f32; 3], p_tire_mm: DVec3) -> [f32; 3] {
        let c = self.coverage_at(p_tire_mm) as f32;
        let d = self.cfg.dust_albedo_linear;
        [0, 1, 2].map(|i| (1.0 - c) * base[i] + c * d[i])
    }
}

// ---------------------------------------------------------------------------
// Wet patches
// ---------------------------------------------------------------------------

/// Soft discs per wet patch (its blobby outline).
const DISCS_PER_PATCH: usize = 4;

/// Wet road patches; `Default` is off (no patches).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct WetConfig {
    /// Number of patches in the road texture.
    pub patches: usize,
    /// Smallest patch radius, mm.
    pub radius_min_mm: f64,
    /// Largest patch radius, mm.
    pub radius_max_mm: f64,
    /// Width of the damp margin over which wetness fades, mm.
    pub edge_mm: f64,
    /// Albedo factor of fully wet texels (dry = 1; ~0.5 for wet asphalt).
    pub wet_albedo_factor: f64,
    /// Specular strength of fully wet texels (dry = 0).
    pub wet_specular: f64,
}

impl Default for WetConfig {
    fn default() -> Self {
        Self {
            patches: 0,
            radius_min_mm: 40.0,
            radius_max_mm: 150.0,
            edge_mm: 20.0,
            wet_albedo_factor: 0.5,
            wet_specular: 1.0,
        }
    }
}

impl WetConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range("patches", self.patches as f64, 0.0, 1024.0, "in [0, 1024]")?;
        check_range(
            "radius_min_mm",
            self.radius_min_mm,
            0.0,
            1e5,
            "in [0, 1e5] mm",
        )?;
        check_range(
            "radius_max_mm",
            self.radius_max_mm,
            self.radius_min_mm,
            1e5,
            "≥ radius_min_mm",
        )?;
        check_range("edge_mm", self.edge_mm, 0.0, 1e5, "in [0, 1e5] mm")?;
        check_range(
            "wet_albedo_factor",
            self.wet_albedo_factor,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        check_range("wet_specular", self.wet_specular, 0.0, 1.0, "in [0, 1]")
    }

    /// Albedo factor at a wetness in 0..1 (linear between dry and wet).
    pub fn albedo_factor(&self, wetness: f32) -> f32 {
        1.0 - wetness * (1.0 - self.wet_albedo_factor as f32)
    }

    /// Specular strength at a wetness in 0..1.
    pub fn specular(&self, wetness: f32) -> f32 {
        wetness * self.wet_specular as f32
    }
}

/// Per-texel wetness of a repeating road texture.
#[derive(Debug, Clone, PartialEq)]
pub struct WetMask {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width · height` values in 0..1, row-major.
    pub wetness: Vec<f32>,
}

impl WetMask {
    /// Fraction of texels with wetness ≥ ½.
    pub fn wet_fraction(&self) -> f64 {
        if self.wetness.is_empty() {
            return 0.0;
        }
        self.wetness.iter().filter(|&&w| w >= 0.5).count() as f64 / self.wetness.len() as f64
    }
}

/// The wetness of a `width × height` texture of `texel_mm` texels. Patches
/// wrap around the edges, as the texture repeats. A disc of radius `r`
/// is fully wet inside `r − edge/2` and dry beyond `r + edge/2`.
pub fn wet_mask(
    cfg: &WetConfig,
    width: u32,
    height: u32,
    texel_mm: f64,
    seed: u64,
) -> Result<WetMask, EffectError> {
    cfg.validate()?;
    check_range("texel_mm", texel_mm, 1e-6, 1e4, "> 0 mm")?;
    let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, SALT_WET));
    let (w_mm, h_mm) = (f64::from(width) * texel_mm, f64::from(height) * texel_mm);
    // (centre x, centre y, radius), mm.
    let mut discs = Vec::with_capacity(cfg.patches * DISCS_PER_PATCH);
    for _ in 0..cfg.patches {
        let (cx, cy) = (rng.random::<f64>() * w_mm, rng.random::<f64>() * h_mm);
        let r = cfg.radius_min_mm + (cfg.radius_max_mm - cfg.radius_min_mm) * rng.random::<f64>();
        for k in 0..DISCS_PER_PATCH {
            // The first disc is the patch; the others bulge its outline.
            let (ang, off, rr) = if k == 0 {
                (0.0, 0.0, r)
            } else {
                (
                    TAU * rng.random::<f64>(),
                    r * 0.6 * rng.random::<f64>(),
                    r * (0.4 + 0.4 * rng.random::<f64>()),
                )
            };
            discs.push((cx + off * ang.cos(), cy + off * ang.sin(), rr));
        }
    }
    let wrap = |d: f64, period: f64| {
        let d = d.rem_euclid(period);
        d.min(period - d)
    };
    let half_edge = 0.5 * cfg.edge_mm;
    let mut wetness = vec![0.0f32; width as usize * height as usize];
    for (i, wv) in wetness.iter_mut().enumerate() {
        let x = ((i % width as usize) as f64 + 0.5) * texel_mm;
        let y = ((i / width as usize) as f64 + 0.5) * texel_mm;
        let mut best = 0.0f64;
        for &(cx, cy, r) in &discs {
            let d = wrap(x - cx, w_mm).hypot(wrap(y - cy, h_mm));
            let v = if half_edge > 0.0 {
                (((r + half_edge) - d) / (2.0 * half_edge)).clamp(0.0, 1.0)
            } else if d <= r {
                1.0
            } else {
                0.0
            };
            best = best.max(v);
        }
        *wv = best as f32;
    }
    Ok(WetMask {
        width,
        height,
        wetness,
    })
}

/// Wets a road texture by the mask, in one pass: darkens its RGB by the
/// wet albedo factor per texel, and writes the patches' specular strength
/// into its alpha, `255·(1 − specular(wetness))` (dry texels stay 255: the
/// renderer adds the water film's sun highlight where it is lower). An
/// error when the mask is not the texture's size.
pub fn wet_road(
    road: &mut RoadTexture,
    mask: &WetMask,
    cfg: &WetConfig,
) -> Result<(), EffectError> {
    super::check_size(
        "wet mask",
        (mask.width, mask.height),
        (road.width, road.height),
    )?;
    for (px, &w) in road.rgba.chunks_exact_mut(4).zip(&mask.wetness) {
        let k = cfg.albedo_factor(w);
        for c in &mut px[..3] {
            *c = (f32::from(*c) * k).round().clamp(0.0, 255.0) as u8;
        }
        px[3] = (255.0 * (1.0 - cfg.specular(w))).round().clamp(0.0, 255.0) as u8;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Stones in the groove
// ---------------------------------------------------------------------------

/// Stones in the main groove; `Default` is off (none).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct StoneConfig {
    /// Number of stones.
    pub count: usize,
    /// Smallest stone size (diameter), mm.
    pub size_min_mm: f64,
    /// Largest stone size, mm (a stone wider than the groove is wedged and
    /// capped at the groove width).
    pub size_max_mm: f64,
    /// Fraction of the stones placed at tire angles that pass the grazing
    /// line during the sequence, 0..1.
    pub grazing_fraction: f64,
}

impl Default for StoneConfig {
    fn default() -> Self {
        Self {
            count: 0,
            size_min_mm: 2.0,
            size_max_mm: 6.0,
            grazing_fraction: 0.5,
        }
    }
}

/// The groove the stones sit in, tire frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrooveSpec {
    /// Lateral position (tire-frame y) of the groove's centre line, mm.
    pub centre_y_mm: f64,
    /// Groove width, mm.
    pub width_mm: f64,
    /// Distance of the groove floor from the wheel axis, mm.
    pub floor_radius_mm: f64,
}

/// One stone for the model to place a mesh at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StonePlacement {
    /// Tire-frame angle about +y, radians; 0 is the tire frame's +x, and a
    /// positive angle turns +x towards −z (the sense of a right-handed
    /// rotation about +y).
    pub angle_rad: f64,
    /// Tire-frame y of the stone's centre, mm.
    pub y_mm: f64,
    /// Distance of the stone's centre from the axis (resting on the floor:
    /// floor radius + size/2), mm.
    pub radius_mm: f64,
    /// Stone size (diameter), mm.
    pub size_mm: f64,
    /// Drawn in the grazing arc.
    pub at_grazing: bool,
}

impl StonePlacement {
    /// The stone's centre in the tire frame, mm:
    /// `(r·cos a, y, −r·sin a)`.
    pub fn centre_tire_mm(&self) -> DVec3 {
        DVec3::new(
            self.radius_mm * self.angle_rad.cos(),
            self.y_mm,
            -self.radius_mm * self.angle_rad.sin(),
        )
    }
}

/// Places stones on the groove floor. `visible_arc_rad` is the range of
/// tire-frame angles that come into view during the sequence,
/// `grazing_arc_rad` those that pass the grazing line (both `(from, to)`,
/// `from ≤ to`; the model knows them from the wheel's rotation). Stones lie
/// laterally anywhere they fit between the groove walls.
pub fn place_stones(
    cfg: &StoneConfig,
    groove: &GrooveSpec,
    visible_arc_rad: (f64, f64),
    grazing_arc_rad: (f64, f64),
    seed: u64,
) -> Result<Vec<StonePlacement>, EffectError> {
    check_range("count", cfg.count as f64, 0.0, 1e4, "in [0, 1e4]")?;
    check_range("size_min_mm", cfg.size_min_mm, 0.0, 1e3, "in [0, 1e3] mm")?;
    check_range(
        "size_max_mm",
        cfg.size_max_mm,
        cfg.size_min_mm,
        1e3,
        "≥ size_min_mm",
    )?;
    check_range(
        "grazing_fraction",
        cfg.grazing_fraction,
        0.0,
        1.0,
        "in [0, 1]",
    )?;
    check_range("width_mm", groove.width_mm, 1e-3, 1e3, "> 0 mm")?;
    check_range(
        "floor_radius_mm",
        groove.floor_radius_mm,
        1e-3,
        1e4,
        "> 0 mm",
    )?;
    for (name, (a, b)) in [
        ("visible_arc_rad", visible_arc_rad),
        ("grazing_arc_rad", grazing_arc_rad),
    ] {
        check_range(name, b - a, 0.0, 1e3, "(from, to) with from ≤ to")?;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, SALT_STONES));
    // Exactly round(count · fraction) stones at the grazing line.
    let n_grazing = (cfg.count as f64 * cfg.grazing_fraction).round() as usize;
    Ok((0..cfg.count)
        .map(|i| {
            let at_grazing = i < n_grazing;
            let (a0, a1) = if at_grazing {
                grazing_arc_rad
            } else {
                visible_arc_rad
            };
            let angle_rad = a0 + (a1 - a0) * rng.random::<f64>();
            let size_mm = (cfg.size_min_mm
                + (cfg.size_max_mm - cfg.size_min_mm) * rng.random::<f64>())
            .min(groove.width_mm);
            let slack = 0.5 * (groove.width_mm - size_mm);
            let y_mm = groove.centre_y_mm + slack * (2.0 * rng.random::<f64>() - 1.0);
            StonePlacement {
                angle_rad,
                y_mm,
                radius_mm: groove.floor_radius_mm + 0.5 * size_mm,
                size_mm,
                at_grazing,
            }
        })
        .collect())
}

// ---------------------------------------------------------------------------
// Snow or mud in the groove
// ---------------------------------------------------------------------------

/// Linear albedo of wet road mud (dark brown, ~0.1).
pub const MUD_ALBEDO_LINEAR: [f32; 3] = [0.12, 0.10, 0.08];
/// Linear albedo of packed, slightly dirty snow (~0.75).
pub const SNOW_ALBEDO_LINEAR: [f32; 3] = [0.74, 0.76, 0.80];

/// What fills the groove.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FillKind {
    /// Mud ([`MUD_ALBEDO_LINEAR`]).
    #[default]
    Mud,
    /// Snow ([`SNOW_ALBEDO_LINEAR`]).
    Snow,
}

/// Snow or mud filling stretches of the centred groove's floor; `Default`
/// is off (no stretches).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct FillConfig {
    /// Number of filled stretches.
    pub stretches: usize,
    /// Mud or snow.
    pub kind: FillKind,
    /// Height of the fill's flat top above the groove floor, mm (clipped to
    /// the tread surface).
    pub height_mm: f64,
    /// Shortest stretch along the circumference at the floor, ramps
    /// included, mm.
    pub length_min_mm: f64,
    /// Longest stretch, mm.
    pub length_max_mm: f64,
    /// Length of the linear ramp at each end, mm.
    pub ramp_mm: f64,
    /// Fraction of the stretches whose centre passes the grazing line during
    /// the sequence, 0..1 (the others lie anywhere in view).
    pub grazing_fraction: f64,
}

impl Default for FillConfig {
    fn default() -> Self {
        Self {
            stretches: 0,
            kind: FillKind::Mud,
            height_mm: 2.0,
            length_min_mm: 20.0,
            length_max_mm: 60.0,
            ramp_mm: 3.0,
            grazing_fraction: 1.0,
        }
    }
}

impl FillConfig {
    /// Checks the ranges (the geometry checks the height against the tread).
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range("stretches", self.stretches as f64, 0.0, 64.0, "in [0, 64]")?;
        check_range("height_mm", self.height_mm, 1e-3, 20.0, "in (0, 20] mm")?;
        check_range("ramp_mm", self.ramp_mm, 0.0, 1e3, "in [0, 1e3] mm")?;
        check_range(
            "length_min_mm",
            self.length_min_mm,
            2.0 * self.ramp_mm + 1e-3,
            1e3,
            "longer than its two ramps (2·ramp_mm) and ≤ 1e3 mm",
        )?;
        check_range(
            "length_max_mm",
            self.length_max_mm,
            self.length_min_mm,
            1e3,
            "≥ length_min_mm and ≤ 1e3 mm",
        )?;
        check_range(
            "grazing_fraction",
            self.grazing_fraction,
            0.0,
            1.0,
            "in [0, 1]",
        )
    }

    /// Linear albedo of the fill.
    pub fn albedo_linear(&self) -> [f32; 3] {
        match self.kind {
            FillKind::Mud => MUD_ALBEDO_LINEAR,
            FillKind::Snow => SNOW_ALBEDO_LINEAR,
        }
    }
}

/// One filled stretch, tire frame.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
pub struct FillPlacement {
    /// Tire-frame angle ψ of the stretch's centre, radians.
    pub angle_rad: f64,
    /// Length at the floor, ramps included, mm.
    pub length_mm: f64,
    /// Ramp length at each end, mm.
    pub ramp_mm: f64,
    /// Height of the flat top above the floor, mm.
    pub height_mm: f64,
    /// Drawn in the grazing arc.
    pub at_grazing: bool,
}

/// Places the filled stretches: `visible_psi` and `grazing_psi` are the
/// tire-frame ψ ranges `(from, to)` that come into view and that pass the
/// grazing line during the sequence.
pub fn place_fills(
    cfg: &FillConfig,
    visible_psi: (f64, f64),
    grazing_psi: (f64, f64),
    seed: u64,
) -> Result<Vec<FillPlacement>, EffectError> {
    cfg.validate()?;
    check_arcs(visible_psi, grazing_psi)?;
    let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, SALT_FILL));
    let n_grazing = (cfg.stretches as f64 * cfg.grazing_fraction).round() as usize;
    Ok((0..cfg.stretches)
        .map(|i| {
            let at_grazing = i < n_grazing;
            let (a0, a1) = if at_grazing { grazing_psi } else { visible_psi };
            let angle_rad = a0 + (a1 - a0) * rng.random::<f64>();
            let length_mm =
                cfg.length_min_mm + (cfg.length_max_mm - cfg.length_min_mm) * rng.random::<f64>();
            FillPlacement {
                angle_rad,
                length_mm,
                ramp_mm: cfg.ramp_mm,
                height_mm: cfg.height_mm,
                at_grazing,
            }
        })
        .collect())
}

fn check_arcs(visible: (f64, f64), grazing: (f64, f64)) -> Result<(), EffectError> {
    for (name, (a, b)) in [("visible_psi", visible), ("grazing_psi", grazing)] {
        check_range(name, b - a, 0.0, 1e3, "(from, to) with from ≤ to")?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Debris on the tread bar
// ---------------------------------------------------------------------------

/// Fraction of a blob's diameter sunk into the tread: stuck lumps, not
/// balls balanced on the rib (the centre lies `size·(½ − f)` above the
/// surface).
pub const BLOB_EMBED_FRACTION: f64 = 0.25;

/// Blobs stuck on the ribs beside the centred groove (drawn with the
/// stones' debris albedo); `Default` is off.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct TreadDebrisConfig {
    /// Number of blobs.
    pub count: usize,
    /// Smallest blob diameter, mm.
    pub size_min_mm: f64,
    /// Largest blob diameter, mm.
    pub size_max_mm: f64,
    /// Fraction of the blobs that pass the grazing line during the
    /// sequence, 0..1.
    pub grazing_fraction: f64,
    /// How far from the groove's wall top a blob's edge may lie on the rib,
    /// mm.
    pub reach_mm: f64,
}

impl Default for TreadDebrisConfig {
    fn default() -> Self {
        Self {
            count: 0,
            size_min_mm: 1.5,
            size_max_mm: 4.0,
            grazing_fraction: 0.5,
            reach_mm: 12.0,
        }
    }
}

impl TreadDebrisConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range("count", self.count as f64, 0.0, 256.0, "in [0, 256]")?;
        check_range(
            "size_min_mm",
            self.size_min_mm,
            0.05,
            20.0,
            "in [0.05, 20] mm",
        )?;
        check_range(
            "size_max_mm",
            self.size_max_mm,
            self.size_min_mm,
            20.0,
            "≥ size_min_mm and ≤ 20 mm",
        )?;
        check_range(
            "grazing_fraction",
            self.grazing_fraction,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        check_range("reach_mm", self.reach_mm, 0.0, 1e3, "in [0, 1e3] mm")
    }
}

/// One blob on the tread bar: a sphere in the tire frame.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
pub struct BlobPlacement {
    /// Tire-frame angle ψ of its centre, radians.
    pub angle_rad: f64,
    /// Tire-frame y of its centre, mm.
    pub y_mm: f64,
    /// Distance of its centre from the wheel axis, mm.
    pub radius_mm: f64,
    /// Diameter, mm.
    pub size_mm: f64,
    /// Drawn in the grazing arc.
    pub at_grazing: bool,
}

impl BlobPlacement {
    /// Centre in the tire frame, mm: `(r cos ψ, y, r sin ψ)`.
    pub fn centre_tire_mm(&self) -> DVec3 {
        DVec3::new(
            self.radius_mm * self.angle_rad.cos(),
            self.y_mm,
            self.radius_mm * self.angle_rad.sin(),
        )
    }
}

/// The ribs beside the groove a blob may sit on, tire frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RibSpan {
    /// Left rib: `(from, to)` y of the blob's allowed extent, mm (the groove's
    /// left wall top is `to`).
    pub left_mm: (f64, f64),
    /// Right rib, `(from, to)`, the right wall top is `from`.
    pub right_mm: (f64, f64),
}

/// Places blobs on the ribs of `ribs`; `surface_radius(y)` gives the worn
/// tread radius they sit on.
pub fn place_tread_debris(
    cfg: &TreadDebrisConfig,
    ribs: &RibSpan,
    surface_radius: &dyn Fn(f64) -> f64,
    visible_psi: (f64, f64),
    grazing_psi: (f64, f64),
    seed: u64,
) -> Result<Vec<BlobPlacement>, EffectError> {
    cfg.validate()?;
    check_arcs(visible_psi, grazing_psi)?;
    let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, SALT_TREAD_DEBRIS));
    let n_grazing = (cfg.count as f64 * cfg.grazing_fraction).round() as usize;
    let mut out = Vec::with_capacity(cfg.count);
    for i in 0..cfg.count {
        let at_grazing = i < n_grazing;
        let (a0, a1) = if at_grazing { grazing_psi } else { visible_psi };
        let angle_rad = a0 + (a1 - a0) * rng.random::<f64>();
        let size_mm = cfg.size_min_mm + (cfg.size_max_mm - cfg.size_min_mm) * rng.random::<f64>();
        let half = 0.5 * size_mm;
        let right = rng.random::<bool>();
        let u = rng.random::<f64>();
        // The blob's whole extent on the rib, within `reach` of the wall top.
        let y_mm = if right {
            let (lo, hi) = ribs.right_mm;
            let hi = hi.min(lo + cfg.reach_mm);
            (lo + half) + (hi - lo - size_mm).max(0.0) * u
        } else {
            let (lo, hi) = ribs.left_mm;
            let lo = lo.max(hi - cfg.reach_mm);
            (hi - half) - (hi - lo - size_mm).max(0.0) * u
        };
        let radius_mm = surface_radius(y_mm) + size_mm * (0.5 - BLOB_EMBED_FRACTION);
        out.push(BlobPlacement {
            angle_rad,
            y_mm,
            radius_mm,
            size_mm,
            at_grazing,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
