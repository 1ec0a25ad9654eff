//! The pinhole camera of capture-format.md: both of its forms (version 1's origin/target/up and
//! field of view, version 2's world_to_camera and intrinsics) resolve to one frame.

use crate::capture::Camera;
use glam::Vec3;

/// A camera's frame: centre, OpenCV axes (x right, y down the image, z forward) in world
/// coordinates and pixel intrinsics.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Centre of projection.
    pub origin: Vec3,
    /// Camera x (image right), unit.
    pub x_axis: Vec3,
    /// Camera y (image down), unit.
    pub y_axis: Vec3,
    /// Unit forward.
    pub forward: Vec3,
    /// Focal lengths in pixels.
    pub fx: f32,
    /// See `fx`.
    pub fy: f32,
    /// Principal point in pixels (COLMAP convention: the top-left pixel's centre is 0.5, 0.5).
    pub cx: f32,
    /// See `cx`.
    pub cy: f32,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
}

impl Frame {
    /// The frame of `cam`.
    pub fn new(cam: &Camera) -> Frame {
        let p = cam.pinhole();
        let axis = |v: glam::DVec3| v.normalize().as_vec3();
        Frame {
            origin: p.centre().as_vec3(),
            x_axis: axis(p.rows[0]),
            y_axis: axis(p.rows[1]),
            forward: axis(p.rows[2]),
            fx: p.k.fx as f32,
            fy: p.k.fy as f32,
            cx: p.k.cx as f32,
            cy: p.k.cy as f32,
            width: p.width,
            height: p.height,
        }
    }

    /// The image's up direction (−y).
    pub fn up(&self) -> Vec3 {
        -self.y_axis
    }

    /// Continuous pixel coordinates of `pos` (pixel centres at integer + 0.5) and its depth
    /// along the view; `None` behind the camera.
    pub fn project(&self, pos: Vec3) -> Option<(f32, f32, f32)> {
        let d = pos - self.origin;
        let z = d.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        Some((self.cx + self.fx * d.dot(self.x_axis) / z, self.cy + self.fy * d.dot(self.y_axis) / z, z))
    }

    /// Whether `pos` projects inside the image.
    pub fn in_frame(&self, pos: Vec3) -> bool {
        self.project(pos).is_some_and(|(x, y, _)| {
            (0.0..self.width as f32).contains(&x) && (0.0..self.height as f32).contains(&y)
        })
    }

    /// The side of one pixel's footprint at depth `z` (on a plane facing the camera).
    pub fn pixel_size(&self, z: f32) -> f32 {
        z / self.fy
    }

    /// The per-pixel steps of the (unnormalised) ray direction and its value at pixel coordinate
    /// (0, 0): dir(px, py) = (px + 0.5)·dx + (py + 0.5)·dy + d0. What the shaders take.
    pub fn ray_steps(&self) -> (Vec3, Vec3, Vec3) {
        let dx = self.x_axis / self.fx;
        let dy = self.y_axis / self.fy;
        (dx, dy, self.forward - self.cx * dx - self.cy * dy)
    }

    /// Unit direction of the ray through the centre of pixel (px, py).
    pub fn ray(&self, px: u32, py: u32) -> Vec3 {
        self.ray_at(px as f32 + 0.5, py as f32 + 0.5)
    }

    /// Unit direction of the ray through the image point (x, y), in pixel coordinates (pixel i
    /// covers [i, i + 1)).
    pub fn ray_at(&self, x: f32, y: f32) -> Vec3 {
        let x = (x - self.cx) / self.fx;
        let y = (y - self.cy) / self.fy;
        (x * self.x_axis + y * self.y_axis + self.forward).normalize()
    }
}
