//! Every tunable of the measurement, loaded from `measure.toml`.
//!
//! Unknown keys are errors (`deny_unknown_fields`) that name the file and
//! the key; missing keys take the defaults below. The defaults were chosen
//! by measurement on the drawn test frames (see the crate README/report):
//! each default's doc says why.

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use crate::edge::Encoding;
use crate::edge::MAX_EDGE_ROWS;
use crate::error::MeasureError;
pub use crate::groove::TreadModel;

/// The depth formula applied to a TWI pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// `d = 1.6 mm · dp / (dp − dp_min)` exactly as the paper's Eq. (3).
    /// Needs no calibration; over-reads from perfect pixels by the
    /// perspective of the tangent view (DESIGN.md, "Perspective").
    Paper,
    /// Depth from the three grazing rays (tread, floor, TWI top) with the
    /// camera's intrinsics and the tire's ISO size from each sequence's
    /// `calibration.json` ([`crate::exact`]): no perspective bias. The
    /// default.
    #[default]
    Exact,
}

impl Method {
    /// Whether the method reads `calibration.json`.
    pub fn needs_calibration(self) -> bool {
        matches!(self, Self::Exact)
    }
}

/// What the traced outline's boundary map is computed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MapSmoothing {
    /// The raw frame: cheapest; sensor noise then weighs in every box's
    /// variance and dims the texture contrast the map scores (on the sun
    /// sweep a false TWI pass came through, −3.8 mm).
    None,
    /// The frame after the Gaussian (`gaussian_sigma`) only, the
    /// refinement's smoothing in bands (on setup II one sequence 0.62 mm
    /// off, MAE 0.124 mm against 0.073; no faster than `full` on real
    /// frames, whose two paths' bands cover much of the frame).
    Gaussian,
    /// The frame after the median and the Gaussian (the Canny's input):
    /// the whole frame is smoothed, and the refinement reads it directly.
    /// Default: the most accurate (no estimate > 1 mm off on the sun sweep).
    #[default]
    Full,
}

/// How the outline points per column are chosen for the groove search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OutlineMode {
    /// The paper's reading: per column the strongest near-horizontal pixel
    /// of the kept edge curves (adaptive Canny, linking, short-curve
    /// removal). Fails on textured roads, whose stones are stronger edges
    /// than the outline and fill the edge-intensity budget.
    Curves,
    /// One traced tire/road boundary across the image ([`crate::outline`]),
    /// refined to the Sobel maximum beside it. Default: on the rendered
    /// setup II frames (asphalt, gravel, noise, JPEG) it finds the outline
    /// where `curves` finds stones.
    #[default]
    Path,
}

/// How each column's outline point is placed between pixel rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Subpixel {
    /// The area under the step's intensity profile in linear light on the
    /// raw frame ([`crate::edge`]): exact on an anti-aliased or blurred
    /// step. On the setup-I dev frames the floor line's bias +0.071 →
    /// −0.007 px, the tread's +0.146 → +0.068 px (the same fits; the crate
    /// README's accuracy table). The default; the synthetic stony-road
    /// frames of `tests/frame.rs` read dp 0.6–0.7 px short with it.
    #[default]
    Area,
    /// The vertex of the parabola through the Sobel strengths of the
    /// smoothed frame at the ridge row and either side
    /// ([`MeasureConfig::paper`]'s); biased toward the darker side on sRGB
    /// frames (about 0.1 px on setup I) and between pixel centres.
    Parabola,
}

