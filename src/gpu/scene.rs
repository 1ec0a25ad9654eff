//! The scene on the GPU: BVH nodes, triangles, shading data and the BVH's grid as bind group 1.
//!
//! A mesh of millions of triangles outgrows one storage binding (128 MiB on lavapipe: 2 M
//! triangles' shading data), so each array is split into chunks of a fixed number of entries,
//! each its own binding, as `bvh.wgsl` declares them; a chunk a scene does not need is bound to
//! a one-entry buffer.

use super::GpuContext;
use crate::capture::mesh::MAX_TRIANGLES;
use crate::error::{Error, Result};
use crate::scene::Scene;
use bytemuck::{Pod, Zeroable};

/// log2 of the BVH nodes per chunk (`NODE_SHIFT` in `bvh.wgsl`): 64 MiB.
pub const NODE_SHIFT: u32 = 21;
/// Chunks of BVH nodes.
pub const NODE_CHUNKS: usize = 4;
/// log2 of the triangles per chunk of the traversal's triangles (`TRI_SHIFT`): 96 MiB.
pub const TRI_SHIFT: u32 = 21;
/// Chunks of the traversal's triangles.
pub const TRI_CHUNKS: usize = 5;
/// log2 of the triangles per chunk of shading data (`SHADING_SHIFT`): 80 MiB.
pub const SHADING_SHIFT: u32 = 20;
/// Chunks of shading data.
pub const SHADING_CHUNKS: usize = 10;
/// Bindings of bind group 1: the chunks, then the grid.
pub const SCENE_BINDINGS: usize = NODE_CHUNKS + TRI_CHUNKS + SHADING_CHUNKS + 1;
/// Most BVH nodes the chunks hold.
pub const MAX_NODES: usize = NODE_CHUNKS << NODE_SHIFT;

const _: () =
    assert!(TRI_CHUNKS << TRI_SHIFT == MAX_TRIANGLES && SHADING_CHUNKS << SHADING_SHIFT == MAX_TRIANGLES);

/// Scene buffers and their bind group.
pub struct SceneGpu {
    /// Bind group 1 of every tracing stage.
    pub bind_group: wgpu::BindGroup,
    /// Whether an array needs more than its first chunk (the stages' variant for any scene).
    pub chunked: bool,
    _buffers: Vec<wgpu::Buffer>,
}

impl SceneGpu {
    /// Uploads `scene`.
    pub fn new(gpu: &GpuContext, scene: &Scene) -> Result<SceneGpu> {
        let (nodes, tris) = (scene.bvh.nodes.len(), scene.bvh.triangles.len());
        if tris > MAX_TRIANGLES || nodes > MAX_NODES {
            return Err(Error::Limits(format!(
                "the scene's {tris} triangles ({nodes} BVH nodes) are more than gpu-reflect's scene buffers hold ({MAX_TRIANGLES} triangles, {MAX_NODES} nodes): reduce the mesh with `gpu-reflect simplify`"
            )));
        }
        let mut buffers = chunks(gpu, "bvh nodes", &scene.bvh.nodes, NODE_SHIFT, NODE_CHUNKS)?;
        buffers.extend(chunks(gpu, "bvh triangles", &scene.bvh.triangles, TRI_SHIFT, TRI_CHUNKS)?);
        buffers.extend(chunks(gpu, "triangle shading", &scene.bvh.shading, SHADING_SHIFT, SHADING_CHUNKS)?);
        buffers.push(gpu.storage("bvh grid", &[scene.bvh.grid])?);
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
            .collect();
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &gpu.scene_layout,
            entries: &entries,
        });
        let chunked = nodes > 1 << NODE_SHIFT || tris > 1 << SHADING_SHIFT.min(TRI_SHIFT);
        if chunked {
            log::info!(
                "the scene's {tris} triangles span several buffers: the tracing stages are compiled for it"
            );
        }
        Ok(SceneGpu { bind_group, chunked, _buffers: buffers })
    }
}

/// `data` in `count` buffers of 2^`shift` entries each; those past its end hold one zeroed entry.
fn chunks<T: Pod + Zeroable>(
    gpu: &GpuContext,
    label: &str,
    data: &[T],
    shift: u32,
    count: usize,
) -> Result<Vec<wgpu::Buffer>> {
    let per = 1usize << shift;
    let mut out: Vec<wgpu::Buffer> =
        data.chunks(per).map(|c| gpu.storage(label, c)).collect::<Result<_>>()?;
    if out.is_empty() {
        out.push(gpu.storage(label, &[T::zeroed()])?);
    }
    // A buffer may be bound more than once: the unused chunks share one small buffer.
    let unused = if out.len() < count { Some(gpu.storage(label, &[T::zeroed()])?) } else { None };
    while out.len() < count {
        out.push(unused.clone().expect("an unused chunk's buffer"));
    }
    Ok(out)
}
