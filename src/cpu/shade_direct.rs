//! Mirror of `shaders/shade_direct.wgsl`: camera rays with exact direct light.

use super::common::{brdf, light_at};
use super::trace_rays::texel_of;
use crate::model::layout::{GatherQuery, ShadeParams, TexelParams, NONE};
use crate::scene::bvh::Bvh;
use glam::Vec3;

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
        if s.geo_normal.dot(wl) > 0.0
            && s.normal.dot(wl) > 0.0
            && !bvh.trace_any(s.pos + s.geo_normal * eps, wl, dist * (1.0 - 1e-5) - eps)
        {
            let e = e * s.normal.dot(wl);
            direct[i] = (brdf(&params[texel as usize], s.normal, wl, wo) * e).extend(0.0).into();
        }
    }
    (direct, queries)
}