/// All parameters of the TireEye method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasureConfig {
    /// Depth formula: `"exact"` (grazing rays, needs each sequence's
    /// `calibration.json`; default) or `"paper"` (Eq. 3).
    pub method: Method,
    /// Median filter window: 3, 5, or 0/1 for none. Default 5: the paper's
    /// larger window removes road grain that a 3×3 leaves as edge fragments.
    pub median_size: usize,
    /// Gaussian σ in pixels before Canny. Default 1.4 (imageproc's and the
    /// classic Canny choice); the kernel radius is OpenCV's `round(3σ)`.
    pub gaussian_sigma: f64,
    /// Lower end of the edge-intensity target range (edge pixels / all pixels).
    /// Default [0.002, 0.008]: measured with `examples/tune_range.rs` on 21
    /// drawn frames (dark, bright, low-contrast, textured, rotated), the
    /// only range tried that every frame reached, with 1 hysteresis run each
    /// and the same dp accuracy as wider ranges (mean |error| 0.055 px).
    pub intensity_lo: f64,
    /// Upper end of the edge-intensity target range.
    pub intensity_hi: f64,
    /// Low threshold = ratio × high threshold. Default 0.5 (Canny's 1:2–1:3).
    pub low_high_ratio: f64,
    /// Most Canny hysteresis runs per frame in the adaptive search.
    pub max_tries: u32,
    /// When true, a frame whose edge intensity cannot be brought into the
    /// range is invalid even if a groove is found with the closest
    /// thresholds. Default false: a clean, low-noise frame may have fewer
    /// edges than `intensity_lo` at any threshold and still show its groove.
    pub require_intensity_in_range: bool,
    /// Gap tolerance in pixels: edge pixels up to `1 + gap_px` apart
    /// (Chebyshev distance) belong to the same curve. Absolute: it bridges
    /// the one- or two-pixel breaks that hysteresis leaves in an edge, at
    /// any resolution.
    pub gap_px: usize,
    /// Curves with fewer pixels than this fraction of the frame height are
    /// removed (dirt, road texture: their length scales with the image).
    /// Default 0.037: 40 pixels at 1080 rows.
    pub min_curve_frac: f64,
    /// Outline selection: `"path"` (traced boundary) or `"curves"` (paper).
    pub outline: OutlineMode,
    /// With `outline = "path"`, whether the adaptive Canny still runs. The
    /// traced outline does not use its edges, so it then only reports
    /// (thresholds, tries, edge intensity, the `edge_intensity_unreachable`
    /// reason). Default `false`: the Canny is skipped (the same depths,
    /// about 4 ms less per 1080p frame); frames report `tries` 0 and null
    /// thresholds and edge intensity. With `outline_map_smoothing` other than `"full"` the
    /// median and the Gaussian are then computed only in bands around the
    /// traced paths, where the refinement reads ([`crate::band`]; exactly
    /// the whole frame's smoothing).
    pub path_canny: bool,
    /// With `outline = "path"`: the frame the boundary map is computed on
    /// (`"none"`: raw, `"gaussian"`, `"full"`: median + Gaussian; see
    /// [`MapSmoothing`]). Default `"full"`.
    pub outline_map_smoothing: MapSmoothing,
    /// The outline's box sizes, grid and jump cost below are for an image
    /// this many rows high; a frame of another height scales them by
    /// `height / outline_scale_rows` (box sizes at least 1–2 pixels), since
    /// road texture, grooves and outline scale with the resolution. 0: no
    /// scaling. Default 1080.
    pub outline_scale_rows: usize,
    /// Half-width in columns of the two boxes of the outline boundary map
    /// ([`crate::outline`]). Default 8: 17 columns hold a few stones of a
    /// 1080p road texture, and a 30° outline stays within ±5 rows of the centre.
    pub outline_half_width_px: usize,
    /// Height in rows of each box of the boundary map. Default 12: enough
    /// pixels (204 per box) for a variance, short enough for a shallow notch.
    pub outline_box_height_px: usize,
    /// Variance floor (luma²) of the boundary map: two flat regions whose
    /// greys differ by much less than its square root do not count. Default 16.
    pub outline_noise_floor: f64,
    /// Cost of a step of more than one row in the traced outline (nats per
    /// pixel × columns; an outline column earns ~1). Default 10: on the
    /// rendered setup II sequences (`examples/measure_dir`) 6 let the path
    /// stray onto stones near the groove (17 of 120 frames off by > 2 px),
    /// 10 gave 10 of 120 and all three sequences an estimate.
    pub outline_jump_cost: f64,
    /// Additional cost per row of such a step. Default 0.02.
    pub outline_jump_cost_per_px: f64,
    /// Grid spacing in pixels of the boundary map and the traced path (the
    /// path is refined on every column afterwards). Default 4: the boxes
    /// are 17 × 12 pixels, so a 4-pixel grid loses little, at 1/16 of the cost.
    pub outline_stride_px: usize,
    /// Gain (nats per pixel) below which a path point earns nothing. Default 0.3.
    pub outline_min_gain: f64,
    /// Where the traced outline holds no groove, or its groove is narrower
    /// than the boxes (`2 · outline_half_width_px + 1` columns, scaled), the
    /// frame's outline is traced again with its boxes, grid and jump cost
    /// this many times the first pass's (after the frame-height scaling),
    /// and the groove searched on that; where that finds one, it is the
    /// frame's. A groove narrower than about the first pass's boxes (a
    /// 20 px groove under 17 × 12 px boxes on a 4 px grid, two jumps of
    /// cost 10: a wide-angle lens far from the tire) is straddled by every
    /// box of the map and crossed at the tread's level, or cut short;
    /// finer boxes follow it into the notch. Frames whose first pass finds
    /// a groove as wide as its boxes keep it, and the second pass's groove
    /// is read only where it is under twice their width (finer boxes
    /// follow a textured road's stones more readily).
    /// 0: no second pass. Default 0.5: 9 × 6-pixel boxes on a 2-pixel
    /// grid, jump cost 5 at 1080 rows (on the field-of-view sweep's 130°
    /// dev cell MAE 0.23 mm; 0.33, every pixel, 0.18 mm, but it cuts a
    /// drawn 16 px notch with vertical walls to a V and finds no groove).
    pub outline_fine_scale: f64,
    /// How the second pass's outline points are placed sub-pixel (as
    /// `subpixel`). Default `"area"`: beside a floor a dozen pixels wide
    /// between walls a dozen pixels deep, the smoothed frame's Sobel ridge
    /// that the parabola reads is pulled by the walls within the median's
    /// and the Gaussian's reach; the area estimate reads the raw frame over
    /// a few rows of the step (on the field-of-view sweep's 130° dev cell,
    /// at `outline_fine_scale` 0.33, MAE 0.30 mm with the parabola, 0.18 mm
    /// with the area).
    pub outline_fine_subpixel: Subpixel,
    /// A third outline path whose brighter side may change from column to
    /// column: under the wheel arch the tire is brighter than the road in
    /// the arch's shadow and darker than the sunlit road beside it, and
    /// neither signed path follows the whole outline. It is traced on the
    /// boundary map's magnitude and refined, per column, to the Sobel
    /// ridge of the sign the map has there, and searched where a tenth or
    /// more of its columns follow the other sign than the better signed
    /// path. Default false: on the development splits it moved no
    /// scenario's coverage by more than one sequence (speed 24/24, sun
    /// 17 → 16 of 36 with one gross error fewer, setup II 20/24), and it
    /// costs 0.5–0.7 ms of a setup II frame's 6 ms.
    pub outline_either_path: bool,
    /// The either-sign path is read first where its score exceeds the
    /// better signed path's by more than this fraction, else after both
    /// (an alternative for the track). Default 0: first wherever it
    /// scores more (with the path searched on every frame, 0, 0.2 and 0.5
    /// gave the same coverage within one sequence a scenario on the
    /// development splits of the speed, sun and setup II scenarios).
    pub outline_either_margin: f64,
    /// Half-width of the texture image's window, pixels at
    /// `outline_scale_rows` (scaled like the outline sizes): the frame's
    /// local variance, whose boundary map separates a textured road from
    /// smooth rubber whatever their brightness; its paths are tried after
    /// the others. 0: none.
    pub outline_texture_radius_px: usize,
    /// A frame whose 99th-percentile luma is below this is "too dark".
    pub min_p99_luma: u8,
    /// Smallest groove depth (vertical extent) considered a groove, as a
    /// fraction of the frame height (the groove search sees one frame, and
    /// the image of the tire scales with it). Default 0.0037: 4 pixels at
    /// 1080 rows.
    pub min_groove_depth_frac: f64,
    /// Smallest groove width, as a fraction of the frame height. Default
    /// 0.0074: 8 pixels at 1080 rows.
    pub min_groove_width_frac: f64,
    /// Widest groove at the tread surface, as a fraction of the frame
    /// height: the window of the local tread envelope (a morphological
    /// opening of the outline) that finds notches on a curved outline.
    /// Default 0.37 (400 pixels at 1080 rows): above the widest groove of
    /// the drawn 1080p frame (180 px, 0.17), of setup I's nearest camera
    /// (120 mm: about 120 px, 0.11) and of the field-of-view sweep's 22°
    /// lens (about 235 px, 0.22), below a rib-plus-groove span.
    pub max_groove_width_frac: f64,
    /// Most depth over width, dp over the groove's width in pixels, of a
    /// notch read as a groove. Seen at the grazing line both scale as one
    /// over the distance to it, so their ratio is about the groove's depth
    /// over its width, magnified by the view by 1–1.5: a main groove is
    /// at most about as deep (8 mm new) as it is wide. A thin slit tens of
    /// times deeper than wide is a shadow's edge or a sipe seen edge-on.
    /// Default 3.0: on the development splits (setup II, the speed, sun
    /// and field-of-view sweeps, setup III) the frames read within 2 px of
    /// the groove reach 2.04. 0: no bound.
    pub max_groove_aspect: f64,
    /// The tread line is fitted over the ribs adjoining the groove, at most
    /// this many groove widths outward from each wall (less where the next
    /// groove or lateral feature comes first). Default 3.0: the parabola
    /// over the whole rib halves the tread line's error on the setup-I dev
    /// frames against one width (MAE 0.056 → 0.022 px; the crate README),
    /// though on a synthetic stony road (tests/frame.rs) it moves dp by
    /// 0.7 px. [`MeasureConfig::paper`]'s 1.0 is a short chord, close to
    /// the curved outline (crown drop, perspective) at the groove centre.
    pub tread_flank_widths: f64,
    /// Shape fitted to the adjoining ribs: `"line"` or `"parabola"`.
    pub tread_model: TreadModel,
    /// Columns within this fraction of the groove width next to each wall
    /// are left out of the floor fit (wall fillets, corner blur).
    pub wall_margin_frac: f64,
    /// Columns within this fraction of the groove width next to each wall
    /// are left out of the tread fit: the ribs' edges round down into the
    /// groove (on the setup-I dev frames up to about a quarter of the width
    /// past the wall at mid-depth), which pulls a tread fit that reaches
    /// them into the tire. Default 0.25 (the crate README's accuracy
    /// table); [`MeasureConfig::paper`]'s 0 fits every rib column.
    pub tread_wall_margin_frac: f64,
    /// Least residual in pixels beyond which an edge point is an outlier
    /// in the robust line fits: the placement noise of an anti-aliased
    /// edge, a fraction of a pixel at any resolution (absolute). Default 1.5.
    pub fit_outlier_px: f64,
    /// The fits' outlier residual as a fraction of the groove's width,
    /// where that is larger than `fit_outlier_px`: the outline is the image
    /// of a circle whose radius in pixels scales as the groove's width, so
    /// a line (or tangent parabola) over the groove and its ribs departs
    /// from it by an amount that grows with the width. Default 0.01: 1.5 px
    /// from a 150 px groove on (wider than setups I and II at 1080 rows);
    /// on a 554 px groove (3840×2160, 16° field of view) the floor's
    /// residuals to the tread-parallel line exceed 1.5 px and every frame
    /// was refused (`groove_cut_off`), 3 px reads dp within 0.1 px.
    pub fit_outlier_width_frac: f64,
    /// How each column's outline point is placed sub-pixel: `"area"`
    /// (default) or `"parabola"` ([`MeasureConfig::paper`]'s).
    pub subpixel: Subpixel,
    /// The frames' transfer function, which `subpixel = "area"` decodes
    /// to light: `"srgb"` or `"linear"`.
    pub subpixel_encoding: Encoding,
    /// Rows summed either side of the ridge row by `subpixel = "area"`
    /// (the window must hold the blurred step: 2 holds a blur σ up to
    /// about 0.7 px). Default 2: on the setup-II dev frames (textured road
    /// beside sharp steps) frame dp median |error| 0.093 px against 0.110
    /// with 3 (flank 3.0); the same on setup I.
    pub subpixel_half_window_px: usize,
    /// Rows beyond each end of that window whose median is the side's
    /// level. Default 2.
    pub subpixel_level_px: usize,
    /// TWI detection: a frame is a TWI frame when its dp is below
    /// `(1 − twi_drop_frac)` × the median dp of its neighbours.
    pub twi_drop_frac: f64,
    /// Half-width in frames of the neighbourhood whose median dp is the
    /// reference for TWI detection.
    pub twi_baseline_half_window: usize,
    /// Number of non-TWI frames on each side of a pass whose dp is the
    /// paper's "dp from the adjacent frames".
    pub twi_adjacent_frames: usize,
    /// Fewest of those on each side for a pass to be estimated (where the
    /// sequence holds fewer than `twi_adjacent_frames` usable frames on a
    /// side: a short sequence, frames off track). Default 1.
    pub twi_min_adjacent_frames: usize,
    /// The adjacent frames begin where dp is back within this fraction of
    /// (plateau − dp_min) of the plateau (the TWI's ramps are left out).
    /// Default 0.1: on the rendered setup-i sequence 1 (a slow wheel, the
    /// TWI and its ramps in view for 25 frames) the frames just outside the
    /// detected dip read 44.5 px against a plateau of 59.
    pub twi_plateau_tol_frac: f64,
    /// TWI frames separated by at most this many other frames form one pass.
    pub twi_merge_gap_frames: usize,
    /// A pass is split in two at a frame whose dp rises above the
    /// shallower of the dips before and after it by more than this
    /// fraction of that dip's height (dp recovers between two dips: a
    /// misread frame or two beside the real TWI). Default 0.3: on the
    /// rendered sun sweep a two-frame misread joined to a real dip rises
    /// 0.7 of the dip's height between them, the frames inside real dips
    /// scatter by under 0.1 of it.
    pub twi_split_rise_frac: f64,
    /// When a pass's lowest frame borders a frame that was not measured
    /// or is off track, its floor counts as seen only if the last step of
    /// dp into it is at most half the step before it, or at most this
    /// fraction of the TWI height and half the steepest step of the
    /// descent (a slowly turning wheel's shoulder falls a small part of
    /// the height a frame all the way down); otherwise the pass is rejected
    /// (`dip_floor_unseen`). Default 0.25: on the rendered sun sweep ramps
    /// cut by unread floor frames fall by 0.47–0.58 of the height in their
    /// last step, at full speed; on setup II real floors beside misread
    /// frames are reached with steps of 0.04–0.21.
    pub twi_floor_step_frac: f64,
    /// A pass is rejected when dp before and after it differ by more than
    /// this fraction of the TWI height in pixels (the dip did not recover).
    pub twi_recovery_frac: f64,
    /// A groove whose centre lies farther than this fraction of the
    /// groove's width from the track's (or, between consecutive frames
    /// around a pass, from the last frame's) is another notch: off the
    /// track, and a pass over such a jump is rejected. The neighbouring
    /// main groove lies a rib pitch away, three to four groove widths on
    /// passenger tires (DESIGN.md: 8–12 mm grooves, 3–4 across the tread).
    /// Default 0.6 (38 px for the 55–65 px median grooves of setups I and
    /// II at 1080 rows): on their test frames the centre of the groove
    /// moves by at most 0.35 of its width between frames, the other notches
    /// frames measure lie 1.2 widths away or more.
    pub max_groove_shift_frac: f64,
    /// Whether the sequence's track is found among every groove the frames
    /// hold (measured and alternatives) and frames off it are read from an
    /// alternative on it (`sequence::select_track`). Default true: on the
    /// rendered setup III sequences the groove is measured first in under
    /// a third of the frames and is an alternative in most of the rest.
    pub track_from_alternatives: bool,
    /// A frame whose groove width differs from the running median width
    /// by more than this fraction of it is off track (another notch).
    /// Default 0.5: the width at mid-depth varies by up to ~±20 % between
    /// frames on the rendered setups (wear, TWI, lateral grooves beside it).
    pub max_groove_width_change_frac: f64,
    /// A frame on the track whose floor fit holds fewer points than this
    /// fraction of the median over the sequence's frames on the track is
    /// left out (`thin_floor_frames`): a path that cut across the open
    /// notch along a stone's or a shadow's edge crosses the floor's columns
    /// over part of them, and the fit keeps only those that lie on one
    /// line; a floor or a TWI's top spans the groove's width. 0 keeps every
    /// frame. Default 0.7: on the rendered speed sweep's development split
    /// (rolling on asphalt) such frames hold 0.18–0.43 of the median,
    /// floors and TWI tops 0.77 or more in 95 % of frames.
    pub min_floor_points_frac: f64,
    /// Passes whose TWI height as a share of their dp lies within this
    /// fraction of another's second each other. An accepted pass under
    /// `1 − this` of the largest share seconded among the accepted and
    /// the `dip_floor_unseen` passes (a frame that caught the TWI's ramp:
    /// a fast wheel) or over `1 + this` of the largest share seconded
    /// among the accepted (a misread) is rejected (`partial_view`,
    /// `uncorroborated`). 0 keeps every accepted pass.
    /// Default 0.1: a revolution's six TWIs differ by about 1.25 % of the
    /// depth, and at 3–5 km/h the passes' depths read 0–60 % above the
    /// truth on the speed sweep's development split.
    pub twi_agree_frac: f64,
    /// A pass whose TWI height `h_twi_px` is less than this many robust
    /// standard deviations of dp's frame-to-frame scatter around it
    /// (`1.4826 · median |step| / √2` over the frames within
    /// `twi_baseline_half_window`) is rejected (`dip_within_noise`): the
    /// notch measured has no stable floor. Default 5: on the rendered sun
    /// sweep the false dips of shoulder notches read at 110–360 px are
    /// 0.5–1.8 of their scatter; real dips on setups I, II and the sun
    /// sweep 11 or more.
    pub twi_min_dip_noise_ratio: f64,
    /// A pass whose adjacent dp differs from the median dp of the
    /// sequence's usable frames by more than this fraction of it is
    /// rejected (`adjacent_disagrees`): the frames around it read another
    /// notch. The median is over every usable frame, TWI frames included:
    /// it is the plateau's dp while the plateau holds most frames, whatever
    /// part of dp the dip is (a fifth on a new tire, all of it at the legal
    /// limit). A dip longer than the plateau (a wheel this slow past the
    /// TWI) is refused rather than read. A median over the non-TWI frames
    /// alone would agree with a track that is another edge moving steadily
    /// through the frames, whose sawtooth reads as dips. Default 0.25: the
    /// adjacent frames lie past the TWI's ramps, within
    /// `twi_plateau_tol_frac` of the plateau.
    pub twi_adjacent_max_dev_frac: f64,
    /// A pass whose adjacent dp is under this fraction of the sequence's
    /// plateau (the highest running median of five usable non-TWI frames'
    /// dp) is rejected (`adjacent_below_plateau`): the frames around it lie
    /// inside a longer, shallower dip and it is that dip's deepest part.
    /// 0 turns the check off. Default 0.9: on the development splits of the
    /// speed, field-of-view and setup III scenarios accepted passes' adjacent
    /// dp lies at 0.979 or more of the plateau, a pass inside the 30-frame
    /// dip of a wheel at 0.6 km/h (read 11.4 mm for 5.0) at 0.756.
    pub twi_adjacent_min_plateau_frac: f64,
    /// A pass whose lowest dp is at most this fraction of its adjacent dp
    /// reads the TWI flush with the tread: the groove is closed there, the
    /// tread is worn to the TWI's height or below, and the pass reports
    /// `twi_height_mm` flagged as at the legal limit (`twi_flush`;
    /// Eq. (3) gives at most `twi_height_mm / (1 − this)` there). Default
    /// 0.1: 1.78 mm with the 1.6 mm TWI, a remaining notch of a tenth of
    /// the groove's depth in pixels.
    pub twi_flush_frac: f64,
    /// A frame that reads no groove on the sequence's track is read from
    /// its outline at the track (`sequence::read_on_track`) only where the
    /// outline over the groove is an edge as strong as at least this
    /// fraction of the ribs' beside it (median Sobel magnitudes): a TWI
    /// top closing the groove is rubber against the road as the tread
    /// is, while a traced path that crosses an open groove at the tread's
    /// level runs over little contrast. Default 0.8: on the rendered
    /// depth sweep (seed 3000) the frames over a flush or nearly flush TWI
    /// read 0.98–1.01, a path across an open groove on setup II (seed
    /// 5151, sequence 23) 0.51.
    pub track_read_contrast_frac: f64,
    /// A frame is read from its outline at the track only where that
    /// outline's tread line passes within this fraction of the track's
    /// median dp of the row where the frames around it see the tread
    /// (the tread does not move by a good part of the groove's depth
    /// between frames; another traced boundary — a shadow's edge — is
    /// elsewhere). Default 0.25: the tread row scatters by about a tenth
    /// of dp between frames on the rendered setup II (vibration), by
    /// under a twentieth on setup I.
    pub track_read_max_tread_shift_frac: f64,
    /// TWI height in mm (UNECE R30: 1.6).
    pub twi_height_mm: f64,
    /// A pass whose dip (the frames between its adjacent frames) holds at
    /// least this many read frames takes its TWI height from a fit of the
    /// dip's profile over all of them (`sequence::profile`: a flat top and
    /// parabolic shoulders) instead of its lowest frame alone. Default 4;
    /// 0 reads the lowest frame ([`MeasureConfig::paper`]'s).
    pub twi_profile_min_frames: usize,
    /// Length of the TWI's plateau along the circumference in mm (its
    /// top, ramps left out; R30 TWIs are about 12 mm long at the floor),
    /// the flat part of the profile `twi_profile_min_frames` fits.
    pub twi_plateau_mm: f64,
    /// Where at least this many passes of a sequence show their TWI's dip
    /// (accepted, or refused only as `dip_floor_unseen` or
    /// `partial_view`), the depth comes from one fit of them all as a
    /// train of equal dips, one every TWI spacing (`sequence::profile`:
    /// each pass caught at another phase of its TWI). Default 3; 0 reads
    /// the passes one by one ([`MeasureConfig::paper`]'s).
    pub twi_train_min_passes: usize,
    /// TWIs about the circumference (6 on passenger tires), which sets a
    /// train's curvature from its period.
    pub twi_count: u32,
    /// Estimates above this depth in mm are physically impossible for a
    /// passenger tire (new tread is ~8 mm) and rejected.
    pub max_depth_mm: f64,
}

