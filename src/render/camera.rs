//! The camera of `powder render`: a perspective camera on a sphere around the scene, or
//! (the default for a 2-D run) an orthographic side view of the x-y plane.
//!
//! Directions: y is up (gravity is -y in the bundled scenes). The azimuth turns about +y,
//! measured from +z towards +x; the elevation is the angle above the x-z plane. So azimuth 0,
//! elevation 0 (the `side` view) sees the x-y plane with x to the right and y up; elevation 90
//! (`top`) looks down on the x-z plane with x to the right and -z up.

use glam::{Mat4, Vec3};

/// Vertical field of view.
pub const FOV_Y_DEG: f32 = 30.0;
/// Space left around the fitted scene, as a fraction of the distance.
const MARGIN: f32 = 1.08;

/// A named view: (azimuth, elevation) in degrees.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Along -z onto the x-y plane (x right, y up).
    Side,
    /// Straight down onto the x-z plane.
    Top,
    /// From the front right and above (azimuth 30, elevation 25).
    Oblique,
}

impl View {
    pub fn angles(self) -> (f32, f32) {
        match self {
            View::Side => (0.0, 0.0),
            View::Top => (0.0, 90.0),
            View::Oblique => (30.0, 25.0),
        }
    }
}

/// An axis-aligned box [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub fn empty() -> Bounds {
        Bounds { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) }
    }

    pub fn add(&mut self, p: [f32; 3]) {
        let p = Vec3::from(p);
        if p.is_finite() {
            self.min = self.min.min(p);
            self.max = self.max.max(p);
        }
    }

    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    /// The box grown by `r` on every side.
    pub fn grown(&self, r: f32) -> Bounds {
        Bounds { min: self.min - Vec3::splat(r), max: self.max + Vec3::splat(r) }
    }

    fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        std::array::from_fn(|k| {
            Vec3::new(
                if k & 1 == 0 { a.x } else { b.x },
                if k & 2 == 0 { a.y } else { b.y },
                if k & 4 == 0 { a.z } else { b.z },
            )
        })
    }
}

/// A perspective camera looking at `target` from `distance` along the direction given by
/// azimuth and elevation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub target: Vec3,
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
    pub distance: f32,
    /// Width over height of the image the camera renders.
    pub aspect: f32,
    /// Radius of a sphere around `target` holding the whole scene (for the depth range).
    pub scene_radius: f32,
    /// Orthographic projection with this half height of the view [m] (the half width is
    /// `aspect` times it); `None`: perspective with [`FOV_Y_DEG`].
    pub ortho_half_height: Option<f32>,
}

