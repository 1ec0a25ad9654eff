//! What the lobes share: the tangent frame every sampler uses and the direction-only factors of
//! a ρs = 1 lobe (Ward's and the coated one).

use glam::{Mat3, Vec3};

/// An orthonormal basis with `n` as the third column (Duff et al. 2017): the tangent frame of
/// the lobe's sampling and of every other sampler (`basis` in common.wgsl).
pub fn basis(n: Vec3) -> Mat3 {
    let s = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    Mat3::from_cols(
        Vec3::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x),
        Vec3::new(b, s + n.y * n.y * a, -n.y),
        n,
    )
}

/// The factors of the ρs = 1 lobe that depend on the directions only. Ward uses `tan2` and `k`
/// (1 / (4π √(cos θi cos θo))); the coated lobe all four (`k` = F(ωi·h) / (4 cos θi cos θo)).
/// `k = 0` where either cosine is not positive (no lobe).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LobeGeometry {
    /// tan²θh (θh between the normal and the half vector).
    pub tan2: f32,
    /// The lobe's direction-only scale.
    pub k: f32,
    /// tan²θi (the coated lobe's shadowing).
    pub ti2: f32,
    /// tan²θo.
    pub to2: f32,
}

/// ∫ pdf dω over the hemisphere of a half-vector density given by cos θh, ∫₀^{π/2} pdf(cos θ)
/// 2π sin θ dθ by the midpoint rule in `steps` (the samplers' tests).
#[cfg(test)]
pub(crate) fn hemisphere_integral(pdf: impl Fn(f32) -> f32, steps: usize) -> f64 {
    let dt = std::f64::consts::FRAC_PI_2 / steps as f64;
    (0..steps)
        .map(|i| {
            let t = (i as f64 + 0.5) * dt;
            pdf(t.cos() as f32) as f64 * 2.0 * std::f64::consts::PI * t.sin() * dt
        })
        .sum()
}
