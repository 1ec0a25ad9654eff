//! Mirror of `shaders/shade_direct.wgsl`: camera rays with exact direct light.

use super::common::ward;
use super::trace_rays::texel_of;
use crate::bvh::Bvh;
use crate::layout::{GatherQuery, ShadeParams, TexelParams, NONE};
use glam::Vec3;

/// Direct radiance and gather query of every pixel.
pub fn shade_direct(bvh: &Bvh, params: &[TexelParams], c: &ShadeParams) -> (Vec<[f32; 4]>, Vec<GatherQuery>) {
    let v3 = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    let n = (c.width * c.height) as usize;
    let (mut direct, mut queries) =
        (vec![[0.0; 4]; n], vec![GatherQuery { texel: NONE, ..Default::default() }; n]);
    for i in 0..n {
        let (px, py) = ((i as u32 % c.width) as f32, (i as u32 / c.width) as f32);
        let x = 2.0 * (px + 0.5) / c.width as f32 - 1.0;
        let y = 1.0 - 2.0 * (py + 0.5) / c.height as f32;
        let d = (x * v3(c.right) + y * v3(c.up) + v3(c.forward)).normalize();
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
        let to_light = v3(c.light_pos) - s.pos;
        let dist = to_light.length();
        let wl = to_light / dist;
        if s.geo_normal.dot(wl) > 0.0
            && s.normal.dot(wl) > 0.0
            && !bvh.trace_any(s.pos + s.geo_normal * c.eps, wl, dist * (1.0 - 1e-5) - c.eps)
        {
            let e = v3(c.intensity) * s.normal.dot(wl) / (dist * dist);
            direct[i] = (ward(&params[texel as usize], s.normal, wl, wo) * e).extend(0.0).into();
        }
    }
    (direct, queries)
}
