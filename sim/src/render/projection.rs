//! Camera and sun projection maths, on the CPU in `f64`.
//!
//! [`InternalLayout`] is the undistorted, supersampled, padded image the
//! main pass renders and its world → clip transform, built from the
//! camera's K, R, t (not from a GL-style perspective): OpenCV pixel centres
//! at integer coordinates map to framebuffer pixel centres (+0.5), y points
//! down, and depth is reversed and infinite (`z_ndc = near / z_cam`, cleared
//! to 0, compare greater) for uniform precision from [`NEAR_MM`] outwards.
//! [`light_view_proj`] fits the sun's orthographic shadow transform to what
//! the camera sees and to every shadow caster's bounds.

use glam::{DMat3, DMat4, DVec2, DVec3};

use super::types::{NEAR_MM, RenderError};
use crate::camera::{Camera, Intrinsics};

/// Largest internal margin, as a fraction of the internal size, that a
/// strong barrel lens may demand before the distortion is refused.
const MAX_MARGIN_FRACTION: f64 = 0.5;
/// Distance along rays that miss the road, mm, when fitting the shadow map.
const SHADOW_FIT_MAX_RAY_MM: f64 = 3_000.0;
/// Margin around the shadow map's fitted extent (fraction of the extent).
const SHADOW_FIT_MARGIN: f64 = 0.02;
/// Margin of the shadow map's depth range, mm.
const SHADOW_DEPTH_MARGIN_MM: f64 = 10.0;

/// The undistorted, supersampled, padded image the main pass renders: its
/// pinhole intrinsics in OpenCV pixel units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalLayout {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Focal lengths and principal point.
    pub fx: f64,
    /// See `fx`.
    pub fy: f64,
    /// See `fx`.
    pub cx: f64,
    /// See `fx`.
    pub cy: f64,
}

impl InternalLayout {
    /// The layout for an output camera: focal length times `s`, principal
    /// point chosen so that, without distortion, the `s × s` sub-pixel
    /// centres of an output pixel fall on internal texel centres, plus
    /// integer margins covering the undistorted output border (and the
    /// sub-pixel and bilinear reach).
    pub fn for_camera(k: &Intrinsics, s: u32) -> Result<Self, RenderError> {
        let sf = f64::from(s);
        let (w, h) = (f64::from(k.width), f64::from(k.height));
        // Internal pixel coordinate of an output pixel without margins.
        let to_internal = |px: DVec2| {
            let n = k.undistort(k.from_pixel(px));
            DVec2::new(
                sf * k.fx * n.x + sf * k.cx + 0.5 * (sf - 1.0),
                sf * k.fy * n.y + sf * k.cy + 0.5 * (sf - 1.0),
            )
        };
        let (mut lo, mut hi) = (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN));
        let mut visit = |px: DVec2| {
            let q = to_internal(px);
            lo = lo.min(q);
            hi = hi.max(q);
        };
        for x in 0..k.width {
            visit(DVec2::new(f64::from(x), 0.0));
            visit(DVec2::new(f64::from(x), h - 1.0));
        }
        for y in 0..k.height {
            visit(DVec2::new(0.0, f64::from(y)));
            visit(DVec2::new(w - 1.0, f64::from(y)));
        }
        // Sub-pixel grid reach (s/2) plus one texel for the bilinear footprint.
        let reach = 0.5 * sf + 1.0;
        let (iw, ih) = (sf * w, sf * h);
        let margin = |v: f64| -> f64 {
            if v.is_finite() {
                v.max(0.0).ceil()
            } else {
                f64::INFINITY
            }
        };
        let left = margin(reach - lo.x);
        let right = margin(hi.x + reach - (iw - 1.0));
        let top = margin(reach - lo.y);
        let bottom = margin(hi.y + reach - (ih - 1.0));
        let max_margin = MAX_MARGIN_FRACTION * iw.max(ih);
        let worst = left.max(right).max(top).max(bottom);
        if worst > max_margin {
            return Err(RenderError::DistortionTooStrong(if worst.is_finite() {
                worst as u32
            } else {
                u32::MAX
            }));
        }
        Ok(Self {
            width: (iw + left + right) as u32,
            height: (ih + top + bottom) as u32,
            fx: sf * k.fx,
            fy: sf * k.fy,
            cx: sf * k.cx + 0.5 * (sf - 1.0) + left,
            cy: sf * k.cy + 0.5 * (sf - 1.0) + top,
        })
    }

    /// The output camera's own pinhole layout (no margins, no
    /// supersampling), for frames that skip the post pass.
    pub(super) fn output_sized(k: &Intrinsics) -> Self {
        Self {
            width: k.width,
            height: k.height,
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
        }
    }

    /// World → clip transform for a world-to-camera pose (r, t): OpenCV
    /// pixel u maps to framebuffer x = u + 0.5, y down; reversed infinite depth.
    pub fn clip_from_world(&self, camera: &Camera) -> DMat4 {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let proj = DMat4::from_cols_array_2d(&[
            [2.0 * self.fx / w, 0.0, 2.0 * (self.cx + 0.5) / w - 1.0, 0.0],
            [
                0.0,
                -2.0 * self.fy / h,
                1.0 - 2.0 * (self.cy + 0.5) / h,
                0.0,
            ],
            [0.0, 0.0, 0.0, NEAR_MM],
            [0.0, 0.0, 1.0, 0.0],
        ])
        .transpose();
        let r = camera.r;
        let view = DMat4::from_cols(
            r.x_axis.extend(0.0),
            r.y_axis.extend(0.0),
            r.z_axis.extend(0.0),
            camera.t.extend(1.0),
        );
        proj * view
    }
}

