//! What `frames.jsonl` and `truth.json` hold (DESIGN.md, "Dataset written
//! by tireeye render"): the camera label, per-frame outlines and flags, and
//! the per-sequence tire, groove and TWI truth.

use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::scenario::{LightParams, SequenceParams, Surface};
use crate::tire::{TireGeometry, TireSpec, wrap_angle};

use super::*;

/// Camera as OpenCV stores it, for `frames.jsonl`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraLabel {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// 3×3 camera matrix, row-major.
    #[serde(rename = "K")]
    pub k: [[f64; 3]; 3],
    /// `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
    /// World-to-camera rotation, row-major.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// World-to-camera translation, mm.
    pub t: [f64; 3],
}

impl CameraLabel {
    /// From a camera.
    pub fn from_camera(c: &Camera) -> Self {
        Self {
            width: c.intrinsics.width,
            height: c.intrinsics.height,
            k: c.intrinsics.k_matrix(),
            dist: c.intrinsics.dist,
            r: c.r.transpose().to_cols_array_2d(),
            t: c.t.to_array(),
        }
    }
}

/// Camera–tire relative motion applied in this frame (the vibration effect's
/// vibration): the offset of the camera in its own (untilted) axes, see
/// [`crate::effects::vibration::VibrationOffset`]; zeros without vibration.
pub type Vibration = crate::effects::vibration::VibrationOffset;

/// Per-frame flags.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameFlags {
    /// A TWI of the centred groove raises the floor outline at the truth
    /// column (`twi_raise_px` > [`TWI_IN_VIEW_PX`]).
    pub twi_in_view: bool,
    /// A stone lies near the grazing line of the centred groove.
    pub debris_in_view: bool,
    /// The lens is soiled (spots or a veiling film).
    pub soiling: bool,
    /// Steering angle of the frame, degrees; non-zero means the paper's
    /// measurement does not apply.
    #[serde(default)]
    pub steer_deg: f64,
    /// Snow or mud in the centred groove raises the visible floor outline at
    /// the truth column (`fill_raise_px` > [`TWI_IN_VIEW_PX`]).
    #[serde(default)]
    pub fill_in_view: bool,
    /// A blob on the tread bar puts a bump on its outline
    /// (`tread_debris_px` not empty).
    #[serde(default)]
    pub tread_debris_in_view: bool,
}

/// A bump on the tread bar's outline from a blob stuck on a rib.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DebrisBump {
    /// Index of the blob in `truth.json`'s `tread_debris`.
    pub blob: usize,
    /// Column of the blob centre's projection, px.
    pub u_px: f64,
    /// Row of the perceived (bumped) outline at that column, px.
    pub v_px: f64,
    /// How far the blob moves the outline towards the road there, px.
    pub raise_px: f64,
    /// Half the blob's projected width, px (the bump spans about
    /// `u_px ± half_width_px`).
    pub half_width_px: f64,
}

/// One line of `frames.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Frame index in the sequence.
    pub index: usize,
    /// Time since the first frame, s.
    pub time_s: f64,
    /// The trigger window of the frame with `motion.twi_windows` (frames of
    /// one window are consecutive at the frame rate; windows lie one TWI
    /// spacing apart); absent for a continuous run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger_window: Option<usize>,
    /// Wheel angle α, degrees.
    pub wheel_angle_deg: f64,
    /// Wheel centre, world frame, mm.
    pub wheel_centre_mm: [f64; 3],
    /// Road texture offset (x, y), mm.
    pub road_offset_mm: [f64; 2],
    /// The camera of this frame (vibration included).
    pub camera: CameraLabel,
    /// Vibration offsets applied.
    pub vibration: Vibration,
    /// Light.
    pub light: LightParams,
    /// Road surface.
    pub surface: Surface,
    /// Tread-surface outline at the truth column, (u, v) px, distorted.
    pub tread_line_px: [f64; 2],
    /// Groove-floor outline at the truth column, (u, v) px, distorted.
    pub floor_line_px: [f64; 2],
    /// `floor v − tread v`, px.
    pub dp_px: f64,
    /// How far TWIs raise the floor outline in this frame, px (0 when none).
    pub twi_raise_px: f64,
    /// Perceived groove-floor outline at the truth column (snow or mud on
    /// the floor; equal to `floor_line_px` when none reaches the rays), px.
    /// `None` only in datasets written without perceived outlines.
    #[serde(default)]
    pub perceived_floor_line_px: Option<[f64; 2]>,
    /// `perceived floor v − tread v`, px: what a perfect edge detector
    /// measures (equal to `dp_px` when nothing occludes).
    #[serde(default)]
    pub perceived_dp_px: Option<f64>,
    /// How far snow or mud raises the floor outline, px (0 when none).
    #[serde(default)]
    pub fill_raise_px: f64,
    /// Bumps that blobs on the tread bar put on its outline.
    #[serde(default)]
    pub tread_debris_px: Vec<DebrisBump>,
    /// World angles θ of the centred groove's TWI centres, degrees in
    /// (−180, 180] (0 = front at wheel-centre height, +90 = top).
    pub twi_world_deg: Vec<f64>,
    /// Flags.
    pub flags: FrameFlags,
}

