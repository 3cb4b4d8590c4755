//! Pinhole camera with Brown–Conrady distortion, stored the OpenCV way.
//!
//! Conventions (DESIGN.md, "Units and frames"): camera axes x right, y down,
//! z forward; `r`, `t` map world (vehicle frame, mm) to camera coordinates,
//! `p_cam = r · p_world + t`; `K = [fx 0 cx; 0 fy cy; 0 0 1]`; distortion
//! `dist = [k1, k2, p1, p2, k3]` acts on normalised coordinates; pixel
//! centres lie at integer coordinates.
//!
//! The wheel-well pose looks straight down at the road: the image's
//! horizontal axis runs across the tire width (camera x = world −y) and its
//! vertical axis along the driving direction (camera y = world −x, so the
//! road ahead is at the top of the image and the tire below).

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// Newton iterations used to invert the distortion; the model is close to
/// identity for the phone-class lenses simulated here, so a handful suffice
/// for errors far below 1e-9 in normalised units.
const UNDISTORT_ITERATIONS: usize = 20;

/// Intrinsic parameters: resolution, focal lengths and principal point in
/// pixels, Brown–Conrady coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x in pixels.
    pub fx: f64,
    /// Focal length along y in pixels.
    pub fy: f64,
    /// Principal point x in pixels.
    pub cx: f64,
    /// Principal point y in pixels.
    pub cy: f64,
    /// `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
}

impl Intrinsics {
    /// Square pixels, principal point at the image centre, focal length from
    /// the horizontal field of view. `None` when the FOV is outside (0, 180)
    /// degrees or the resolution is zero.
    pub fn from_hfov(width: u32, height: u32, hfov_deg: f64, dist: [f64; 5]) -> Option<Self> {
        if !(hfov_deg > 0.0 && hfov_deg < 180.0) || width == 0 || height == 0 {
            return None;
        }
        let f = 0.5 * f64::from(width) / (0.5 * hfov_deg.to_radians()).tan();
        Some(Self {
            width,
            height,
            fx: f,
            fy: f,
            cx: 0.5 * (f64::from(width) - 1.0),
            cy: 0.5 * (f64::from(height) - 1.0),
            dist,
        })
    }

    /// The 3×3 camera matrix, row-major, as OpenCV writes it.
    pub fn k_matrix(&self) -> [[f64; 3]; 3] {
        [
            [self.fx, 0.0, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ]
    }

    /// Applies the Brown–Conrady model to undistorted normalised coordinates.
    pub fn distort(&self, n: DVec2) -> DVec2 {
        let [k1, k2, p1, p2, k3] = self.dist;
        let (x, y) = (n.x, n.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        DVec2::new(
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    /// Inverts [`Intrinsics::distort`] by fixed-point iteration (OpenCV's
    /// `undistortPoints` scheme).
    pub fn undistort(&self, d: DVec2) -> DVec2 {
        let [k1, k2, p1, p2, k3] = self.dist;
        let mut n = d;
        for _ in 0..UNDISTORT_ITERATIONS {
            let (x, y) = (n.x, n.y);
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
            let dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
            let dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
            n = DVec2::new((d.x - dx) / radial, (d.y - dy) / radial);
        }
        n
    }

    /// Distorted normalised coordinates → pixel.
    pub fn to_pixel(&self, d: DVec2) -> DVec2 {
        DVec2::new(self.fx * d.x + self.cx, self.fy * d.y + self.cy)
    }

    /// Pixel → distorted normalised coordinates.
    pub fn from_pixel(&self, px: DVec2) -> DVec2 {
        DVec2::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy)
    }
}

/// Camera pose and intrinsics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Intrinsic parameters.
    pub intrinsics: Intrinsics,
    /// World-to-camera rotation.
    pub r: DMat3,
    /// World-to-camera translation in mm.
    pub t: DVec3,
}

/// Small mounting tilts of the camera about its own axes, in radians.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Tilt {
    /// About the camera x axis (tips the view along the driving direction).
    pub pitch: f64,
    /// About the camera y axis (tips the view across the tire width).
    pub yaw: f64,
    /// About the optical axis (rotates the image).
    pub roll: f64,
}

impl Camera {
    /// World-to-camera rotation of the untilted wheel-well pose: optical axis
    /// straight down, image x = world −y, image y = world −x.
    pub fn look_down_rotation() -> DMat3 {
        // Rows are the camera axes expressed in world coordinates.
        DMat3::from_cols(
            DVec3::new(0.0, -1.0, 0.0),
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, -1.0),
        )
        .transpose()
    }

