//! Perspective-exact depth from three grazing rays (`method = "exact"`).
//!
//! In the wheel-well view the tread line, the groove-floor line and, in a
//! TWI frame, the TWI's top are the outlines of three coaxial circles
//! about the wheel axis — radii `R` (the tread surface at the groove),
//! `R − d` (the floor) and `R − d + h` (the TWI top, `h` = 1.6 mm) — seen
//! by one camera. Projected on the plane perpendicular to the axis, the
//! camera is a point at an unknown distance `C` from the axis, and the ray
//! grazing a circle of radius `ρ` leaves at `asin(ρ/C)` from the line to
//! the axis. The image row of each outline gives that ray's angle up to
//! one unknown offset (the camera's pitch and position, the same for all
//! three), so the measured angle differences are
//!
//! ```text
//! Δf = asin(R/C) − asin((R − d)/C)        tread → floor (adjacent frames)
//! Δw = asin(R/C) − asin((R − d + h)/C)    tread → TWI top (the TWI frame)
//! ```
//!
//! two equations in `C` and `d`. With `a = asin(R/C)`, the first gives
//! `d = R·(1 − sin(a − Δf)/sin a)` and the second becomes one equation in
//! `a`, solved here by a scan for its sign change and bisection. The
//! paper's Eq. (3), `d = h·dp/(dp − dp_min)`, is this solution's first
//! order: it treats the outline rows as proportional to the radii, which
//! over-reads by up to +0.5 mm for a 7 mm groove seen from 95 mm
//! (DESIGN.md, "Perspective"); the exact solution has no such bias.
//!
//! `R` comes from the tire's ISO size: the new tire's outer radius minus
//! the wear `NEW_TREAD_MM − d`, solved together with `d` by a fixed point
//! (the crown's drop at the groove, ≤ 1–2 mm, is not known and is left
//! out: a 3 mm error in `R` moves `d` by under 0.01 mm at 6 mm depth).
//! The angles come from the calibration's intrinsics with the distortion
//! removed ([`crate::calibration::Calibration::grazing_angle`]).

/// New passenger tread depth, mm (DESIGN.md): the worn tread surface lies
/// this minus the depth below the ISO outer radius.
pub const NEW_TREAD_MM: f64 = 8.0;

/// Grid of the scan for the equation's sign change in `a`.
const SCAN_STEPS: usize = 512;
/// Bisection steps after the scan (the bracket shrinks by 2⁻⁶⁰).
const BISECTION_STEPS: usize = 60;
/// Fixed-point passes of `R = outer − (NEW_TREAD_MM − d)`; `d` depends on
/// `R` by under 1 % of its change, so three passes converge far below 1e-6 mm.
const RADIUS_PASSES: usize = 4;

/// A solved pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactSolution {
    /// Groove depth, mm.
    pub depth_mm: f64,
    /// Distance of the camera from the wheel axis (in the plane
    /// perpendicular to it), mm.
    pub camera_distance_mm: f64,
    /// Tread-surface radius used, mm.
    pub radius_mm: f64,
}