/// The outlines of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outlines {
    /// Truth column, px.
    pub u_px: f64,
    /// Tread line row, px.
    pub tread_v_px: f64,
    /// Floor line row with TWIs, px.
    pub floor_v_px: f64,
    /// Floor line row without TWIs, px.
    pub bare_floor_v_px: f64,
}

impl Outlines {
    /// `floor − tread`, px.
    pub fn dp_px(&self) -> f64 {
        self.floor_v_px - self.tread_v_px
    }

    /// TWI raise of the floor line, px (solver noise below
    /// [`RAISE_NOISE_PX`] → 0).
    pub fn twi_raise_px(&self) -> f64 {
        let raise = self.bare_floor_v_px - self.floor_v_px;
        if raise > RAISE_NOISE_PX { raise } else { 0.0 }
    }
}

/// A TWI in `truth.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwiTruth {
    /// Index within its groove.
    pub index: usize,
    /// Tire-frame angle ψ of its centre, degrees (world θ = ψ − α).
    pub angle_deg: f64,
    /// Length at the floor, ramps included, mm.
    pub length_mm: f64,
    /// Ramp length at each end, mm.
    pub ramp_mm: f64,
    /// Height above the groove floor, mm.
    pub height_mm: f64,
}

/// A main groove in `truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrooveTruth {
    /// Index (ascending y).
    pub index: usize,
    /// Centre, tire-frame y, mm.
    pub centre_y_mm: f64,
    /// Width at the worn surface (between the wall tops), mm.
    pub width_mm: f64,
    /// Width of the floor between the walls' lines, mm.
    pub floor_width_mm: f64,
    /// Wall draft from radial, degrees.
    pub draft_deg: f64,
    /// Floor fillet radius, mm.
    pub fillet_mm: f64,
    /// Floor radius, mm.
    pub floor_radius_mm: f64,
    /// Tread surface radius above the centre, mm.
    pub surface_radius_mm: f64,
    /// True depth, mm.
    pub depth_mm: f64,
    /// Its TWIs.
    pub twis: Vec<TwiTruth>,
}

/// Tire description in `truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TireTruth {
    /// ISO size and its numbers.
    pub spec: TireSpec,
    /// Sidewall height, mm.
    pub sidewall_mm: f64,
    /// ISO outer diameter (new tire), mm.
    pub outer_diameter_mm: f64,
    /// ISO outer radius, mm.
    pub outer_radius_mm: f64,
    /// Crown radius of the worn tire = wheel-centre height, mm.
    pub crown_radius_mm: f64,
    /// New tread depth, mm.
    pub new_depth_mm: f64,
    /// Current depth (at `wear_reference_y_mm`; every groove's own depth is
    /// in `grooves`), mm.
    pub depth_mm: f64,
    /// Tread width, mm.
    pub tread_width_mm: f64,
    /// Crown drop of the new surface at the tread edge, mm.
    pub crown_drop_mm: f64,
    /// Uneven wear: depth of the last groove (largest y) minus the first's,
    /// linear across the width, mm (0 = even wear).
    #[serde(default)]
    pub wear_gradient_mm: f64,
    /// y where the groove depth is `depth_mm` under uneven wear (the centred
    /// groove's centre), mm.
    #[serde(default)]
    pub wear_reference_y_mm: f64,
    /// The surface model in words.
    pub surface_model: String,
}