/// The default: `method = "exact"` (each sequence's `calibration.json`)
/// with the step's area for sub-pixel rows, the tread line fitted over
/// three groove widths beside each wall, a quarter of the width at the
/// rib edges left out, and the TWI height fitted from each pass's dip
/// profile (4 read frames or more) or from a train of three passes or
/// more. [`MeasureConfig::paper`] is the configuration that needs no
/// calibration.
impl Default for MeasureConfig {
    fn default() -> Self {
        Self {
            method: Method::Exact,
            subpixel: Subpixel::Area,
            tread_flank_widths: 3.0,
            tread_wall_margin_frac: 0.25,
            twi_profile_min_frames: 4,
            twi_train_min_passes: 3,
            ..Self::paper()
        }
    }
}

impl MeasureConfig {
    /// The paper's reading: Eq. (3) on each pass's lowest frame, with
    /// sub-pixel rows from the Sobel ridge and the tread line over the ribs
    /// one groove width beside each wall; needs no calibration. The
    /// baseline the README's tables show beside the default
    /// (`measure/paper.toml` holds the keys in which it differs).
    pub fn paper() -> Self {
        Self {
            method: Method::Paper,
            median_size: 5,
            gaussian_sigma: 1.4,
            intensity_lo: 0.002,
            intensity_hi: 0.008,
            low_high_ratio: 0.5,
            max_tries: 16,
            require_intensity_in_range: false,
            gap_px: 2,
            min_curve_frac: 0.037,
            outline: OutlineMode::Path,
            path_canny: false,
            outline_map_smoothing: MapSmoothing::Full,
            outline_scale_rows: 1080,
            outline_half_width_px: 8,
            outline_box_height_px: 12,
            outline_noise_floor: 16.0,
            outline_jump_cost: 10.0,
            outline_jump_cost_per_px: 0.02,
            outline_min_gain: 0.3,
            outline_fine_scale: 0.5,
            outline_fine_subpixel: Subpixel::Area,
            outline_either_path: false,
            outline_either_margin: 0.0,
            outline_texture_radius_px: 0,
            outline_stride_px: 4,
            min_p99_luma: 12,
            min_groove_depth_frac: 0.0037,
            min_groove_width_frac: 0.0074,
            max_groove_width_frac: 0.37,
            max_groove_aspect: 3.0,
            tread_flank_widths: 1.0,
            tread_model: TreadModel::Parabola,
            wall_margin_frac: 0.15,
            tread_wall_margin_frac: 0.0,
            fit_outlier_px: 1.5,
            fit_outlier_width_frac: 0.01,
            subpixel: Subpixel::Parabola,
            subpixel_encoding: Encoding::Srgb,
            subpixel_half_window_px: 2,
            subpixel_level_px: 2,
            twi_drop_frac: 0.1,
            twi_baseline_half_window: 15,
            twi_adjacent_frames: 3,
            twi_min_adjacent_frames: 1,
            twi_plateau_tol_frac: 0.1,
            twi_merge_gap_frames: 1,
            twi_split_rise_frac: 0.3,
            twi_floor_step_frac: 0.25,
            twi_recovery_frac: 0.5,
            max_groove_shift_frac: 0.6,
            track_from_alternatives: true,
            max_groove_width_change_frac: 0.5,
            min_floor_points_frac: 0.7,
            twi_agree_frac: 0.1,
            twi_min_dip_noise_ratio: 5.0,
            twi_adjacent_max_dev_frac: 0.25,
            twi_adjacent_min_plateau_frac: 0.9,
            twi_flush_frac: 0.1,
            track_read_contrast_frac: 0.8,
            track_read_max_tread_shift_frac: 0.25,
            twi_height_mm: 1.6,
            twi_profile_min_frames: 0,
            twi_plateau_mm: 7.0,
            twi_train_min_passes: 0,
            twi_count: 6,
            max_depth_mm: 12.0,
        }
    }

