//! Analytic ground truth: the tire's outline in the image, solved from the
//! geometry and the camera, never from images and never through the paper's
//! linear formula.
//!
//! # Outlines
//! For a frame (camera with tilts and distortion, wheel centre, wheel angle,
//! steer) the truth column is the image column `u` of the centred groove's
//! grazing point (world point at the groove centre's y, tread-surface radius
//! ahead of the wheel centre, at its height; turned about the vertical
//! through the wheel centre by the steer). The solver works in the tire
//! frame (world → tire `(R_z(δ)·R_y(α))ᵀ`), so a steered wheel's outlines are
//! as exact as a straight one's. Along that pixel column (in distorted
//! pixel space, so distortion is exact) every pixel `v` has a ray; the
//! outline of a surface is the `v` where the ray family turns from missing
//! the surface to hitting it: the ray that grazes it.
//!
//! A ray misses when its clearance `g = min_s (ρ(s) − r(ψ(s), y(s)))` is
//! positive, with `ρ` the distance from the wheel axis and `r` the surface's
//! radius function in the tire frame. The inner minimum samples the ray
//! every [`RAY_STEP_MM`] where it passes within the tire's largest radius,
//! then refines the best sample by golden-section search (the TWI ramps make
//! `g` non-convex along the ray, so a pure local search is not enough). The
//! outer solve brackets the sign change and bisects on `v` to
//! [`V_TOLERANCE_PX`].
//!
//! - **tread line**: outline of the crown surface `r = surface(y)` continued
//!   across the groove (the tread bar's line in the paper's Figure 2);
//! - **floor line**: outline of the full tread radius function with TWIs
//!   (what the image shows at that column: the groove floor, a TWI, or a wall
//!   where tilts carry the column there); scanned from the tread line in
//!   [`SCAN_STEP_PX`] steps because a TWI can make the hit set non-monotone;
//! - `dp_px` = floor line − tread line (v, pixels, positive);
//! - `twi_raise_px` = floor line without TWIs − floor line with them.
//!
//! # Perceived outlines (snow, mud, debris)
//! What a perfect edge detector sees where something that is not rubber
//! occludes the outline, beside the true (rubber) values above, from the
//! same solver:
//! - **perceived floor line** ([`perceived_floor_v`]): outline of the
//!   visible surface ([`TireGeometry::visible_radius`]: the rubber with the
//!   groove's snow or mud on top) at the truth column, scanned like the
//!   floor line; `perceived_dp_px` = perceived floor − tread line,
//!   `fill_raise_px` = floor line − perceived floor line (0 where no fill
//!   reaches the rays);
//! - **tread-bar bumps** ([`blob_bump`]): a blob (sphere) stuck on a rib
//!   near the grazing line raises the tread bar's outline at its own column
//!   (the column of its centre's projection): the outline of the union of
//!   crown and sphere is the first hit from the road side, i.e.
//!   `min(v_crown, v_sphere)`, and the bump is `v_crown − v_sphere` when
//!   positive. The sphere's first hit is bisected on the exact ray–sphere
//!   distance. Blobs lie wholly on the ribs, so they never reach the truth
//!   column (the groove centre) and leave the tread and floor lines there
//!   unchanged.
//!
//! # Perspective
//! The paper's estimate from perfect pixels `d̂ = 1.6·dp/(dp − dp_TWI)`
//! over-reads because the grazing ray to the floor touches it lower down
//! than the ray to the tread. [`perspective`] computes it from this solver
//! (`dp_TWI` from the floor raised by the nominal TWI height, i.e. a TWI
//! plateau at the grazing point) and [`tangent_estimate_2d`] in closed form
//! for a cylinder; DESIGN.md's figures are reproduced by a test.

mod labels;
mod outlines;
mod solver;
#[cfg(test)]
mod tests;

pub use labels::*;
pub use outlines::*;
pub use solver::*;
