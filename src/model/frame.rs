//! What the lobes share: the tangent frame every sampler uses and the direction-only factors of
//! a ρs = 1 lobe (Ward's and the coated one).

use glam::{Mat3, Vec2, Vec3};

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

fn pack_snorm(v: f32) -> u32 {
    ((v.clamp(-1.0, 1.0) * 32767.0).round() as i32 as u32) & 0xffff
}

fn unpack_snorm(v: u32) -> f32 {
    ((v & 0xffff) as u16 as i16 as f32 / 32767.0).max(-1.0)
}

/// Octahedral normal packing, as `oct_encode` in the shaders.
pub fn oct_encode(n: Vec3) -> u32 {
    let mut p = Vec2::new(n.x, n.y) / (n.x.abs() + n.y.abs() + n.z.abs());
    if n.z < 0.0 {
        let sign = Vec2::new(if p.x >= 0.0 { 1.0 } else { -1.0 }, if p.y >= 0.0 { 1.0 } else { -1.0 });
        p = (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * sign;
    }
    pack_snorm(p.x) | (pack_snorm(p.y) << 16)
}

/// Inverse of [`oct_encode`].
pub fn oct_decode(e: u32) -> Vec3 {
    let p = Vec2::new(unpack_snorm(e), unpack_snorm(e >> 16));
    let mut n = Vec3::new(p.x, p.y, 1.0 - p.x.abs() - p.y.abs());
    let t = (-n.z).max(0.0);
    n.x += if n.x >= 0.0 { -t } else { t };
    n.y += if n.y >= 0.0 { -t } else { t };
    n.normalize()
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