impl Camera {
    /// Unit vectors (right, up, back) of the camera frame; `back` points from the target to
    /// the eye.
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let (az, el) = (self.azimuth_deg.to_radians(), self.elevation_deg.to_radians());
        let back = Vec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos());
        // Horizontal right vector from the azimuth alone, so straight up and down are fine.
        let right = Vec3::new(az.cos(), 0.0, -az.sin());
        let up = back.cross(right).normalize();
        (right, up, back)
    }

    pub fn eye(&self) -> Vec3 {
        self.target + self.basis().2 * self.distance
    }

    /// A camera for `bounds` that shows the whole box from the given angles, as large as
    /// fits an image of the given aspect ratio.
    pub fn fit(bounds: &Bounds, azimuth_deg: f32, elevation_deg: f32, aspect: f32) -> Camera {
        let target = (bounds.min + bounds.max) * 0.5;
        let mut cam = Camera {
            target,
            azimuth_deg,
            elevation_deg,
            distance: 1.0,
            aspect,
            scene_radius: ((bounds.max - bounds.min) * 0.5).length().max(1e-6),
            ortho_half_height: None,
        };
        let (right, up, back) = cam.basis();
        let ty = (FOV_Y_DEG.to_radians() * 0.5).tan();
        let tx = ty * aspect;
        // A corner at offset p from the target is in view when |p.right| <= (d - p.back) tx
        // and |p.up| <= (d - p.back) ty.
        let mut d: f32 = 0.0;
        for c in bounds.corners() {
            let p = c - target;
            let need = p.dot(back) + (p.dot(right).abs() / tx).max(p.dot(up).abs() / ty);
            d = d.max(need);
        }
        cam.distance = (d * MARGIN).max(cam.scene_radius * 1e-3);
        cam
    }

    /// An orthographic camera looking down -z at the x-y plane (x right, y up, the `side`
    /// view's directions) that shows the x-y extent of `bounds` as large as fits an image of
    /// the given aspect ratio, centred; for a 2-D run, whose particles all lie at z = 0.
    pub fn fit_orthographic(bounds: &Bounds, aspect: f32) -> Camera {
        let target = (bounds.min + bounds.max) * 0.5;
        let half = (bounds.max - bounds.min) * 0.5;
        let scene_radius = half.length().max(1e-6);
        let half_height = (half.y.max(half.x / aspect) * MARGIN).max(scene_radius * 1e-3);
        Camera {
            target,
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            // In front of the whole box; an orthographic image does not depend on it.
            distance: 2.0 * scene_radius,
            aspect,
            scene_radius,
            ortho_half_height: Some(half_height),
        }
    }

    pub fn view(&self) -> Mat4 {
        let (_, up, _) = self.basis();
        Mat4::look_at_rh(self.eye(), self.target, up)
    }

    /// Depth range (near, far) that holds the scene sphere.
    pub fn depth_range(&self) -> (f32, f32) {
        let r = self.scene_radius * 1.5;
        let near = (self.distance - r).max(self.distance * 1e-3);
        (near, self.distance + r)
    }

    pub fn proj(&self) -> Mat4 {
        let (near, far) = self.depth_range();
        match self.ortho_half_height {
            // Depth to [0, 1], as perspective_rh (wgpu's convention).
            Some(h) => Mat4::orthographic_rh(-h * self.aspect, h * self.aspect, -h, h, near, far),
            None => Mat4::perspective_rh(FOV_Y_DEG.to_radians(), self.aspect, near, far),
        }
    }

    /// Distance of `p` from the eye along the viewing direction (larger is farther).
    pub fn depth(&self, p: Vec3) -> f32 {
        let (_, _, back) = self.basis();
        (self.eye() - p).dot(back)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Bounds {
        Bounds { min: Vec3::ZERO, max: Vec3::new(2.0, 1.0, 0.5) }
    }

    #[test]
    fn side_view_has_x_right_and_y_up() {
        let cam = Camera::fit(&unit_box(), 0.0, 0.0, 16.0 / 9.0);
        let (right, up, back) = cam.basis();
        assert!((right - Vec3::X).length() < 1e-6);
        assert!((up - Vec3::Y).length() < 1e-6);
        assert!((back - Vec3::Z).length() < 1e-6);
        let top = Camera::fit(&unit_box(), 0.0, 90.0, 1.0);
        let (right, up, _) = top.basis();
        assert!((right - Vec3::X).length() < 1e-6);
        assert!((up + Vec3::Z).length() < 1e-5);
    }

    #[test]
    fn fitted_box_is_inside_the_frame_and_fills_it() {
        for (az, el) in [(0.0, 0.0), (30.0, 25.0), (0.0, 90.0), (-120.0, 40.0)] {
            let b = unit_box();
            let cam = Camera::fit(&b, az, el, 1.5);
            let m = cam.proj() * cam.view();
            let mut extent: f32 = 0.0;
            for c in b.corners() {
                let p = m.project_point3(c);
                assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && (0.0..=1.0).contains(&p.z), "{az} {el}: {p}");
                extent = extent.max(p.x.abs()).max(p.y.abs());
            }
            assert!(extent > 0.85, "{az} {el}: the box uses only {extent} of the frame");
        }
    }

    #[test]
    fn orthographic_fit_frames_the_x_y_extent() {
        let flat = Bounds { min: Vec3::new(-0.01, -0.01, 0.0), max: Vec3::new(0.11, 0.16, 0.0) };
        for aspect in [0.5, 1.0, 16.0 / 9.0] {
            let cam = Camera::fit_orthographic(&flat, aspect);
            let (right, up, _) = cam.basis();
            assert!((right - Vec3::X).length() < 1e-6 && (up - Vec3::Y).length() < 1e-6);
            let m = cam.proj() * cam.view();
            let (mut ex, mut ey) = (0.0f32, 0.0f32);
            for c in flat.corners() {
                let p = m.project_point3(c);
                assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && (0.0..=1.0).contains(&p.z), "{aspect}: {p}");
                ex = ex.max(p.x.abs());
                ey = ey.max(p.y.abs());
            }
            // Fills the frame along the tighter side, and x grows to the right, y upwards.
            assert!(ex.max(ey) > 0.9, "{aspect}: uses only {ex} x {ey} of the frame");
            assert!(m.project_point3(flat.max).x > 0.0 && m.project_point3(flat.max).y > 0.0);
            // Orthographic: the projected size does not change with the depth.
            let a = m.project_point3(Vec3::new(0.11, 0.16, 0.02));
            assert!((a.x - m.project_point3(flat.max).x).abs() < 1e-6);
        }
    }
}
