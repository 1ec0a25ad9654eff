// The scene's accessors for any scene (bvh.wgsl): the first chunk after one compare, the others
// through a switch.

fn bvh_node(i: u32) -> BvhNode {
    if (i < (1u << NODE_SHIFT)) { return bvh_nodes0[i]; }
    return bvh_node_far(i);
}

fn bvh_node_far(i: u32) -> BvhNode {
    let k = i & ((1u << NODE_SHIFT) - 1u);
    var r: BvhNode;
    switch (i >> NODE_SHIFT) {
        case 1u: { r = bvh_nodes1[k]; }
        case 2u: { r = bvh_nodes2[k]; }
        default: { r = bvh_nodes3[k]; }
    }
    return r;
}

fn tri_edges(i: u32) -> TriEdges {
    if (i < (1u << TRI_SHIFT)) { return TriEdges(bvh_tris0[i].v0, bvh_tris0[i].e1, bvh_tris0[i].e2); }
    return tri_edges_far(i);
}

fn tri_edges_far(i: u32) -> TriEdges {
    let k = i & ((1u << TRI_SHIFT) - 1u);
    var r: TriEdges;
    switch (i >> TRI_SHIFT) {
        case 1u: { r = TriEdges(bvh_tris1[k].v0, bvh_tris1[k].e1, bvh_tris1[k].e2); }
        case 2u: { r = TriEdges(bvh_tris2[k].v0, bvh_tris2[k].e1, bvh_tris2[k].e2); }
        case 3u: { r = TriEdges(bvh_tris3[k].v0, bvh_tris3[k].e1, bvh_tris3[k].e2); }
        default: { r = TriEdges(bvh_tris4[k].v0, bvh_tris4[k].e1, bvh_tris4[k].e2); }
    }
    return r;
}

fn tri_id(i: u32) -> u32 {
    if (i < (1u << TRI_SHIFT)) { return bvh_tris0[i].id; }
    return tri_id_far(i);
}

fn tri_id_far(i: u32) -> u32 {
    let k = i & ((1u << TRI_SHIFT) - 1u);
    var r: u32;
    switch (i >> TRI_SHIFT) {
        case 1u: { r = bvh_tris1[k].id; }
        case 2u: { r = bvh_tris2[k].id; }
        case 3u: { r = bvh_tris3[k].id; }
        default: { r = bvh_tris4[k].id; }
    }
    return r;
}

fn tri_shading_of(i: u32) -> TriangleShading {
    if (i < (1u << SHADING_SHIFT)) { return tri_shading0[i]; }
    return tri_shading_of_far(i);
}

fn tri_shading_of_far(i: u32) -> TriangleShading {
    let k = i & ((1u << SHADING_SHIFT) - 1u);
    var r: TriangleShading;
    switch (i >> SHADING_SHIFT) {
        case 1u: { r = tri_shading1[k]; }
        case 2u: { r = tri_shading2[k]; }
        case 3u: { r = tri_shading3[k]; }
        case 4u: { r = tri_shading4[k]; }
        case 5u: { r = tri_shading5[k]; }
        case 6u: { r = tri_shading6[k]; }
        case 7u: { r = tri_shading7[k]; }
        case 8u: { r = tri_shading8[k]; }
        default: { r = tri_shading9[k]; }
    }
    return r;
}
