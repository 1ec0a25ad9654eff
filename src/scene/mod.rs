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

impl Scene {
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