    /// The groove localisation's parameters for a frame `height` rows
    /// high: the fractions of the frame height resolved to pixels.
    pub fn groove_params(&self, height: usize) -> crate::groove::GrooveParams {
        self.groove_params_with(height, self.subpixel)
    }

    /// [`Self::groove_params`] for the second, finer outline pass (its
    /// outline points placed by `outline_fine_subpixel`).
    pub fn fine_groove_params(&self, height: usize) -> crate::groove::GrooveParams {
        self.groove_params_with(height, self.outline_fine_subpixel)
    }

    /// [`Self::groove_params`] with the outline points placed by `subpixel`.
    fn groove_params_with(&self, height: usize, subpixel: Subpixel) -> crate::groove::GrooveParams {
        let rows = |frac: f64| frac * height as f64;
        let min_width_px = frame_px(rows(self.min_groove_width_frac), 0);
        crate::groove::GrooveParams {
            min_depth_px: rows(self.min_groove_depth_frac),
            min_width_px,
            wall_margin_frac: self.wall_margin_frac,
            tread_wall_margin_frac: self.tread_wall_margin_frac,
            outlier_px: self.fit_outlier_px,
            outlier_width_frac: self.fit_outlier_width_frac,
            // Wider than the narrowest groove, whatever the frame.
            max_width_px: frame_px(rows(self.max_groove_width_frac), 1).max(min_width_px + 1),
            max_aspect: self.max_groove_aspect,
            min_flank_px: crate::groove::MIN_FLANK_PX,
            flank_widths: self.tread_flank_widths,
            tread_model: self.tread_model,
            edge: (subpixel == Subpixel::Area).then_some(crate::edge::EdgeParams {
                half_window_px: self.subpixel_half_window_px,
                level_px: self.subpixel_level_px,
                encoding: self.subpixel_encoding,
            }),
        }
    }

