//! The scene on the GPU: BVH nodes, triangles, shading data and the BVH's grid as bind group 1.

use super::GpuContext;
use crate::error::Result;
use crate::scene::Scene;

/// Scene buffers and their bind group.
pub struct SceneGpu {
    /// Bind group 1 of every tracing stage.
    pub bind_group: wgpu::BindGroup,
    _buffers: [wgpu::Buffer; 4],
}

impl SceneGpu {
    /// Uploads `scene`.
    pub fn new(gpu: &GpuContext, scene: &Scene) -> Result<SceneGpu> {
        let nodes = gpu.storage("bvh nodes", &scene.bvh.nodes)?;
        let tris = gpu.storage("bvh triangles", &scene.bvh.triangles)?;
        let shading = gpu.storage("triangle shading", &scene.bvh.shading)?;
        let grid = gpu.storage("bvh grid", &[scene.bvh.grid])?;
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &gpu.scene_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: nodes.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: tris.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: shading.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: grid.as_entire_binding() },
            ],
        });
        Ok(SceneGpu { bind_group, _buffers: [nodes, tris, shading, grid] })
    }
}
