//! Errors of an estimate against truth maps: per map RMSE, MAE and median relative error, over a
//! chosen set of texels.

use crate::maps::ParamMaps;
use serde::Serialize;

/// Errors of one map.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct MapErrors {
    /// Root mean square error (over texels and channels).
    pub rmse: f64,
    /// Mean absolute error.
    pub mae: f64,
    /// Median of |estimate − truth| / truth over texels whose truth is > 0 (NaN if none).
    pub median_rel: f64,
}

/// Errors of the three maps over `texels` texels.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct ParamErrors {
    /// Texels compared.
    pub texels: usize,
    /// ρd (RGB).
    pub diffuse: MapErrors,
    /// ρs.
    pub specular: MapErrors,
    /// α.
    pub roughness: MapErrors,
}

fn errors(pairs: impl Iterator<Item = (f64, f64)>) -> MapErrors {
    let (mut n, mut s2, mut s1) = (0f64, 0f64, 0f64);
    let mut rel = Vec::new();
    for (e, t) in pairs {
        let d = e - t;
        n += 1.0;
        s2 += d * d;
        s1 += d.abs();
        if t > 0.0 {
            rel.push(d.abs() / t);
        }
    }
    rel.sort_by(f64::total_cmp);
    MapErrors {
        rmse: (s2 / n.max(1.0)).sqrt(),
        mae: s1 / n.max(1.0),
        median_rel: if rel.is_empty() { f64::NAN } else { rel[rel.len() / 2] },
    }
}

/// Errors of `est` against `truth` over the texels where `mask` holds.
pub fn param_errors(est: &ParamMaps, truth: &ParamMaps, mask: impl Fn(usize) -> bool) -> ParamErrors {
    let idx: Vec<usize> = (0..est.texels.len().min(truth.texels.len())).filter(|&i| mask(i)).collect();
    let diffuse = errors(idx.iter().flat_map(|&i| {
        (0..3).map(move |c| (est.texels[i].rho_d[c] as f64, truth.texels[i].rho_d[c] as f64))
    }));
    let specular = errors(idx.iter().map(|&i| (est.texels[i].rho_s as f64, truth.texels[i].rho_s as f64)));
    let roughness = errors(idx.iter().map(|&i| (est.texels[i].alpha as f64, truth.texels[i].alpha as f64)));
    ParamErrors { texels: idx.len(), diffuse, specular, roughness }
}