    /// Fewest pixels of a kept edge curve in a frame `height` rows high
    /// (`min_curve_frac` of it).
    pub fn min_curve_px(&self, height: usize) -> usize {
        frame_px(self.min_curve_frac * height as f64, 0)
    }

    /// The median and Gaussian before edge detection.
    pub fn smoothing(&self) -> crate::band::Smoothing {
        crate::band::Smoothing {
            median_size: self.median_size,
            sigma: self.gaussian_sigma,
        }
    }

    /// The outline parameters for a frame `height` rows high (scaled by
    /// `height / outline_scale_rows`, see there).
    pub fn outline_params(&self, height: usize) -> crate::outline::OutlineParams {
        self.outline_params_scaled(height, 1.0)
    }

    /// The second, finer pass's outline parameters for a frame `height`
    /// rows high (`outline_fine_scale` × [`Self::outline_params`]'s sizes);
    /// `None` where `outline_fine_scale` is 0.
    pub fn outline_fine_params(&self, height: usize) -> Option<crate::outline::OutlineParams> {
        (self.outline_fine_scale > 0.0)
            .then(|| self.outline_params_scaled(height, self.outline_fine_scale))
    }

    /// [`Self::outline_params`] with every size and the jump cost also
    /// times `factor`.
    fn outline_params_scaled(&self, height: usize, factor: f64) -> crate::outline::OutlineParams {
        let rows_scale = if self.outline_scale_rows == 0 {
            1.0
        } else {
            height as f64 / self.outline_scale_rows as f64
        };
        let scale = rows_scale * factor;
        let px = |v: usize, least: usize| frame_px(v as f64 * scale, least);
        crate::outline::OutlineParams {
            half_width_px: px(self.outline_half_width_px, 1),
            // Boxes are clipped to the frame and the refinement reaches
            // half a box either way: past twice the height nothing changes.
            box_height_px: px(self.outline_box_height_px, 2).min(2 * height.max(1)),
            noise_floor: self.outline_noise_floor as f32,
            jump_cost: (self.outline_jump_cost * scale) as f32,
            jump_cost_per_px: self.outline_jump_cost_per_px as f32,
            min_gain: self.outline_min_gain as f32,
            stride: px(self.outline_stride_px, 1),
            either_margin: self
                .outline_either_path
                .then_some(self.outline_either_margin as f32),
            texture_radius: (self.outline_texture_radius_px > 0)
                .then(|| frame_px(self.outline_texture_radius_px as f64 * scale, 1)),
        }
    }

