//! The scene the GPU stages work on: the mesh, its BVH and its texel atlas.

pub mod bvh;
pub mod camera;
pub mod texels;

use crate::capture::mesh::Mesh;
use crate::capture::Capture;
use crate::error::Result;
use crate::scene::bvh::Bvh;
use crate::scene::texels::TexelAtlas;
use glam::Vec3;

/// Mesh + BVH + texel atlas, with the bounds that photon emission aims at.
pub struct Scene {
    /// Geometry.
    pub mesh: Mesh,
    /// Its BVH.
    pub bvh: Bvh,
    /// Per texel: the surface it stands for.
    pub atlas: TexelAtlas,
    /// Bounding-sphere centre.
    pub center: Vec3,
    /// Bounding-sphere radius.
    pub radius: f32,
    /// Offset that moves ray origins off surfaces (scaled to the object).
    pub eps: f32,
    /// Total surface area (m²).
    pub area: f32,
}

impl Scene {
    /// Builds the BVH and the texel atlas of `mesh` for a `width × height` texture.
    pub fn new(mesh: Mesh, width: u32, height: u32) -> Scene {
        let bvh = Bvh::build(&mesh);
        let atlas = TexelAtlas::build(&mesh, width, height);
        let (center, radius) = mesh.bounding_sphere();
        let area = mesh.triangles.iter().map(|t| t.area()).sum();
        Scene { mesh, bvh, atlas, center, radius: radius.max(1e-6), eps: radius.max(1e-6) * 1e-5, area }
    }

    /// How far off a surface the host starts its visibility and shadow rays (10⁻⁴ of the
    /// bounding radius; the shaders offset by `eps`).
    pub fn visibility_offset(&self) -> f32 {
        self.radius * 1e-4
    }

    /// Texture width.
    pub fn tex_w(&self) -> u32 {
        self.atlas.width
    }

    /// Texture height.
    pub fn tex_h(&self) -> u32 {
        self.atlas.height
    }
}

/// How large a texel of the maps looks in the photographs.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TexelFootprint {
    /// The median over the covered texels, each in the frame that shows it largest, of the
    /// texel's size in pixels there (the side of a square of its projected area).
    pub median_px: f32,
    /// The smallest texture, in whole multiples of 16, whose median texel spans at most
    /// [`TexelFootprint::FINE_PX`] pixels.
    pub suggested: [u32; 2],
}

impl TexelFootprint {
    /// The texel size at or under which the maps resolve what the photographs do: a texel
    /// coarser than a pixel averages what changes within it (a paint's edge) and relights
    /// blocky.
    pub const FINE_PX: f32 = 0.75;

    /// "a texel spans 1.10 px of the photographs (median)".
    pub fn describe(&self) -> String {
        format!("a texel spans {:.2} px of the photographs (median)", self.median_px)
    }

    /// The advice when a texel is coarser than a pixel, else `None`.
    pub fn hint(&self) -> Option<String> {
        (self.median_px > 1.0).then(|| {
            format!(
                "reflectance that changes within a texel (a paint's edge) is averaged and relights blocky: a texture of {}×{} (capture.json `texture`, or `--size` on import) makes a texel at most {} px (docs/real-photographs.md: a painted look-alike relit at 6.41% instead of 7.91%; a one-paint ball gained nothing)",
                self.suggested[0],
                self.suggested[1],
                Self::FINE_PX
            )
        })
    }
}