/// Solves the two grazing-ray equations (module doc) for a tread surface
/// of radius `r_mm` and a TWI `twi_mm` high, given the angle differences
/// `floor_rad` (Δf, tread → floor) and `twi_rad` (Δw, tread → TWI top).
/// `None` when the angles fit no geometry (Δw ≥ Δf, non-positive or
/// non-finite inputs, no camera outside the tire that sees them).
pub fn solve(r_mm: f64, twi_mm: f64, floor_rad: f64, twi_rad: f64) -> Option<ExactSolution> {
    let finite_positive = |v: f64| v.is_finite() && v > 0.0;
    if !(finite_positive(r_mm)
        && finite_positive(twi_mm)
        && finite_positive(floor_rad)
        && twi_rad.is_finite()
        && twi_rad < floor_rad
        && floor_rad < std::f64::consts::FRAC_PI_2)
    {
        return None;
    }
    let (df, dw, h_r) = (floor_rad, twi_rad, twi_mm / r_mm);
    // g(a) = a − asin(sin(a − Δf) + (h/R)·sin a) − Δw, a = asin(R/C) in (Δf, π/2).
    let g = |a: f64| {
        let x = (a - df).sin() + h_r * a.sin();
        (x <= 1.0).then(|| a - x.asin() - dw)
    };
    let lo = df;
    let hi = std::f64::consts::FRAC_PI_2;
    let at = |k: usize| lo + (hi - lo) * k as f64 / SCAN_STEPS as f64;
    let mut prev: Option<(f64, f64)> = None;
    let mut bracket = None;
    for k in 1..SCAN_STEPS {
        let a = at(k);
        let Some(v) = g(a) else {
            break;
        };
        if v == 0.0 {
            bracket = Some((a, a));
            break;
        }
        if let Some((pa, pv)) = prev
            && (pv < 0.0) != (v < 0.0)
        {
            bracket = Some((pa, a));
            break;
        }
        prev = Some((a, v));
    }
    let (mut a0, mut a1) = bracket?;
    let sign0 = g(a0)? < 0.0;
    for _ in 0..BISECTION_STEPS {
        let m = 0.5 * (a0 + a1);
        match g(m) {
            Some(v) if (v < 0.0) == sign0 => a0 = m,
            Some(_) => a1 = m,
            None => return None,
        }
    }
    let a = 0.5 * (a0 + a1);
    let depth_mm = r_mm * (1.0 - (a - df).sin() / a.sin());
    let camera_distance_mm = r_mm / a.sin();
    (depth_mm.is_finite() && depth_mm > 0.0).then_some(ExactSolution {
        depth_mm,
        camera_distance_mm,
        radius_mm: r_mm,
    })
}

