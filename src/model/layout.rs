//! Structs shared bit-for-bit between the host and the WGSL shaders (`shaders/common.wgsl`).
//! `tests/shaders.rs` checks every size and field offset against naga's reflection of the WGSL.

use super::frame::{oct_decode, oct_encode};
use bytemuck::{Pod, Zeroable};

/// A node of the GPU's BVH: the boxes of both children of one inner node of the binary tree, so
/// one load tests both. A child is 4 words: its box as 16-bit coordinates on the scene's
/// [`BvhGrid`] (`min.x | min.y << 16`, `min.z | max.x << 16`, `max.y | max.z << 16`, rounded
/// outward), then its reference: the index of its own node, or, with [`BVH_LEAF`] set, a leaf of
/// triangles `first..first + count` (`first` in bits 0–25, `count` in bits 26–30).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct BvhNode {
    /// Left child.
    pub l: [u32; 4],
    /// Right child.
    pub r: [u32; 4],
}

/// Marks a leaf child in [`BvhNode`].
pub const BVH_LEAF: u32 = 0x8000_0000;

/// The grid of a BVH's 16-bit box coordinates: world = `origin` + grid / `scale`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct BvhGrid {
    /// World position of grid coordinate 0.
    pub origin: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// Grid units per world unit, per axis.
    pub scale: [f32; 3],
    /// Padding.
    pub _pad1: u32,
}

/// A triangle in BVH order, ready for Möller–Trumbore: vertex 0 and two edges.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuTriangle {
    /// Vertex 0.
    pub v0: [f32; 3],
    /// Index of the triangle in the mesh.
    pub id: u32,
    /// v1 − v0.
    pub e1: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// v2 − v0.
    pub e2: [f32; 3],
    /// Padding.
    pub _pad1: u32,
}

/// Shading data of a mesh triangle, indexed by mesh order.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct TriangleShading {
    /// Normal at vertex 0; w: x of the unit face normal.
    pub n0: [f32; 4],
    /// Normal at vertex 1; w: y of the face normal.
    pub n1: [f32; 4],
    /// Normal at vertex 2; w: z of the face normal.
    pub n2: [f32; 4],
    /// uv0 in xy, uv1 in zw.
    pub uv01: [f32; 4],
    /// uv2 in xy; z, w unused.
    pub uv2: [f32; 4],
}

/// Reflectance of one texel (capture-format.md, Reflectance model).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct TexelParams {
    /// ρd per RGB channel.
    pub rho_d: [f32; 3],
    /// ρs.
    pub rho_s: f32,
    /// α (Ward's RMS slope, or GGX's α).
    pub alpha: f32,
    /// Which lobe ρs and α belong to: `lobe::LOBE_WARD` (0) or `lobe::LOBE_GGX` (1).
    pub lobe: u32,
    /// The coat's refractive index (the GGX lobe only).
    pub ior: f32,
    /// The texel's shading normal (world frame), octahedral as [`oct_encode`] packs it; 0 where
    /// it is the mesh's (capture-format.md, `normal.exr`).
    pub normal: u32,
}

impl TexelParams {
    /// The texel's own shading normal, where it holds one.
    pub fn own_normal(&self) -> Option<glam::Vec3> {
        (self.normal != 0).then(|| oct_decode(self.normal))
    }

    /// The normal the texel shades with: its own where it holds one, else `mesh`.
    pub fn shading_normal(&self, mesh: glam::Vec3) -> glam::Vec3 {
        self.own_normal().unwrap_or(mesh)
    }

    /// Sets its shading normal (`None`: the mesh's). The packing of +z (0) is moved by one step
    /// of the 16-bit code (0.002°), since 0 stands for "the mesh's".
    pub fn set_normal(&mut self, n: Option<glam::Vec3>) {
        self.normal = n.map_or(0, |n| oct_encode(n.normalize()).max(1));
    }
}

/// A photon stored on a surface after at least one bounce.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct Photon {
    /// Hit position.
    pub pos: [f32; 3],
    /// Texel of the hit (index into the parameter maps).
    pub texel: u32,
    /// Unit direction toward where the photon came from.
    pub dir: [f32; 3],
    /// Shading normal at the hit, octahedral, packed 2×16 snorm.
    pub normal_oct: u32,
    /// Power per RGB channel (watts).
    pub power: [f32; 3],
    /// Unique, deterministic key: path index × 32 + bounce.
    pub key: u32,
}