    /// Reads a TOML file; every key is optional, unknown keys are errors
    /// naming the file and the key, and every value is checked
    /// ([`Self::validate`]) with the file named in the error.
    pub fn load(path: &Path) -> Result<Self, MeasureError> {
        let text = std::fs::read_to_string(path).map_err(|source| MeasureError::ConfigIo {
            path: path.to_path_buf(),
            source,
        })?;
        let config: Self = toml::from_str(&text).map_err(|e| {
            // A size set in pixels where the key is a fraction: name that key.
            let renamed = toml::from_str::<toml::Table>(&text).ok().and_then(|table| {
                PIXEL_KEYS
                    .iter()
                    .find(|(key, _, _)| table.contains_key(*key))
            });
            match renamed {
                Some(&(key, use_key, unit)) => MeasureError::ConfigPixelKey {
                    path: path.to_path_buf(),
                    key,
                    use_key,
                    unit,
                },
                None => MeasureError::Config {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                },
            }
        })?;
        config.validate().map_err(|e| e.in_file(path))?;
        Ok(config)
    }

    /// Checks every key's range (the TOML parser checks types): reals
    /// finite, sizes in pixels at most [`MAX_PX`], frame counts at most
    /// [`MAX_FRAMES`], and the relations between keys. The first key out
    /// of range is the error.
    pub fn validate(&self) -> Result<(), MeasureError> {
        let bad = |key: &'static str, value: String, expected: &str| {
            Err(MeasureError::ConfigValue {
                path: None,
                key,
                value,
                expected: expected.to_owned(),
            })
        };
        if !matches!(self.median_size, 0 | 1 | 3 | 5) {
            return bad("median_size", self.median_size.to_string(), "0, 1, 3 or 5");
        }
        if !(self.intensity_lo > 0.0
            && self.intensity_lo < self.intensity_hi
            && self.intensity_hi < 1.0)
        {
            return bad(
                "intensity_lo/intensity_hi",
                format!("[{}, {}]", self.intensity_lo, self.intensity_hi),
                "0 < intensity_lo < intensity_hi < 1",
            );
        }
        if self.require_intensity_in_range && self.outline == OutlineMode::Path && !self.path_canny
        {
            return bad(
                "require_intensity_in_range",
                "true".into(),
                "false when outline = \"path\" and path_canny = false (no edge intensity is measured)",
            );
        }
        use Bound::{Excl, Incl};
        let px = MAX_PX as f64;
        let reals: [(&'static str, f64, Bound, Bound); 36] = [
            (
                "tread_wall_margin_frac",
                self.tread_wall_margin_frac,
                Incl(0.0),
                Incl(10.0),
            ),
            ("gaussian_sigma", self.gaussian_sigma, Incl(0.0), Incl(10.0)),
            ("low_high_ratio", self.low_high_ratio, Excl(0.0), Incl(1.0)),
            (
                "outline_noise_floor",
                self.outline_noise_floor,
                Incl(0.0),
                Incl(MAX_LUMA_VARIANCE),
            ),
            (
                "outline_jump_cost",
                self.outline_jump_cost,
                Incl(0.0),
                Incl(MAX_COST),
            ),
            (
                "outline_jump_cost_per_px",
                self.outline_jump_cost_per_px,
                Incl(0.0),
                Incl(MAX_COST),
            ),
            (
                "outline_min_gain",
                self.outline_min_gain,
                Incl(0.0),
                Incl(MAX_COST),
            ),
            (
                "outline_fine_scale",
                self.outline_fine_scale,
                Incl(0.0),
                Incl(1.0),
            ),
            (
                "outline_either_margin",
                self.outline_either_margin,
                Incl(0.0),
                Incl(MAX_COST),
            ),
            (
                "min_groove_depth_frac",
                self.min_groove_depth_frac,
                Excl(0.0),
                Incl(MAX_FRAME_FRAC),
            ),
            (
                "min_groove_width_frac",
                self.min_groove_width_frac,
                Incl(0.0),
                Incl(MAX_FRAME_FRAC),
            ),
            (
                "max_groove_width_frac",
                self.max_groove_width_frac,
                Excl(0.0),
                Incl(MAX_FRAME_FRAC),
            ),
            (
                "max_groove_aspect",
                self.max_groove_aspect,
                Incl(0.0),
                Incl(MAX_RATIO),
            ),
            (
                "min_curve_frac",
                self.min_curve_frac,
                Incl(0.0),
                Incl(MAX_FRAME_FRAC),
            ),
            (
                "tread_flank_widths",
                self.tread_flank_widths,
                Excl(0.0),
                Incl(10.0),
            ),
            ("fit_outlier_px", self.fit_outlier_px, Excl(0.0), Incl(px)),
            (
                "fit_outlier_width_frac",
                self.fit_outlier_width_frac,
                Incl(0.0),
                Incl(1.0),
            ),
            (
                "twi_plateau_tol_frac",
                self.twi_plateau_tol_frac,
                Incl(0.0),
                Excl(1.0),
            ),
            (
                "twi_split_rise_frac",
                self.twi_split_rise_frac,
                Excl(0.0),
                Incl(MAX_RATIO),
            ),
            (
                "twi_floor_step_frac",
                self.twi_floor_step_frac,
                Incl(0.0),
                Incl(1.0),
            ),
            (
                "twi_recovery_frac",
                self.twi_recovery_frac,
                Excl(0.0),
                Incl(MAX_RATIO),
            ),
            (
                "max_groove_shift_frac",
                self.max_groove_shift_frac,
                Excl(0.0),
                Incl(MAX_RATIO),
            ),
            (
                "max_groove_width_change_frac",
                self.max_groove_width_change_frac,
                Excl(0.0),
                Incl(MAX_RATIO),
            ),
            ("twi_agree_frac", self.twi_agree_frac, Incl(0.0), Excl(1.0)),
            (
                "min_floor_points_frac",
                self.min_floor_points_frac,
                Incl(0.0),
                Incl(1.0),
            ),
            (
                "twi_min_dip_noise_ratio",
                self.twi_min_dip_noise_ratio,
                Incl(0.0),
                Incl(MAX_RATIO),
            ),
            (
                "twi_adjacent_min_plateau_frac",
                self.twi_adjacent_min_plateau_frac,
                Incl(0.0),
                Incl(1.0),
            ),
            (
                "twi_adjacent_max_dev_frac",
                self.twi_adjacent_max_dev_frac,
                Excl(0.0),
                Incl(MAX_RATIO),
            ),
            (
                "twi_height_mm",
                self.twi_height_mm,
                Excl(0.0),
                Incl(MAX_DEPTH_MM),
            ),
            (
                "max_depth_mm",
                self.max_depth_mm,
                Excl(0.0),
                Incl(MAX_DEPTH_MM),
            ),
            (
                "twi_plateau_mm",
                self.twi_plateau_mm,
                Incl(0.0),
                Incl(MAX_DEPTH_MM),
            ),
            ("twi_drop_frac", self.twi_drop_frac, Excl(0.0), Excl(1.0)),
            ("twi_flush_frac", self.twi_flush_frac, Incl(0.0), Excl(1.0)),
            (
                "track_read_max_tread_shift_frac",
                self.track_read_max_tread_shift_frac,
                Excl(0.0),
                Incl(MAX_RATIO),
            ),
            (
                "track_read_contrast_frac",
                self.track_read_contrast_frac,
                Incl(0.0),
                Incl(MAX_RATIO),
            ),
            (
                "wall_margin_frac",
                self.wall_margin_frac,
                Incl(0.0),
                Excl(0.5),
            ),
        ];
        for (key, value, low, high) in reals {
            // NaN fails every comparison; infinities fail `is_finite`.
            if !(value.is_finite() && low.below(value) && high.above(value)) {
                let expected = format!(
                    "a finite number {} and {}",
                    low.describe("at least", "above"),
                    high.describe("at most", "below")
                );
                return bad(key, value.to_string(), &expected);
            }
        }
        let counts: [(&'static str, usize, usize, usize); 16] = [
            (
                "subpixel_half_window_px",
                self.subpixel_half_window_px,
                1,
                MAX_EDGE_ROWS,
            ),
            (
                "subpixel_level_px",
                self.subpixel_level_px,
                1,
                MAX_EDGE_ROWS,
            ),
            ("max_tries", self.max_tries as usize, 1, MAX_TRIES),
            ("gap_px", self.gap_px, 0, MAX_PX),
            ("outline_scale_rows", self.outline_scale_rows, 0, MAX_PX),
            (
                "outline_half_width_px",
                self.outline_half_width_px,
                0,
                MAX_OUTLINE_HALF_WIDTH_PX,
            ),
            (
                "outline_box_height_px",
                self.outline_box_height_px,
                1,
                MAX_PX,
            ),
            (
                "outline_stride_px",
                self.outline_stride_px,
                1,
                MAX_OUTLINE_STRIDE_PX,
            ),
            (
                "outline_texture_radius_px",
                self.outline_texture_radius_px,
                0,
                MAX_OUTLINE_HALF_WIDTH_PX,
            ),
            (
                "twi_baseline_half_window",
                self.twi_baseline_half_window,
                0,
                MAX_FRAMES,
            ),
            (
                "twi_adjacent_frames",
                self.twi_adjacent_frames,
                1,
                MAX_FRAMES,
            ),
            (
                "twi_profile_min_frames",
                self.twi_profile_min_frames,
                0,
                MAX_FRAMES,
            ),
            (
                "twi_train_min_passes",
                self.twi_train_min_passes,
                0,
                MAX_FRAMES,
            ),
            ("twi_count", self.twi_count as usize, 1, MAX_TWI_COUNT),
            (
                "twi_min_adjacent_frames",
                self.twi_min_adjacent_frames,
                1,
                self.twi_adjacent_frames.min(MAX_FRAMES),
            ),
            (
                "twi_merge_gap_frames",
                self.twi_merge_gap_frames,
                0,
                MAX_FRAMES,
            ),
        ];
        for (key, value, low, high) in counts {
            if !(low..=high).contains(&value) {
                let expected = if key == "twi_min_adjacent_frames" {
                    format!("{low} to twi_adjacent_frames ({high})")
                } else {
                    format!("{low} to {high}")
                };
                return bad(key, value.to_string(), &expected);
            }
        }
        if self.max_groove_width_frac <= self.min_groove_width_frac {
            return bad(
                "max_groove_width_frac",
                self.max_groove_width_frac.to_string(),
                "greater than min_groove_width_frac",
            );
        }
        Ok(())
    }
}

/// A bound of a real key's range.
#[derive(Debug, Clone, Copy)]
enum Bound {
    /// The value may equal it.
    Incl(f64),
    /// The value may not equal it.
    Excl(f64),
}

impl Bound {
    /// Whether `v` is on the upper side of this lower bound.
    fn below(self, v: f64) -> bool {
        match self {
            Self::Incl(b) => v >= b,
            Self::Excl(b) => v > b,
        }
    }