impl Scene {
    /// How large the texels look in `frames` (front-facing and inside the image; occlusion
    /// is not traced): `None` when no texel is seen.
    pub fn texel_footprint(&self, frames: &[camera::Frame]) -> Option<TexelFootprint> {
        let (w, h) = (self.tex_w(), self.tex_h());
        // A triangle's world area per texel of its UV area: the side of one texel on it.
        let side: Vec<f32> = self
            .mesh
            .triangles
            .iter()
            .map(|t| {
                let uv = (t.uv[1] - t.uv[0]).perp_dot(t.uv[2] - t.uv[0]).abs() * 0.5 * (w * h) as f32;
                if uv > 0.0 {
                    (t.area() / uv).sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        let mut px: Vec<f32> = self
            .atlas
            .texels
            .iter()
            .flatten()
            .filter_map(|t| {
                frames
                    .iter()
                    .filter_map(|f| {
                        let v = t.pos - f.origin;
                        let z = v.dot(f.forward);
                        let (x, y) = (v.dot(f.x_axis) / z * f.fx + f.cx, v.dot(f.y_axis) / z * f.fy + f.cy);
                        let inside =
                            z > 0.0 && x >= 0.0 && y >= 0.0 && x < f.width as f32 && y < f.height as f32;
                        // Seen at an angle, the texel is foreshortened along one axis: the
                        // side of a square of its area in pixels.
                        let cos = -t.normal.dot(v) / v.length();
                        (inside && cos > 0.0)
                            .then(|| side[t.tri as usize] * cos.sqrt() * (f.fx * f.fy).sqrt() / z)
                    })
                    .reduce(f32::max)
            })
            .filter(|v| *v > 0.0)
            .collect();
        if px.is_empty() {
            return None;
        }
        px.sort_by(f32::total_cmp);
        let median_px = px[px.len() / 2];
        let scale = (median_px / TexelFootprint::FINE_PX).max(1.0);
        let up = |n: u32| ((n as f32 * scale / 16.0).ceil() as u32 * 16).max(n);
        Some(TexelFootprint { median_px, suggested: [up(w), up(h)] })
    }

    /// A gather query per texel (viewer along the normal); uncovered texels get `texel == NONE`.
    pub fn texel_queries(&self) -> Vec<crate::model::layout::GatherQuery> {
        use crate::model::layout::{GatherQuery, NONE};
        self.atlas
            .texels
            .iter()
            .enumerate()
            .map(|(i, t)| match t {
                Some(t) => GatherQuery {
                    pos: t.pos.into(),
                    texel: i as u32,
                    normal: t.normal.into(),
                    wo: t.normal.into(),
                    ..Default::default()
                },
                None => GatherQuery { texel: NONE, ..Default::default() },
            })
            .collect()
    }
}

/// Loads the capture's mesh and builds its scene.
pub fn load_scene(capture: &Capture) -> Result<Scene> {
    let path = capture.path(&capture.desc.mesh);
    let mesh = Mesh::load(&path)?;
    let tex = capture.desc.texture;
    let scene = Scene::new(mesh, tex.width, tex.height);
    let covered = scene.atlas.covered();
    if scene.atlas.overlapping > 0 {
        log::warn!(
            "{}: {} of {covered} covered texels ({:.1}%) lie inside more than one triangle (overlapping UV charts); each such texel stands for the first triangle only",
            path.display(),
            scene.atlas.overlapping,
            scene.atlas.overlapping as f64 * 100.0 / covered.max(1) as f64
        );
    }
    Ok(scene)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::Camera;
    use glam::Vec3;

    /// A 0.2 m plane of 64² texels facing a camera 1 m away with fx = 512 px: a texel of
    /// 0.2/64 m spans 0.2/64 · 512 / 1 = 1.6 px. Tilted by 60°, its projected area halves.
    #[test]
    fn a_texel_spans_its_side_times_the_focal_length_over_the_distance() {
        let scene = Scene::new(crate::truth::synth::plane(0.2, 4), 64, 64);
        let fov = 2.0 * (256.0f32 / 512.0).atan().to_degrees();
        let cam = Camera::look_at(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, Vec3::Y, fov, 512, 512);
        let f = scene.texel_footprint(&[camera::Frame::new(&cam)]).expect("the plane is seen");
        // z is the depth along the view axis: 1 m for every point of the plane.
        // Off the axis a texel is seen a little obliquely (cos θ ≥ 0.99 here).
        assert!((f.median_px - 1.6).abs() < 0.01, "{f:?}");
        // 1.6 / 0.75 = 2.13 times as many texels per side: 64 · 2.13 = 137 → 144.
        assert_eq!(f.suggested, [144, 144]);
        let tilted = Camera::look_at(
            Vec3::new(60f32.to_radians().sin(), 0.0, 0.5),
            Vec3::ZERO,
            Vec3::Y,
            fov,
            512,
            512,
        );
        let t = scene.texel_footprint(&[camera::Frame::new(&tilted)]).expect("the plane is seen");
        assert!((t.median_px - 1.6 * 0.5f32.sqrt()).abs() < 0.03, "{t:?}");
        // Seen from behind it shows no texel.
        let back = Camera::look_at(Vec3::new(0.0, 0.0, -1.0), Vec3::ZERO, Vec3::Y, fov, 512, 512);
        assert_eq!(scene.texel_footprint(&[camera::Frame::new(&back)]), None);
    }
}