/// Orthographic sun transform fitted to what the camera can see (the
/// frustum pyramid from the camera centre to the road) and, in depth, to
/// every caster's bounds.
pub(super) fn light_view_proj(
    sun_dir: DVec3,
    camera: &Camera,
    layout: &InternalLayout,
    caster_bounds: &[(DVec3, DVec3)],
) -> (DMat4, f64) {
    let l = sun_dir.normalize_or_zero();
    let up = if l.z.abs() < 0.99 { DVec3::Z } else { DVec3::X };
    let e1 = up.cross(l).normalize_or_zero();
    let e2 = l.cross(e1);
    let centre = camera.centre_world();
    let mut receivers = vec![centre];
    let (w, h) = (f64::from(layout.width), f64::from(layout.height));
    for (px, py) in [
        (-0.5, -0.5),
        (w - 0.5, -0.5),
        (-0.5, h - 0.5),
        (w - 0.5, h - 0.5),
    ] {
        let n = DVec2::new((px - layout.cx) / layout.fx, (py - layout.cy) / layout.fy);
        let d = camera.ray_world_normalised(n);
        let t = if d.z < 0.0 {
            (-centre.z / d.z).min(SHADOW_FIT_MAX_RAY_MM)
        } else {
            SHADOW_FIT_MAX_RAY_MM
        };
        receivers.push(centre + d * t.max(0.0));
    }
    let (mut a0, mut a1, mut b0, mut b1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let (mut c0, mut c1) = (f64::MAX, f64::MIN);
    for p in &receivers {
        let (a, b, c) = (e1.dot(*p), e2.dot(*p), l.dot(*p));
        a0 = a0.min(a);
        a1 = a1.max(a);
        b0 = b0.min(b);
        b1 = b1.max(b);
        c0 = c0.min(c);
        c1 = c1.max(c);
    }
    for (lo, hi) in caster_bounds {
        for i in 0..8 {
            let p = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let c = l.dot(p);
            c0 = c0.min(c);
            c1 = c1.max(c);
        }
    }
    // Square texels: one extent for both axes.
    let half = 0.5 * (a1 - a0).max(b1 - b0) * (1.0 + SHADOW_FIT_MARGIN) + 1.0;
    let (am, bm) = (0.5 * (a0 + a1), 0.5 * (b0 + b1));
    c0 -= SHADOW_DEPTH_MARGIN_MM;
    c1 += SHADOW_DEPTH_MARGIN_MM;
    let dc = c1 - c0;
    let m = DMat4::from_cols_array_2d(&[
        [e1.x / half, e1.y / half, e1.z / half, -am / half],
        [e2.x / half, e2.y / half, e2.z / half, -bm / half],
        [-l.x / dc, -l.y / dc, -l.z / dc, c1 / dc],
        [0.0, 0.0, 0.0, 1.0],
    ])
    .transpose();
    (m, 2.0 * half)
}

/// The world bounds of the tire, whose tire-frame extent is `r_xz` about
/// the y axis and `y0..y1` along it (a body of revolution: the bounds do
/// not depend on the wheel angle), centred at `centre` and steered by
/// `steer_rad` about world z.
pub(super) fn tire_bounds(
    centre: DVec3,
    steer_rad: f64,
    (r_xz, y0, y1): (f64, f64, f64),
) -> (DVec3, DVec3) {
    let c = centre;
    if steer_rad == 0.0 {
        (
            c + DVec3::new(-r_xz, y0, -r_xz),
            c + DVec3::new(r_xz, y1, r_xz),
        )
    } else {
        // The steered tire's box: the axis-aligned bounds of the
        // tire-frame box's corners turned about z.
        let turn = DMat3::from_rotation_z(steer_rad);
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for &x in &[-r_xz, r_xz] {
            for &y in &[y0, y1] {
                for &z in &[-r_xz, r_xz] {
                    let q = c + turn * DVec3::new(x, y, z);
                    lo = lo.min(q);
                    hi = hi.max(q);
                }
            }
        }
        (lo, hi)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // reason: tests
pub(super) mod tests {
    use super::*;
    use crate::camera::Tilt;
    use glam::DVec4;

    /// A 320×180 wheel-well camera 450 mm above the road and its layout.
    pub(in crate::render) fn cam(dist: [f64; 5], s: u32) -> (Camera, InternalLayout) {
        let k = Intrinsics::from_hfov(320, 180, 65.0, dist).unwrap();
        let c = Camera::look_down(
            k,
            DVec3::new(316.0, 0.0, 450.0),
            Tilt {
                pitch: 0.02,
                yaw: -0.01,
                roll: 0.03,
            },
        );
        (c, InternalLayout::for_camera(&k, s).unwrap())
    }

    /// The clip transform reproduces `Camera::project` (undistorted) in the
    /// internal image, with OpenCV pixel centres at framebuffer centres.
    #[test]
    fn clip_transform_matches_the_pinhole_projection() {
        for s in [1, 3] {
            let (c, l) = cam([0.0; 5], s);
            let m = l.clip_from_world(&c);
            for p in [
                DVec3::new(300.0, 20.0, 0.0),
                DVec3::new(250.0, -90.0, 150.0),
                DVec3::new(400.0, 60.0, 30.0),
            ] {
                let clip = m * p.extend(1.0);
                let ndc = clip.truncate() / clip.w;
                let fb = DVec2::new(
                    (ndc.x + 1.0) * 0.5 * f64::from(l.width),
                    (1.0 - ndc.y) * 0.5 * f64::from(l.height),
                );
                let px = c.project(p).unwrap();
                // Output pixel px ↔ internal s·(px − c) + c' (undistorted).
                let k = c.intrinsics;
                let expect = DVec2::new(
                    f64::from(s) * (px.x - k.cx) + l.cx + 0.5,
                    f64::from(s) * (px.y - k.cy) + l.cy + 0.5,
                );
                assert!((fb - expect).length() < 1e-9, "s={s} {p}: {fb} vs {expect}");
                let z = c.to_camera(p).z;
                assert!((ndc.z - NEAR_MM / z).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn internal_layout_covers_the_undistorted_border() {
        let (c, l) = cam([-0.12, 0.03, 0.0, 0.0, 0.0], 2);
        let k = c.intrinsics;
        for px in [
            DVec2::new(0.0, 0.0),
            DVec2::new(319.0, 179.0),
            DVec2::new(0.0, 90.0),
        ] {
            let n = k.undistort(k.from_pixel(px));
            let q = DVec2::new(l.fx * n.x + l.cx, l.fy * n.y + l.cy);
            assert!(q.x >= 1.0 && q.y >= 1.0, "{q}");
            assert!(
                q.x <= f64::from(l.width) - 2.0 && q.y <= f64::from(l.height) - 2.0,
                "{q}"
            );
        }
        // Barrel distortion needs margins; none gives exactly s·size + reach.
        assert!(l.width > 640);
        let (_, plain) = cam([0.0; 5], 1);
        assert_eq!((plain.width, plain.height), (320 + 4, 180 + 4));
    }

    #[test]
    fn light_transform_keeps_the_view_inside_the_map() {
        let (c, l) = cam([0.0; 5], 1);
        let sun = DVec3::new(0.3, -0.5, 0.6).normalize();
        let casters = [(
            DVec3::new(-316.0, -100.0, 0.0),
            DVec3::new(316.0, 100.0, 632.0),
        )];
        let (m, extent) = light_view_proj(sun, &c, &l, &casters);
        assert!(extent > 100.0);
        // The road and points below the camera land inside [-1, 1]² × [0, 1].
        for p in [
            DVec3::new(316.0, 0.0, 0.0),
            DVec3::new(330.0, 40.0, 200.0),
            DVec3::new(400.0, -100.0, 0.0),
            c.centre_world(),
        ] {
            let q = m * DVec4::from((p, 1.0));
            assert!(
                q.x.abs() <= 1.0 && q.y.abs() <= 1.0 && (0.0..=1.0).contains(&q.z),
                "{p} -> {q}"
            );
        }
        // Nearer the sun → smaller depth.
        let a = m * DVec4::from((DVec3::ZERO, 1.0));
        let b = m * DVec4::from((sun * 100.0, 1.0));
        assert!(b.z < a.z);
    }

    #[test]
    fn steered_tire_bounds_contain_the_turned_box() {
        let extent = (300.0, -100.0, 100.0);
        let c = DVec3::new(0.0, 0.0, 316.0);
        let (lo, hi) = tire_bounds(c, 0.0, extent);
        assert_eq!(lo, DVec3::new(-300.0, -100.0, 16.0));
        assert_eq!(hi, DVec3::new(300.0, 100.0, 616.0));
        let steer = 0.3f64;
        let (lo, hi) = tire_bounds(c, steer, extent);
        // The corner (300, 100) turned by 0.3 rad reaches furthest in x.
        let x = 300.0 * steer.cos() + 100.0 * steer.sin();
        assert!(
            (hi.x - x).abs() < 1e-9 && (lo.x + x).abs() < 1e-9,
            "{lo} {hi}"
        );
        assert_eq!((lo.z, hi.z), (16.0, 616.0));
    }
}