/// `truth.json` of one sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceTruth {
    /// Global sequence index.
    pub sequence: usize,
    /// Sequence seed.
    pub seed: u64,
    /// Tire.
    pub tire: TireTruth,
    /// Wheel centre at frame 0, world frame, mm.
    pub wheel_centre_mm: [f64; 3],
    /// Index of the centred groove.
    pub centred_groove: usize,
    /// True depth of the centred groove, mm.
    pub depth_mm: f64,
    /// Every main groove.
    pub grooves: Vec<GrooveTruth>,
    /// The paper's estimate from perfect pixels and its error (perspective).
    pub perspective: PerspectiveTruth,
    /// Snow or mud in the grooves (tire frame; not rubber, so not in the
    /// depths).
    #[serde(default)]
    pub fills: Vec<crate::tire::GrooveFill>,
    /// Blobs on the tread bar (spheres, tire frame).
    #[serde(default)]
    pub tread_debris: Vec<crate::effects::dirt::BlobPlacement>,
    /// The error of the camera calibration written to `calibration.json`
    /// (reported minus true intrinsics); `None` in datasets without one.
    #[serde(default)]
    pub calibration_error: Option<crate::calibration::CalibrationError>,
    /// The resolved parameters.
    pub params: SequenceParams,
}

/// Describes the tire and its grooves for `truth.json`.
pub fn tire_truth(geom: &TireGeometry) -> (TireTruth, Vec<GrooveTruth>) {
    let p = &geom.params;
    let tire = TireTruth {
        spec: geom.spec.clone(),
        sidewall_mm: geom.spec.sidewall_mm(),
        outer_diameter_mm: geom.spec.outer_diameter_mm(),
        outer_radius_mm: geom.spec.outer_radius_mm(),
        crown_radius_mm: geom.max_radius_mm(),
        new_depth_mm: p.new_depth_mm,
        depth_mm: p.depth_mm,
        tread_width_mm: p.tread_width_mm,
        crown_drop_mm: p.crown_drop_mm,
        wear_gradient_mm: p.wear_gradient_mm,
        wear_reference_y_mm: p.wear_reference_y_mm,
        surface_model: "tire frame: point (r cos psi, y, r sin psi), world = wheel_centre + rot_y(wheel_angle) * point; \
            surface r(y) = outer_radius - crown_drop*(2y/tread_width)^2 - (new_depth - depth) \
            + wear_gradient*(y - wear_reference_y)/(y_last_groove - y_first_groove); \
            groove floor r = floor_radius (flat); TWI: floor + height over |s| <= length/2 - ramp, linear ramps, \
            s = arc length at the floor radius from the TWI centre"
            .into(),
    };
    let grooves = geom
        .grooves()
        .iter()
        .enumerate()
        .map(|(i, g)| GrooveTruth {
            index: i,
            centre_y_mm: g.centre_mm,
            width_mm: g.wall_tops_mm[1] - g.wall_tops_mm[0],
            floor_width_mm: 2.0 * g.floor_half_mm,
            draft_deg: p.grooves.draft_deg,
            fillet_mm: p.grooves.fillet_mm,
            floor_radius_mm: g.floor_radius_mm,
            surface_radius_mm: geom.surface_radius(g.centre_mm),
            depth_mm: geom.groove_depth_mm(i),
            twis: geom
                .groove_twis(i)
                .map(|t| TwiTruth {
                    index: t.index,
                    angle_deg: t.angle_rad.to_degrees(),
                    length_mm: t.length_mm,
                    ramp_mm: t.ramp_mm,
                    height_mm: t.height_mm,
                })
                .collect(),
        })
        .collect();
    (tire, grooves)
}

/// World angles θ (degrees) of a groove's TWI centres at wheel angle α.
pub fn twi_world_deg(geom: &TireGeometry, groove: usize, wheel_angle: f64) -> Vec<f64> {
    geom.groove_twis(groove)
        .map(|t| wrap_angle(t.angle_rad - wheel_angle).to_degrees())
        .collect()
}