/// [`solve`] with the tread radius from the tire's ISO outer radius
/// `outer_radius_mm`: `R = outer − (NEW_TREAD_MM − d)`, iterated with `d`
/// (module doc).
pub fn solve_iso(
    outer_radius_mm: f64,
    twi_mm: f64,
    floor_rad: f64,
    twi_rad: f64,
) -> Option<ExactSolution> {
    let mut s = solve(outer_radius_mm - NEW_TREAD_MM, twi_mm, floor_rad, twi_rad)?;
    for _ in 0..RADIUS_PASSES {
        let r = outer_radius_mm - (NEW_TREAD_MM - s.depth_mm).max(0.0);
        s = solve(r, twi_mm, floor_rad, twi_rad)?;
    }
    Some(s)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Brute force: the grazing ray's angle from the downward vertical,
    /// found by marching rays from the camera `(x, z)` (relative to the
    /// axis) and bisecting between rays that pass the disc of radius `rho`
    /// and rays that enter it. A ray enters when a point along it, sampled
    /// every `step` mm, lies inside the disc — no tangent formula.
    fn marched_angle(x: f64, z: f64, rho: f64) -> f64 {
        let enters = |theta: f64| {
            // Direction: down, tipped towards the axis (−x) by theta.
            let (dx, dz) = (-theta.sin(), -theta.cos());
            let reach = 2.0 * x.hypot(z);
            // Coarse march, then a local refinement of the closest approach.
            let step = 0.05;
            let mut best = (f64::INFINITY, 0.0);
            let mut s = 0.0;
            while s < reach {
                let d = (x + s * dx).hypot(z + s * dz);
                if d < best.0 {
                    best = (d, s);
                }
                s += step;
            }
            let mut s = (best.1 - step).max(0.0);
            let end = best.1 + step;
            let fine = step / 2000.0;
            while s < end {
                if (x + s * dx).hypot(z + s * dz) < rho {
                    return true;
                }
                s += fine;
            }
            false
        };
        // theta = 0 passes the front (camera outside the disc, above its
        // front point); the direction to the axis enters.
        let (mut lo, mut hi) = (0.0_f64, x.atan2(z));
        for _ in 0..45 {
            let m = 0.5 * (lo + hi);
            if enters(m) { hi = m } else { lo = m }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn matches_a_brute_force_ray_march() {
        // Setup I's tire (worn surface 316 mm), cameras 95-300 mm above
        // the front point, a 6 mm groove and a 1.6 mm TWI.
        let (r, d, h) = (316.0_f64, 6.0, 1.6);
        for &z in &[95.0, 120.0, 200.0, 300.0] {
            let x = r + 2.0;
            let (t, f, w) = (
                marched_angle(x, z, r),
                marched_angle(x, z, r - d),
                marched_angle(x, z, r - d + h),
            );
            let s = solve(r, h, f - t, w - t).unwrap();
            // The march resolves angles to ~1e-8 rad: ~1e-4 mm of depth.
            assert!((s.depth_mm - d).abs() < 2e-3, "z {z}: {}", s.depth_mm);
            assert!((s.camera_distance_mm - x.hypot(z)).abs() < 0.5, "z {z}");
        }
    }

    /// The closed-form angles of the module doc.
    fn angles(r: f64, c: f64, d: f64, h: f64) -> (f64, f64) {
        let a = |rho: f64| (rho / c).asin();
        (a(r) - a(r - d), a(r) - a(r - d + h))
    }

    proptest! {
        #[test]
        fn recovers_depth_and_camera_distance(
            r in 250.0..400.0_f64,
            height in 60.0..400.0_f64,
            d in 1.7..10.0_f64,
            h in 1.0..2.2_f64,
        ) {
            let c = r.hypot(height);
            let (df, dw) = angles(r, c, d, h);
            let s = solve(r, h, df, dw).unwrap();
            prop_assert!((s.depth_mm - d).abs() < 1e-6, "{} vs {d}", s.depth_mm);
            prop_assert!((s.camera_distance_mm - c).abs() < 1e-3 * c);
        }

        #[test]
        fn iso_radius_converges_to_the_worn_surface(
            outer in 280.0..360.0_f64,
            height in 90.0..300.0_f64,
            d in 1.7..8.0_f64,
        ) {
            let r = outer - (NEW_TREAD_MM - d);
            let (df, dw) = angles(r, r.hypot(height), d, 1.6);
            let s = solve_iso(outer, 1.6, df, dw).unwrap();
            prop_assert!((s.depth_mm - d).abs() < 1e-6);
            prop_assert!((s.radius_mm - r).abs() < 1e-5);
        }

        #[test]
        fn never_panics(r in -10.0..500.0_f64, h in -1.0..3.0_f64, df in -1.0..2.0_f64, dw in -1.0..2.0_f64) {
            let _ = solve(r, h, df, dw);
            let _ = solve_iso(r, h, df, dw);
        }
    }

    #[test]
    fn a_wrong_radius_costs_little() {
        // DESIGN.md's worst case: 8 mm at 90 mm camera height; R off by 3 mm.
        let (r, d) = (316.0_f64, 8.0);
        let (df, dw) = angles(r, r.hypot(90.0), d, 1.6);
        let s = solve(r + 3.0, 1.6, df, dw).unwrap();
        assert!((s.depth_mm - d).abs() < 0.01, "{}", s.depth_mm);
    }

    #[test]
    fn refuses_angles_of_no_geometry() {
        assert!(solve(316.0, 1.6, 0.01, 0.02).is_none()); // TWI above the tread
        assert!(solve(316.0, 1.6, 0.0, 0.0).is_none());
        assert!(solve(316.0, 1.6, f64::NAN, 0.001).is_none());
        assert!(solve(0.0, 1.6, 0.02, 0.01).is_none());
    }

    #[test]
    fn the_paper_formula_is_the_first_order() {
        // Far camera: perspective vanishes, the exact depth and Eq. (3) on
        // tangent-plane rows (tan of the angles) agree.
        let (r, d, h) = (316.0_f64, 6.0, 1.6);
        let c = r.hypot(3000.0);
        let (df, dw) = angles(r, c, d, h);
        let base = (r / c).asin();
        let row = |rho: f64| (base - (rho / c).asin()).tan();
        let paper = h * (row(r - d) - row(r)) / (row(r - d) - row(r - d + h));
        let exact = solve(r, h, df, dw).unwrap().depth_mm;
        assert!((paper - exact).abs() < 0.01, "{paper} vs {exact}");
    }
}
