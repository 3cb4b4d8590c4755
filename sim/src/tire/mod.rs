//! Parametric tire: ISO size, tread profile as an exact radius function, and
//! its triangle mesh.
//!
//! # Size
//! An ISO metric size `W/A R D` ("205/50 R17") gives the section width `W`
//! (mm), the aspect ratio `A` (sidewall height in % of `W`) and the rim
//! diameter `D` (inches): sidewall = `W·A/100`, outer diameter =
//! `2·sidewall + 25.4·D`. The ISO outer diameter is taken as the new tire's
//! (tread depth [`NEW_TREAD_DEPTH_MM`] by default).
//!
//! # Tire frame and the radius function
//! Origin at the wheel centre, wheel axis +y; `ψ` is the angle around the
//! axis in the x–z plane from +x towards +z, so a point is
//! `(r cos ψ, y, r sin ψ)`. The world sees the tire frame rotated about +y by
//! the wheel angle `α` (`DMat3::from_rotation_y(α)`): a tire-frame point at
//! `ψ` appears at world angle `θ = ψ − α`, and rolling forward increases `α`.
//!
//! Across the tread (`|y| ≤ tread_width/2`) the surface is the radius
//! function `r(ψ, y)` ([`TireGeometry::tread_radius`]):
//! - crown: the new surface `R_iso − crown_drop·(2y/W)²` (a slight crown
//!   curvature), lowered uniformly by the wear `new_depth − depth`;
//! - main longitudinal grooves: a flat floor at the fixed radius
//!   `R_new(y_c) − new_depth` (wear removes rubber from the top only), a
//!   circular floor fillet, walls inclined by the draft angle, up to the worn
//!   surface; the groove depth is `depth_mm` at every groove centre;
//! - TWIs: bars across the floor of every main groove, `count` of them equally
//!   spaced, `length_mm` long at the floor with linear ramps of `ramp_mm`,
//!   height above the floor per TWI (nominal 1.6 mm plus the drawn production
//!   deviation); clipped to the surface, so they are flush at 1.6 mm depth;
//! - lateral grooves (in the shoulder ribs or all ribs) and sipes (all ribs),
//!   straight across the rib, repeating at the pitch around the
//!   circumference; their floors are fixed below the new surface, so they wear
//!   out when the wear passes their depth.
//!
//! Shoulders (a circular arc) and sidewalls (down to the rim) are a fixed
//! profile independent of `ψ`.
//!
//! Snow or mud in a groove ([`GrooveFill`]) is not rubber: the
//! radius function [`TireGeometry::tread_radius`] (and so the groove depth
//! and the true outlines) ignores it, while
//! [`TireGeometry::visible_radius`] — what the mesh and a perfect edge
//! detector see — raises the groove's cross-section to the fill's top over
//! its stretch, with linear ramps at both ends like a TWI's.
//!
//! # Mesh
//! The mesh is the radius function on a tensor grid of angular columns ×
//! profile rows. Both sample lists contain every feature edge (groove wall
//! tops, fillet ends, TWI ramp ends, lateral groove and sipe edges): a kink
//! gets two coincident samples evaluated on either side, a step gets four
//! (so the wall has its own vertices and normals), so the mesh is exact at the
//! features. Between features, columns are at most `Δψ` apart with
//! `R_max·(1 − cos(Δψ/2)) ≤ 0.004 mm` — the sagitta, i.e. the largest
//! distance between the polygonal silhouette and the true circle — below the
//! required 0.005 mm silhouette error (for 205/50 R17: `Δψ ≈ 0.574°`, 627
//! base columns). [`TireGeometry::max_silhouette_error_mm`] reports the
//! figure for a built grid and a test checks it.

/// Tread depth of a new passenger tire, mm (DESIGN.md).
pub const NEW_TREAD_DEPTH_MM: f64 = 8.0;
/// Legal minimum depth and nominal TWI height, mm (UNECE R30).
pub const TWI_HEIGHT_MM: f64 = 1.6;
/// Required bound on the mesh silhouette error, mm.
pub const SILHOUETTE_TOLERANCE_MM: f64 = 0.005;
/// Sagitta the column spacing is chosen for: below the tolerance with room
/// for f32 rounding of the vertex positions (≈ 3e-5 mm at 320 mm).
const SAGITTA_TARGET_MM: f64 = 0.004;
/// Largest spacing of profile rows across a rib, mm: the crown's sagitta
/// over 4 mm is below 0.002 mm for any plausible crown drop.
const RIB_ROW_SPACING_MM: f64 = 4.0;
/// Segments of each groove floor fillet (chord sagitta `ρ(1−cos(Δ/2))`
/// ≈ 0.02 mm for a 1.2 mm fillet: shading only, not on the outline).
const FILLET_SEGMENTS: usize = 4;
/// Rows of each shoulder arc.
const SHOULDER_SEGMENTS: usize = 6;
/// Rows of each sidewall (out of the camera's view: coarse).
const SIDEWALL_SEGMENTS: usize = 10;
/// One-sided evaluation offset at a feature edge, in mm across the width.
const EDGE_EPS_MM: f64 = 1e-9;
/// One-sided evaluation offset at a feature edge, in radians around the axis.
const EDGE_EPS_RAD: f64 = 1e-12;
/// Radius of the rim flange above the bead seat, mm (where the sidewall mesh
/// stops).
const RIM_FLANGE_MM: f64 = 15.0;
/// Triangles with twice their area below this (mm²) are dropped: they join
/// coincident edge samples.
const DEGENERATE_AREA2_MM2: f64 = 1e-12;

mod geometry;
mod mesh;
mod spec;
#[cfg(test)]
mod tests;

pub use geometry::*;
pub use spec::*;
