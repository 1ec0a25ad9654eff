//! The GPU side: one module per compute stage, each owning its pipeline, bind-group layout and
//! dispatch. Shaders live in `shaders/`; `common.wgsl` (and, for the stages that trace the scene,
//! `bvh.wgsl` with the scene's accessors: `scene_one.wgsl`, or `scene_chunked.wgsl` for a scene
//! beyond one chunk per array) is prepended to each. Where the adapter is a CPU, the ray and
//! photon stages run on the host instead (`host.rs`: the twins of `crate::cpu` on every core).

pub mod context;
pub mod emit;
pub mod gather;
pub mod grid;
pub mod host;
pub mod photons;
pub mod scene;
pub mod shade;
pub mod store;
pub mod trace_rays;

pub use context::{AdapterChoice, GpuContext};
pub use host::Engine;

/// A scene on an adapter: the device, the scene and its buffers there, which every stage that
/// traces or shades the scene takes together.
#[derive(Clone, Copy)]
pub struct GpuScene<'a> {
    /// The device.
    pub gpu: &'a GpuContext,
    /// The scene (mesh, BVH, texel atlas).
    pub scene: &'a crate::scene::Scene,
    /// Its buffers on the device.
    pub scene_gpu: &'a scene::SceneGpu,
}

/// Threads per workgroup of every stage but the grid build (`@workgroup_size(64)` in WGSL;
/// `tests/shaders.rs` checks each entry point against it).
pub const WORKGROUP: u32 = 64;

/// WGSL sources, by stage.
pub mod shaders {
    /// Shared structs and functions.
    pub const COMMON: &str = include_str!("../../shaders/common.wgsl");
    /// The scene bind group and BVH traversal.
    pub const BVH: &str = include_str!("../../shaders/bvh.wgsl");
    /// The scene's accessors for a scene of one chunk per array.
    pub const SCENE_ONE: &str = include_str!("../../shaders/scene_one.wgsl");
    /// The scene's accessors for any scene.
    pub const SCENE_CHUNKED: &str = include_str!("../../shaders/scene_chunked.wgsl");
    /// Ray batches.
    pub const TRACE_RAYS: &str = include_str!("../../shaders/trace_rays.wgsl");
    /// Photon tracing.
    pub const TRACE_PHOTONS: &str = include_str!("../../shaders/trace_photons.wgsl");
    /// Photon re-weighting.
    pub const REWEIGHT: &str = include_str!("../../shaders/reweight.wgsl");
    /// Placing chunks into photon stores.
    pub const STORE: &str = include_str!("../../shaders/store.wgsl");
    /// Hash-grid build.
    pub const BUILD_GRID: &str = include_str!("../../shaders/build_grid.wgsl");
    /// Radiance estimate.
    pub const GATHER: &str = include_str!("../../shaders/gather.wgsl");
    /// Camera rays and direct light.
    pub const SHADE_DIRECT: &str = include_str!("../../shaders/shade_direct.wgsl");

    /// Every stage as (name, full source) in the order the GPU compiles it.
    pub fn all() -> Vec<(&'static str, String)> {
        vec![
            ("trace_rays", [COMMON, BVH, SCENE_ONE, TRACE_RAYS].concat()),
            ("trace_photons", [COMMON, BVH, SCENE_ONE, TRACE_PHOTONS].concat()),
            ("reweight", [COMMON, REWEIGHT].concat()),
            ("store", [COMMON, STORE].concat()),
            ("build_grid", [COMMON, BUILD_GRID].concat()),
            ("gather", [COMMON, GATHER].concat()),
            ("shade_direct", [COMMON, BVH, SCENE_ONE, SHADE_DIRECT].concat()),
            ("trace_rays_chunked", [COMMON, BVH, SCENE_CHUNKED, TRACE_RAYS].concat()),
            ("trace_photons_chunked", [COMMON, BVH, SCENE_CHUNKED, TRACE_PHOTONS].concat()),
            ("shade_direct_chunked", [COMMON, BVH, SCENE_CHUNKED, SHADE_DIRECT].concat()),
        ]
    }
}