/// How a stored photon's path left the surface hit before it: enough to recompute the photon's
/// power for other texel parameters without re-tracing (`shaders/reweight.wgsl`). Stored beside
/// the photon, at the same index.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct PhotonLink {
    /// Index of the same path's previous stored photon in the chunk (`NONE` for the first).
    pub prev: u32,
    /// Texel of the scattering hit; bit 31 set when the specular component was sampled.
    pub texel: u32,
    /// Incoming direction at the scattering hit (toward where the light came from), octahedral.
    pub wi_oct: u32,
    /// Shading normal used at the scattering hit, octahedral.
    pub normal_oct: u32,
    /// The sampling weight without the BRDF: cos θo / (component probability · direction pdf).
    /// The photon's power is the emitted power times Π f_component · g over its path.
    pub g: f32,
}

/// Bit of `PhotonLink::texel` marking a specular scattering.
pub const LINK_SPECULAR: u32 = 1 << 31;

/// A point where reflected radiance is estimated from the photon map.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GatherQuery {
    /// Surface point.
    pub pos: [f32; 3],
    /// Texel whose α weights the specular lobe; `u32::MAX` for "no query".
    pub texel: u32,
    /// Unit shading normal.
    pub normal: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// Unit direction toward the viewer.
    pub wo: [f32; 3],
    /// Padding.
    pub _pad1: u32,
}

/// The photon-map estimate at a query: irradiance and the ρs = 1 specular radiance.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GatherResult {
    /// Indirect irradiance E per channel (w unused).
    pub irradiance: [f32; 4],
    /// Σ Φ · f_lobe(α) / (π r²) with ρs = 1, per channel (w unused).
    pub specular: [f32; 4],
}

/// A ray for the tracing kernel.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuRay {
    /// Origin.
    pub origin: [f32; 3],
    /// Largest t accepted.
    pub tmax: f32,
    /// Direction (need not be unit).
    pub dir: [f32; 3],
    /// Padding.
    pub _pad: u32,
}

/// The closest hit of a ray: `tri == u32::MAX` for a miss.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuHit {
    /// Distance along the ray in units of its direction.
    pub t: f32,
    /// Barycentric u.
    pub u: f32,
    /// Barycentric v.
    pub v: f32,
    /// Mesh triangle index.
    pub tri: u32,
}

/// Marks "no triangle" in hits and queries.
pub const NONE: u32 = u32::MAX;

const _: () = assert!(std::mem::size_of::<BvhNode>() == 32);
const _: () = assert!(std::mem::size_of::<BvhGrid>() == 32);
const _: () = assert!(std::mem::size_of::<GpuTriangle>() == 48);
const _: () = assert!(std::mem::size_of::<TriangleShading>() == 80);
const _: () = assert!(std::mem::size_of::<TexelParams>() == 32);
const _: () = assert!(std::mem::size_of::<Photon>() == 48);
const _: () = assert!(std::mem::size_of::<PhotonLink>() == 20);
const _: () = assert!(std::mem::size_of::<GatherQuery>() == 48);
const _: () = assert!(std::mem::size_of::<GatherResult>() == 32);
const _: () = assert!(std::mem::size_of::<GpuRay>() == 32);
const _: () = assert!(std::mem::size_of::<GpuHit>() == 16);

/// Uniforms of `trace_rays.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct TraceParams {
    /// Rays in the batch.
    pub count: u32,
    /// Padding.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
}

/// Uniforms of `trace_photons.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct PhotonParams {
    /// Light position; w: 1 − cos θmax of the emission cone (2 for the whole sphere).
    pub light_pos: [f32; 4],
    /// Power of one photon per channel (w unused).
    pub power: [f32; 4],
    /// Bounding sphere centre and radius.
    pub bound: [f32; 4],
    /// Cone axis, or a directional light's direction toward it; w: `EMIT_CONE`, `EMIT_DISC` or
    /// `EMIT_SURFACE`.
    pub axis: [f32; 4],
    /// Photon paths in this chunk.
    pub count: u32,
    /// Global index of the chunk's first path.
    pub first_path: u32,
    /// Seed.
    pub seed: u32,
    /// Photon slots in the buffer.
    pub capacity: u32,
    /// Texture width.
    pub tex_w: u32,
    /// Texture height.
    pub tex_h: u32,
    /// Most surface hits per path.
    pub max_depth: u32,
    /// Consecutive paths each invocation traces, one after the other (path regeneration).
    pub paths_per_lane: u32,
    /// Ray offset from surfaces.
    pub eps: f32,
    /// `EMIT_SURFACE`: triangles in the emission table (`gpu::emit`).
    pub emit_triangles: u32,
    /// Padding.
    pub _pad2: f32,
    /// Padding.
    pub _pad3: f32,
}

