// The scene's accessors for a scene of one chunk per array (bvh.wgsl): the first chunk, read
// directly.

fn bvh_node(i: u32) -> BvhNode {
    return bvh_nodes0[i];
}

fn tri_edges(i: u32) -> TriEdges {
    return TriEdges(bvh_tris0[i].v0, bvh_tris0[i].e1, bvh_tris0[i].e2);
}

fn tri_id(i: u32) -> u32 {
    return bvh_tris0[i].id;
}

fn tri_shading_of(i: u32) -> TriangleShading {
    return tri_shading0[i];
}