    /// Whether `v` is on the lower side of this upper bound.
    fn above(self, v: f64) -> bool {
        match self {
            Self::Incl(b) => v <= b,
            Self::Excl(b) => v < b,
        }
    }

    /// "at least 0" / "above 0" (the words for an inclusive / exclusive bound).
    fn describe(self, inclusive: &str, exclusive: &str) -> String {
        match self {
            Self::Incl(b) => format!("{inclusive} {b}"),
            Self::Excl(b) => format!("{exclusive} {b}"),
        }
    }
}

/// Sizes in pixels that the configuration takes as fractions: (the pixel
/// key, the key to use, its unit). A file that sets one is an error naming
/// both ([`MeasureError::ConfigPixelKey`]), not an unknown key alone.
const PIXEL_KEYS: [(&str, &str, &str); 5] = [
    (
        "min_groove_depth_px",
        "min_groove_depth_frac",
        "a fraction of the frame height (4 px at 1080 rows: 0.0037)",
    ),
    (
        "min_groove_width_px",
        "min_groove_width_frac",
        "a fraction of the frame height (8 px at 1080 rows: 0.0074)",
    ),
    (
        "max_groove_width_px",
        "max_groove_width_frac",
        "a fraction of the frame height (400 px at 1080 rows: 0.37)",
    ),
    (
        "max_groove_shift_px",
        "max_groove_shift_frac",
        "a fraction of the groove's width",
    ),
    (
        "min_curve_px",
        "min_curve_frac",
        "a fraction of the frame height (40 px at 1080 rows: 0.037)",
    ),
];

/// A frame-relative size resolved to whole pixels, at least `least`
/// (the float-to-integer cast saturates: a huge size is a huge window,
/// which the kernels clip to the frame).
fn frame_px(px: f64, least: usize) -> usize {
    (px.round() as usize).max(least)
}

/// Largest fraction of the frame height of any frame-relative size:
/// 100 frame heights, past any frame's width.
pub const MAX_FRAME_FRAC: f64 = 100.0;

/// Largest size in pixels of any window, width, gap, shift or count of
/// pixels in the configuration: 65 536, past any frame the method reads
/// (1080p is 1920 × 1080) yet small enough that no buffer sized from it
/// (a window padded by its width, a band of rows) can exhaust memory.
pub const MAX_PX: usize = 65_536;

/// Largest count of frames of a window, gap or side: 65 536 (about 36
/// minutes at 30 fps), which bounds the per-frame neighbourhoods'
/// work.
pub const MAX_FRAMES: usize = 65_536;

/// Most Canny hysteresis runs per frame: the threshold search halves an
/// integer interval of at most 1 443 strengths, so tries beyond a few
/// dozen never run; 1 000 only keeps a typo from meaning "forever".
pub const MAX_TRIES: usize = 1_000;

/// Largest outline box half-width (the block sums' window bound, see
/// [`crate::outline`]).
pub const MAX_OUTLINE_HALF_WIDTH_PX: usize = 256;

/// Largest outline grid spacing.
pub const MAX_OUTLINE_STRIDE_PX: usize = 16;

/// Largest variance floor: the variance of 8-bit luma is at most 127.5².
pub const MAX_LUMA_VARIANCE: f64 = 16_256.25;

/// Largest outline cost or gain (nats per pixel × columns): far above
/// the ~1 an outline column earns.
pub const MAX_COST: f64 = 1e6;

/// Largest ratio or fraction that is not bounded by 1.
pub const MAX_RATIO: f64 = 1e6;

/// Largest depth or TWI height in mm: far above any tire's tread (8 mm new).
pub const MAX_DEPTH_MM: f64 = 1_000.0;

/// Most TWIs about a circumference `twi_count` may give.
pub const MAX_TWI_COUNT: usize = 64;

#[cfg(test)]
mod tests;
