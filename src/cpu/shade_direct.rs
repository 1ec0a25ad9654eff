//! Mirror of `shaders/shade_direct.wgsl`: camera rays with exact direct light.

use super::common::{brdf, light_at, oct_decode};
use super::trace_rays::texel_of;
use crate::model::layout::{GatherQuery, ShadeParams, TexelParams, NONE};
use crate::scene::bvh::Bvh;
use glam::{Vec2, Vec3};

/// Direct radiance and gather query of every pixel.
pub fn shade_direct(bvh: &Bvh, params: &[TexelParams], c: &ShadeParams) -> (Vec<[f32; 4]>, Vec<GatherQuery>) {
    let v3 = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    let n = (c.width * c.height) as usize;
    let (mut direct, mut queries) =
        (vec![[0.0; 4]; n], vec![GatherQuery { texel: NONE, ..Default::default() }; n]);
    for i in 0..n {
        let (px, py) = ((i as u32 % c.width) as f32 + 0.5, (i as u32 / c.width) as f32 + 0.5);
        let d = (px * v3(c.step_x) + py * v3(c.step_y) + v3(c.dir0)).normalize();
        let o = v3(c.origin);
        let hit = bvh.trace_closest(o, d, 3.0e38);
        if hit.tri == NONE {
            continue;
        }
        let s = bvh.surface_at(o, d, &hit);
        if s.geo_normal.dot(d) >= 0.0 {
            continue;
        }
        let wo = -d;
        let texel = texel_of(s.uv, c.tex_w, c.tex_h);
        queries[i] = GatherQuery {
            pos: s.pos.into(),
            texel,
            normal: s.normal.into(),
            wo: wo.into(),
            ..Default::default()
        };
        let (wl, dist, e) = light_at(c.light_pos, v3(c.intensity), s.pos);
        let eps = c.eps + s.err;
        let p = &params[texel as usize];
        let n = shading_normal_at(params, s.uv, (c.tex_w, c.tex_h), s.normal);
        if s.geo_normal.dot(wl) > 0.0
            && n.dot(wl) > 0.0
            && !bvh.trace_any(s.pos + s.geo_normal * eps, wl, dist * (1.0 - 1e-5) - eps)
        {
            let e = e * n.dot(wl);
            direct[i] = (brdf(p, n, wl, wo) * e).extend(0.0).into();
        }
    }
    (direct, queries)
}

/// The normal a pixel at `uv` shades with (as `shading_normal_at` in shade_direct.wgsl): where
/// its nearest texel holds one, the normal map bilinear between the centres of the four texels
/// around `uv`, of those holding a normal within 25° of the nearest's; else the mesh's `n`.
pub fn shading_normal_at(params: &[TexelParams], uv: Vec2, (w, h): (u32, u32), n: Vec3) -> Vec3 {
    let near = params[texel_of(uv, w, h) as usize].normal;
    if near == 0 {
        return n;
    }
    let c = oct_decode(near);
    let f = Vec2::new(uv.x * w as f32 - 0.5, (1.0 - uv.y) * h as f32 - 0.5);
    let i0 = f.floor();
    let t = f - i0;
    let mut sum = Vec3::ZERO;
    for k in 0..4u32 {
        let (dx, dy) = (k & 1, k >> 1);
        let (x, y) = (i0.x as i32 + dx as i32, i0.y as i32 + dy as i32);
        if x < 0 || y < 0 || x >= w as i32 || y >= h as i32 {
            continue;
        }
        let e = params[y as usize * w as usize + x as usize].normal;
        if e == 0 {
            continue;
        }
        let m = oct_decode(e);
        if m.dot(c) < 0.9 {
            continue;
        }
        let wx = if dx == 1 { t.x } else { 1.0 - t.x };
        let wy = if dy == 1 { t.y } else { 1.0 - t.y };
        sum += wx * wy * m;
    }
    if sum.length_squared() <= 0.0 {
        c
    } else {
        sum.normalize()
    }
}