    /// A camera at `centre_world` (mm) in the look-down pose, tilted by `tilt`
    /// about its own axes.
    pub fn look_down(intrinsics: Intrinsics, centre_world: DVec3, tilt: Tilt) -> Self {
        let tilt_rot = DMat3::from_rotation_z(tilt.roll)
            * DMat3::from_rotation_y(tilt.yaw)
            * DMat3::from_rotation_x(tilt.pitch);
        let r = tilt_rot * Self::look_down_rotation();
        Self {
            intrinsics,
            r,
            t: -(r * centre_world),
        }
    }

    /// Camera centre in world coordinates.
    pub fn centre_world(&self) -> DVec3 {
        -(self.r.transpose() * self.t)
    }

    /// World point → camera coordinates.
    pub fn to_camera(&self, p_world: DVec3) -> DVec3 {
        self.r * p_world + self.t
    }

    /// World point → pixel (with distortion); `None` behind the camera.
    pub fn project(&self, p_world: DVec3) -> Option<DVec2> {
        let c = self.to_camera(p_world);
        if c.z <= 0.0 {
            return None;
        }
        let n = DVec2::new(c.x / c.z, c.y / c.z);
        Some(self.intrinsics.to_pixel(self.intrinsics.distort(n)))
    }

    /// Unit world-space direction of the ray through a pixel (distortion
    /// removed).
    pub fn ray_world(&self, px: DVec2) -> DVec3 {
        let n = self.intrinsics.undistort(self.intrinsics.from_pixel(px));
        (self.r.transpose() * DVec3::new(n.x, n.y, 1.0)).normalize_or_zero()
    }

    /// Unit world-space direction of the ray with undistorted normalised
    /// coordinates `n`.
    pub fn ray_world_normalised(&self, n: DVec2) -> DVec3 {
        (self.r.transpose() * DVec3::new(n.x, n.y, 1.0)).normalize_or_zero()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn intr() -> Intrinsics {
        Intrinsics::from_hfov(1920, 1080, 65.0, [-0.05, 0.01, 0.001, -0.0005, 0.0])
            .unwrap_or_else(|| panic!("valid fov"))
    }

    #[test]
    fn fov_outside_open_interval_is_rejected() {
        assert!(Intrinsics::from_hfov(640, 480, 0.0, [0.0; 5]).is_none());
        assert!(Intrinsics::from_hfov(640, 480, 180.0, [0.0; 5]).is_none());
        assert!(Intrinsics::from_hfov(640, 480, 65.0, [0.0; 5]).is_some());
    }

    #[test]
    fn undistort_inverts_distort() {
        let k = intr();
        for &(x, y) in &[(0.0, 0.0), (0.3, -0.2), (-0.6, 0.33), (0.1, 0.5)] {
            let n = DVec2::new(x, y);
            let back = k.undistort(k.distort(n));
            assert!((back - n).length() < 1e-10, "{n} -> {back}");
        }
    }

    #[test]
    fn look_down_axes_follow_the_convention() {
        let cam = Camera::look_down(intr(), DVec3::new(300.0, 0.0, 450.0), Tilt::default());
        assert!((cam.centre_world() - DVec3::new(300.0, 0.0, 450.0)).length() < 1e-9);
        // A point straight below projects to the principal point.
        let below = cam
            .project(DVec3::new(300.0, 0.0, 0.0))
            .unwrap_or_else(|| panic!("in front"));
        assert!((below - DVec2::new(cam.intrinsics.cx, cam.intrinsics.cy)).length() < 1e-9);
        // Forward (+x) is up in the image; left (+y) is to the left.
        let fwd = cam
            .project(DVec3::new(310.0, 0.0, 0.0))
            .unwrap_or_else(|| panic!("in front"));
        assert!(fwd.y < below.y);
        let left = cam
            .project(DVec3::new(300.0, 10.0, 0.0))
            .unwrap_or_else(|| panic!("in front"));
        assert!(left.x < below.x);
    }

    #[test]
    fn ray_through_projected_pixel_hits_the_point() {
        let tilt = Tilt {
            pitch: 0.01,
            yaw: -0.02,
            roll: 0.03,
        };
        let cam = Camera::look_down(intr(), DVec3::new(320.0, 5.0, 440.0), tilt);
        let p = DVec3::new(350.0, -40.0, 10.0);
        let px = cam.project(p).unwrap_or_else(|| panic!("in front"));
        let dir = cam.ray_world(px);
        let to_p = (p - cam.centre_world()).normalize();
        assert!(dir.dot(to_p) > 1.0 - 1e-12);
    }
}
