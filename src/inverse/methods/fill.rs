//! Interpolation of the parameters a texel could not measure, along its chart's rows and
//! columns (the paper's interpolation) or from its chart's median.

use super::{Status, MAX_ALPHA};
use crate::model::layout::TexelParams;
use crate::model::maps::{ParamMaps, MIN_ALPHA};
use crate::scene::Scene;
use rayon::prelude::*;

/// Which parameters [`fill`] interpolates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fill {
    /// ρd (texels without a diffuse measurement).
    Diffuse,
    /// ρs and α (texels without a specular measurement).
    Specular,
}

/// Fills the texels where `known` is false (and a triangle covers them) from the nearest known
/// texels of the same chart along their row and their column. ρs and α are interpolated
/// linearly between the two sides of each line (the paper interpolates along rows), row and
/// column weighted by inverse distance. ρd takes the nearest known texel of the four directions
/// (the mean of those at the same distance): an unobserved texel is mostly one at a chart's edge
/// whose neighbour inward is measured, and a linear blend along the edge would mix materials.
/// Texels with no known texel in either line take the median of their chart's known texels,
/// else of all known texels — each only with enough of them (1% of the covered texels, at least
/// 16) — else ρs = 0 (ρd = 0) and α = 0.15.
pub fn fill(scene: &Scene, maps: &mut ParamMaps, known: &[bool], what: Fill) {
    let (w, h) = (maps.width as usize, maps.height as usize);
    let covered = |i: usize| scene.atlas.texels[i].is_some();
    let get = |p: &TexelParams| -> [f32; 3] {
        match what {
            Fill::Diffuse => p.rho_d,
            Fill::Specular => [p.rho_s, p.alpha.ln(), 0.0],
        }
    };
    let src = maps.texels.clone();
    let spacing = texel_spacing(scene);
    // Neighbouring texels of one chart: close on the surface and facing alike.
    let joined = |a: usize, b: usize| match (scene.atlas.texels[a], scene.atlas.texels[b]) {
        (Some(p), Some(q)) => p.pos.distance(q.pos) <= 4.0 * spacing && p.normal.dot(q.normal) >= 0.5,
        _ => false,
    };
    // Nearest known texel walking from (x, y) by (dx, dy) without leaving the chart.
    let walk = |x: usize, y: usize, dx: i64, dy: i64| -> Option<(usize, f32)> {
        let (mut cx, mut cy, mut steps) = (x as i64, y as i64, 0usize);
        let mut prev = y * w + x;
        loop {
            cx += dx;
            cy += dy;
            steps += 1;
            if cx < 0 || cy < 0 || cx >= w as i64 || cy >= h as i64 {
                return None;
            }
            let i = cy as usize * w + cx as usize;
            if !covered(i) || !joined(prev, i) {
                return None;
            }
            if known[i] {
                return Some((i, steps as f32));
            }
            prev = i;
        }
    };
    let line = |x: usize, y: usize, dx: i64, dy: i64| -> Option<([f32; 3], f32)> {
        let a = walk(x, y, -dx, -dy);
        let b = walk(x, y, dx, dy);
        let v = |i: usize| get(&src[i]);
        match (a, b) {
            (Some((i, da)), Some((j, db))) => {
                let t = da / (da + db);
                let (va, vb) = (v(i), v(j));
                Some(([0, 1, 2].map(|c| va[c] + (vb[c] - va[c]) * t), da.min(db)))
            }
            (Some((i, d)), None) | (None, Some((i, d))) => Some((v(i), d)),
            (None, None) => None,
        }
    };
    // A median of a handful of texels is no estimate: below this many, unmeasured texels get no
    // specular lobe (and no ρd) rather than a few texels' noise.
    let enough = (scene.atlas.covered() / 100).max(16);
    let median_of = |mut vals: Vec<[f32; 3]>| -> Option<[f32; 3]> {
        (vals.len() >= enough).then(|| {
            [0, 1, 2].map(|c| {
                vals.sort_by(|a, b| a[c].total_cmp(&b[c]));
                vals[vals.len() / 2][c]
            })
        })
    };
    let default = match what {
        Fill::Specular => [0.0, 0.15f32.ln(), 0.0],
        Fill::Diffuse => [0.0; 3],
    };
    let global =
        median_of((0..w * h).filter(|&i| known[i]).map(|i| get(&src[i])).collect()).unwrap_or(default);
    // Charts: connected texels (4-neighbours joined on the surface); each falls back to its own
    // median before the global one.
    let mut chart = vec![u32::MAX; w * h];
    let mut chart_median: Vec<[f32; 3]> = Vec::new();
    for seed in 0..w * h {
        if chart[seed] != u32::MAX || !covered(seed) {
            continue;
        }
        let id = chart_median.len() as u32;
        let (mut stack, mut vals) = (vec![seed], Vec::new());
        chart[seed] = id;
        while let Some(i) = stack.pop() {
            if known[i] {
                vals.push(get(&src[i]));
            }
            let (x, y) = (i % w, i / w);
            let mut nb = Vec::with_capacity(4);
            if x > 0 {
                nb.push(i - 1);
            }
            if x + 1 < w {
                nb.push(i + 1);
            }
            if y > 0 {
                nb.push(i - w);
            }
            if y + 1 < h {
                nb.push(i + w);
            }
            for j in nb {
                if chart[j] == u32::MAX && covered(j) && joined(i, j) {
                    chart[j] = id;
                    stack.push(j);
                }
            }
        }
        chart_median.push(median_of(vals).unwrap_or(global));
    }
    // ρd: the nearest known texel along the four directions (the mean of ties).
    let nearest = |x: usize, y: usize| -> Option<[f32; 3]> {
        let found: Vec<(usize, f32)> =
            [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().filter_map(|&(dx, dy)| walk(x, y, dx, dy)).collect();
        let d = found.iter().map(|f| f.1).fold(f32::INFINITY, f32::min);
        let near: Vec<[f32; 3]> = found.iter().filter(|f| f.1 <= d).map(|f| get(&src[f.0])).collect();
        (!near.is_empty())
            .then(|| [0, 1, 2].map(|c| near.iter().map(|v| v[c]).sum::<f32>() / near.len() as f32))
    };
    maps.texels.par_iter_mut().enumerate().for_each(|(i, p)| {
        if known[i] || !covered(i) {
            return;
        }
        let (x, y) = (i % w, i / w);
        let v = match what {
            Fill::Diffuse => nearest(x, y),
            Fill::Specular => match (line(x, y, 1, 0), line(x, y, 0, 1)) {
                (Some((a, da)), Some((b, db))) => {
                    let (wa, wb) = (1.0 / da, 1.0 / db);
                    Some([0, 1, 2].map(|c| (a[c] * wa + b[c] * wb) / (wa + wb)))
                }
                (Some((a, _)), None) | (None, Some((a, _))) => Some(a),
                (None, None) => None,
            },
        }
        .unwrap_or(chart_median[chart[i] as usize]);
        match what {
            Fill::Diffuse => p.rho_d = v,
            Fill::Specular => {
                p.rho_s = v[0].max(0.0);
                p.alpha = v[1].exp().clamp(MIN_ALPHA, MAX_ALPHA);
            }
        }
    });
}

/// Median distance on the surface between horizontally adjacent covered texels.
fn texel_spacing(scene: &Scene) -> f32 {
    let w = scene.tex_w() as usize;
    let t = &scene.atlas.texels;
    let mut d: Vec<f32> = (0..t.len())
        .filter(|i| (i + 1) % w != 0)
        .filter_map(|i| match (t[i], t[i + 1]) {
            (Some(a), Some(b)) => Some(a.pos.distance(b.pos)),
            _ => None,
        })
        .collect();
    if d.is_empty() {
        return f32::MAX;
    }
    d.sort_by(f32::total_cmp);
    d[d.len() / 2]
}

/// Fills the parameters `what` of the texels whose status says they were not measured.
pub fn fill_unmeasured(scene: &Scene, maps: &mut ParamMaps, status: &[Status], what: Fill) {
    let known: Vec<bool> = status
        .iter()
        .map(|s| match what {
            Fill::Diffuse => matches!(s, Status::DiffuseOnly | Status::Full),
            Fill::Specular => *s == Status::Full,
        })
        .collect();
    fill(scene, maps, &known, what);
}
