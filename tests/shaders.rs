//! Every WGSL stage parses and validates with naga, and every struct shared with the host has the
//! same size and member offsets on both sides.

use gpu_reflect::gpu::shaders;
use gpu_reflect::model::layout::*;
use std::mem::{offset_of, size_of};

fn parse(name: &str, source: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}.wgsl does not parse:\n{}", e.emit_to_string(source)));
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}.wgsl does not validate:\n{}", e.emit_to_string(source)));
    module
}

#[test]
fn every_stage_validates() {
    for (name, source) in shaders::all() {
        parse(name, &source);
    }
}

/// Size and (name, offset) of each member of the WGSL struct `name`.
fn reflect(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    for (_, ty) in module.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                return (
                    *span,
                    members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect(),
                );
            }
        }
    }
    panic!("struct {name} not found in WGSL");
}

macro_rules! check_struct {
    ($module:expr, $ty:ident, [$($field:ident),* $(,)?]) => {{
        let (span, members) = reflect($module, stringify!($ty));
        assert_eq!(span as usize, size_of::<$ty>(), "size of {}", stringify!($ty));
        let host: Vec<(String, u32)> = vec![$((stringify!($field).to_string(), offset_of!($ty, $field) as u32)),*];
        assert_eq!(members, host, "member offsets of {}", stringify!($ty));
    }};
}

#[test]
fn shared_structs_match_the_host() {
    let all: std::collections::HashMap<_, _> =
        shaders::all().into_iter().map(|(n, s)| (n, parse(n, &s))).collect();
    let m = &all["trace_photons"];
    check_struct!(m, BvhNode, [l, r]);
    check_struct!(m, BvhGrid, [origin, _pad0, scale, _pad1]);
    check_struct!(m, GpuTriangle, [v0, id, e1, _pad0, e2, _pad1]);
    check_struct!(m, TriangleShading, [n0, n1, n2, uv01, uv2]);
    check_struct!(m, TexelParams, [rho_d, rho_s, alpha, lobe, ior, normal]);
    check_struct!(m, Photon, [pos, texel, dir, normal_oct, power, key]);
    check_struct!(m, PhotonLink, [prev, texel, wi_oct, normal_oct, g]);
    check_struct!(m, GatherQuery, [pos, texel, normal, _pad0, wo, _pad1]);
    check_struct!(m, GatherResult, [irradiance, specular]);
    check_struct!(m, DiscEntry, [photon, tan2, k]);
    check_struct!(m, GpuRay, [origin, tmax, dir, _pad]);
    check_struct!(m, GpuHit, [t, u, v, tri]);
    check_struct!(
        m,
        PhotonParams,
        [
            light_pos,
            power,
            bound,
            axis,
            count,
            first_path,
            seed,
            capacity,
            tex_w,
            tex_h,
            max_depth,
            paths_per_lane,
            eps,
            emit_triangles,
            _pad2,
            _pad3
        ]
    );
    check_struct!(&all["trace_rays"], TraceParams, [count, _pad0, _pad1, _pad2]);
    check_struct!(&all["store"], PlaceParams, [count, base, _pad0, _pad1]);
    check_struct!(&all["reweight"], ReweightParams, [power, count, snapshot, _pad1, _pad2]);
    check_struct!(&all["build_grid"], GridParams, [count, mask, inv_cell, blocks]);
    check_struct!(
        &all["gather"],
        GatherParams,
        [
            count,
            mask,
            inv_cell,
            radius,
            inv_area,
            cos_normal,
            accumulate,
            segments,
            base,
            first_segment,
            ranked,
            _pad2
        ]
    );
    check_struct!(
        &all["shade_direct"],
        ShadeParams,
        [
            origin, step_x, step_y, dir0, light_pos, intensity, width, height, tex_w, tex_h, eps, _pad0,
            _pad1, _pad2
        ]
    );
}

/// An empty buffer is given `MIN_STORAGE_BYTES` so it binds where the shader wants one element:
/// every struct the shaders take in arrays must fit.
#[test]
fn empty_buffers_hold_one_element_of_every_shared_struct() {
    use gpu_reflect::gpu::context::MIN_STORAGE_BYTES;
    let all: std::collections::HashMap<_, _> =
        shaders::all().into_iter().map(|(n, s)| (n, parse(n, &s))).collect();
    for (name, module) in &all {
        for (_, ty) in module.types.iter() {
            if let naga::TypeInner::Struct { span, .. } = &ty.inner {
                assert!(
                    *span as u64 <= MIN_STORAGE_BYTES,
                    "{name}.wgsl: struct {:?} is {span} bytes, more than MIN_STORAGE_BYTES ({MIN_STORAGE_BYTES})",
                    ty.name
                );
            }
        }
    }
}

