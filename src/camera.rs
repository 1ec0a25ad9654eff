//! The pinhole camera of capture-format.md.

use crate::capture::Camera;
use glam::Vec3;

/// A camera's frame: origin and the scaled right/up vectors of its image plane at z = 1.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Centre of projection.
    pub origin: Vec3,
    /// Right × tan(fov/2) × W/H.
    pub right: Vec3,
    /// True up × tan(fov/2).
    pub up: Vec3,
    /// Unit forward.
    pub forward: Vec3,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
}

impl Frame {
    /// The frame of `cam`.
    pub fn new(cam: &Camera) -> Frame {
        let origin = Vec3::from(cam.origin);
        let forward = (Vec3::from(cam.target) - origin).normalize();
        let right = forward.cross(Vec3::from(cam.up)).normalize();
        let up = right.cross(forward);
        let tan = (cam.fov_y_deg.to_radians() * 0.5).tan();
        let aspect = cam.width as f32 / cam.height as f32;
        Frame {
            origin,
            right: right * tan * aspect,
            up: up * tan,
            forward,
            width: cam.width,
            height: cam.height,
        }
    }

    /// Continuous pixel coordinates of `pos` (pixel centres at integer + 0.5) and its depth
    /// along the view; `None` behind the camera.
    pub fn project(&self, pos: Vec3) -> Option<(f32, f32, f32)> {
        let d = pos - self.origin;
        let z = d.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let x = d.dot(self.right) / (z * self.right.length_squared());
        let y = d.dot(self.up) / (z * self.up.length_squared());
        Some(((x + 1.0) * 0.5 * self.width as f32, (1.0 - y) * 0.5 * self.height as f32, z))
    }

    /// Whether `pos` projects inside the image.
    pub fn in_frame(&self, pos: Vec3) -> bool {
        self.project(pos).is_some_and(|(x, y, _)| {
            (0.0..self.width as f32).contains(&x) && (0.0..self.height as f32).contains(&y)
        })
    }

    /// Unit direction of the ray through the centre of pixel (px, py).
    pub fn ray(&self, px: u32, py: u32) -> Vec3 {
        let x = 2.0 * (px as f32 + 0.5) / self.width as f32 - 1.0;
        let y = 1.0 - 2.0 * (py as f32 + 0.5) / self.height as f32;
        (x * self.right + y * self.up + self.forward).normalize()
    }
}