/// Uniforms of `store.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct PlaceParams {
    /// Photons in the chunk.
    pub count: u32,
    /// The store slot its first photon (in grid order) goes to.
    pub base: u32,
    /// Padding.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
}

/// Uniforms of `reweight.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct ReweightParams {
    /// Emitted power of one photon path per channel (w unused).
    pub power: [f32; 4],
    /// Photons in the chunk.
    pub count: u32,
    /// Non-zero: these are the parameters the photons were traced with; record each photon's
    /// power under them as the reference of later re-weightings.
    pub snapshot: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
}

/// Uniforms of `build_grid.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GridParams {
    /// Photons in the chunk.
    pub count: u32,
    /// Buckets − 1 (a power of two minus one).
    pub mask: u32,
    /// 1 / cell size.
    pub inv_cell: f32,
    /// Scan blocks (buckets / 1024).
    pub blocks: u32,
}

/// Uniforms of `gather.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GatherParams {
    /// Queries.
    pub count: u32,
    /// Buckets − 1.
    pub mask: u32,
    /// 1 / cell size (cell = 2 r).
    pub inv_cell: f32,
    /// Gather radius r.
    pub radius: f32,
    /// 1 / (π r²).
    pub inv_area: f32,
    /// Least cosine between photon and query normals.
    pub cos_normal: f32,
    /// Non-zero: add to the results instead of overwriting.
    pub accumulate: u32,
    /// List segments per query (`gather_lists`).
    pub segments: u32,
    /// Added to the photon indices the lists record (`fill_lists`).
    pub base: u32,
    /// First list segment summed (`gather_lists`).
    pub first_segment: u32,
    /// Non-zero: `fill_lists` records each photon by its position in the grid's order (where a
    /// store places it, `store.wgsl`) rather than by its index in the chunk.
    pub ranked: u32,
    /// Padding.
    pub _pad2: u32,
}

/// Set in [`DiscEntry::photon`] where the photon lies within the gather radius but fails the
/// facing tests (it arrives from behind, or lies on a surface facing another way): it adds
/// nothing to the estimate.
pub const NOT_COUNTED: u32 = 0x8000_0000;

/// One photon of a gather disc (`gather.wgsl`'s disc lists): its index in the chunk and the
/// α-free factor of its ρs = 1 lobe toward the query's viewer (`lobe_geometry`). The lists hold
/// every photon within the radius; those the facing tests reject are marked [`NOT_COUNTED`], with
/// zero factors.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct DiscEntry {
    /// Photon index in its chunk (or its slot in a store), with [`NOT_COUNTED`] where it does
    /// not count.
    pub photon: u32,
    /// tan²θh of the half vector between the photon's direction and the viewer's.
    pub tan2: f32,
    /// 1 / (4π √(cos θi cos θo)), or 0 where the lobe vanishes.
    pub k: f32,
}

/// Uniforms of `shade_direct.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct ShadeParams {
    /// Camera origin.
    pub origin: [f32; 4],
    /// Step of the ray direction per pixel column (`Frame::ray_steps`).
    pub step_x: [f32; 4],
    /// Step of the ray direction per pixel row.
    pub step_y: [f32; 4],
    /// The ray direction at pixel coordinate (0, 0).
    pub dir0: [f32; 4],
    /// Light: (position, 1) or (unit direction toward it, 0).
    pub light_pos: [f32; 4],
    /// Intensity (point) or irradiance (directional).
    pub intensity: [f32; 4],
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Texture width.
    pub tex_w: u32,
    /// Texture height.
    pub tex_h: u32,
    /// Ray offset from surfaces.
    pub eps: f32,
    /// Padding.
    pub _pad0: f32,
    /// Padding.
    pub _pad1: f32,
    /// Padding.
    pub _pad2: f32,
}

/// `PhotonParams::axis.w` of a point light: photons leave it in the cone that holds the bounds.
pub const EMIT_CONE: f32 = 0.0;
/// `PhotonParams::axis.w` of a directional light: photons start on the bounds' disc facing it.
pub const EMIT_DISC: f32 = 1.0;
/// `PhotonParams::axis.w` of paths that start on the surface, from an emission table
/// (`gpu::emit`).
pub const EMIT_SURFACE: f32 = 2.0;