/// The value of the WGSL `const` `name` in `module`, as f64.
fn wgsl_const(module: &naga::Module, name: &str) -> f64 {
    for (_, c) in module.constants.iter() {
        if c.name.as_deref() == Some(name) {
            return match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::F32(v)) => v as f64,
                naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
                naga::Expression::Literal(naga::Literal::I32(v)) => v as f64,
                ref e => panic!("const {name} is not a literal: {e:?}"),
            };
        }
    }
    panic!("const {name} not found in WGSL");
}

#[test]
fn host_constants_match_the_shaders() {
    use gpu_reflect::gpu::{grid, photons, WORKGROUP};
    let stages: std::collections::HashMap<_, _> =
        shaders::all().into_iter().map(|(n, s)| (n, parse(n, &s))).collect();
    let common = &stages["trace_photons"];
    for (name, host) in [
        ("MIN_PD", gpu_reflect::cpu::trace_photons::MIN_PD as f64),
        ("MIN_PS", gpu_reflect::cpu::trace_photons::MIN_PS as f64),
        ("EMIT_CONE", gpu_reflect::model::layout::EMIT_CONE as f64),
        ("EMIT_DISC", gpu_reflect::model::layout::EMIT_DISC as f64),
        ("EMIT_SURFACE", gpu_reflect::model::layout::EMIT_SURFACE as f64),
        ("LINK_SPECULAR", LINK_SPECULAR as f64),
        ("NONE", NONE as f64),
        ("BVH_LEAF", BVH_LEAF as f64),
        ("REGISTER_STACK", gpu_reflect::cpu::trace_rays::REGISTER_STACK as f64),
        ("STACK_SIZE", gpu_reflect::cpu::trace_rays::STACK_SIZE as f64),
        ("NODE_SHIFT", gpu_reflect::gpu::scene::NODE_SHIFT as f64),
        ("TRI_SHIFT", gpu_reflect::gpu::scene::TRI_SHIFT as f64),
        ("SHADING_SHIFT", gpu_reflect::gpu::scene::SHADING_SHIFT as f64),
    ] {
        assert_eq!(wgsl_const(common, name), host, "{name}: WGSL and host differ");
    }
    assert_eq!(wgsl_const(&stages["reweight"], "PHOTONS_PER_SUM"), photons::PHOTONS_PER_SUM as f64);
    assert_eq!(wgsl_const(&stages["gather"], "NOT_COUNTED"), NOT_COUNTED as f64);
    assert_eq!(wgsl_const(&stages["build_grid"], "BLOCK"), grid::SCAN_BLOCK as f64);
    assert_eq!(wgsl_const(&stages["build_grid"], "WG"), grid::GRID_WORKGROUP as f64);
    // Every entry point's workgroup size is the one its host dispatch divides by.
    for (name, module) in &stages {
        let want = if *name == "build_grid" { grid::GRID_WORKGROUP } else { WORKGROUP };
        for ep in &module.entry_points {
            assert_eq!(
                ep.workgroup_size,
                [want, 1, 1],
                "{name}.wgsl: entry point {} has workgroup size {:?}, the host dispatches by {want}",
                ep.name,
                ep.workgroup_size
            );
        }
    }
}

/// The scene bind group as `bvh.wgsl` declares it: its chunks, in binding order, as many of each
/// as `gpu::scene` uploads, then the grid.
#[test]
fn the_scene_chunks_are_the_hosts() {
    use gpu_reflect::gpu::scene::{NODE_CHUNKS, SCENE_BINDINGS, SHADING_CHUNKS, TRI_CHUNKS};
    let module = parse("trace_rays", &shaders::all()[0].1);
    let mut group1: Vec<(u32, String)> = module
        .global_variables
        .iter()
        .filter_map(|(_, g)| {
            g.binding.as_ref().filter(|b| b.group == 1).map(|b| (b.binding, g.name.clone().unwrap()))
        })
        .collect();
    group1.sort();
    let want: Vec<(u32, String)> = (0..NODE_CHUNKS)
        .map(|i| format!("bvh_nodes{i}"))
        .chain((0..TRI_CHUNKS).map(|i| format!("bvh_tris{i}")))
        .chain((0..SHADING_CHUNKS).map(|i| format!("tri_shading{i}")))
        .chain(["bvh_grid".to_string()])
        .enumerate()
        .map(|(b, n)| (b as u32, n))
        .collect();
    assert_eq!(want.len(), SCENE_BINDINGS);
    assert_eq!(group1, want);
}
