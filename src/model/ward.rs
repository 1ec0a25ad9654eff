//! The isotropic Ward model, written once for the host: the specular lobe and its α-free
//! factors, the half-vector sampling the photon tracer uses, and its pdf.
//!
//! ```text
//! f(ωi, ωo) = ρd/π + ρs · exp(−tan²θh / α²) / (4π α² √(cos θi cos θo))
//! ```
//!
//! The shaders carry their own copy (`shaders/common.wgsl`, `shaders/trace_photons.wgsl`); the
//! CPU mirrors in `src/cpu/` call this module, and tests tie all of them to each other and to the
//! formula. The independent path tracer of the synthetic captures (`src/truth/pathtrace.rs`) keeps its
//! own, on purpose: ground truth must not come from the estimator's code.

use glam::Vec3;
use std::f32::consts::PI;

pub use super::frame::{basis, LobeGeometry};

/// The lobe's geometry for normal `n`, incident `wi` and outgoing `wo` (both pointing away from
/// the surface).
pub fn geometry(n: Vec3, wi: Vec3, wo: Vec3) -> LobeGeometry {
    let h = (wi + wo).normalize_or_zero();
    let c = n.dot(h).max(1e-6);
    let (ci, co) = (n.dot(wi), n.dot(wo));
    let k = if ci > 0.0 && co > 0.0 { 1.0 / (4.0 * PI * (ci * co).sqrt()) } else { 0.0 };
    LobeGeometry { tan2: (1.0 - c * c).max(0.0) / (c * c), k, ..Default::default() }
}

/// The ρs = 1 lobe from its geometry and α.
pub fn lobe(g: &LobeGeometry, alpha: f32) -> f32 {
    if g.k == 0.0 {
        return 0.0;
    }
    // By 1/α²: a loop over many observations at one α hoists it (no division per term).
    let inv_a2 = 1.0 / (alpha * alpha);
    g.k * (-g.tan2 * inv_a2).exp() * inv_a2
}

/// The specular part of one observation for ρs = 1: the lobe times the direct irradiance plus
/// the indirect radiance already through the lobe. The forward model is ρs times this.
pub fn specular_basis(g: &LobeGeometry, alpha: f32, e_direct: Vec3, s_indirect: Vec3) -> Vec3 {
    lobe(g, alpha) * e_direct + s_indirect
}

/// A half vector around `n` distributed as the Ward lobe of roughness `alpha`, from two uniform
/// numbers (`sample_ward_h` in `trace_photons.wgsl`): tan²θh = −α² ln(1 − u1), φ = 2π u2.
pub fn sample_half(n: Vec3, alpha: f32, u1: f32, u2: f32) -> Vec3 {
    let tan2 = -alpha * alpha * (1.0 - u1).ln();
    let cos_h = 1.0 / (1.0 + tan2).sqrt();
    let sin_h = tan2.sqrt() * cos_h;
    let phi = 2.0 * PI * u2;
    basis(n) * Vec3::new(sin_h * phi.cos(), sin_h * phi.sin(), cos_h)
}

/// Density of [`sample_half`] per steradian of half vectors at cos θh = `cos_h`:
/// exp(−tan²θh / α²) / (π α² cos³θh).
pub fn half_pdf(cos_h: f32, alpha: f32) -> f32 {
    if cos_h <= 0.0 {
        return 0.0;
    }
    let c2 = cos_h * cos_h;
    let tan2 = (1.0 - c2) / c2;
    (-tan2 / (alpha * alpha)).exp() / (PI * alpha * alpha * c2 * cos_h)
}

/// Density per steradian of the direction `wi` reflected about a [`sample_half`] half vector
/// from `wo`: the half-vector density over the Jacobian 4 |ωo·h|. (Half vectors lie around `n`;
/// a `wi` whose bisector with `wo` points below it came from the opposite half vector.)
pub fn reflected_pdf(n: Vec3, wo: Vec3, wi: Vec3, alpha: f32) -> f32 {
    let mut h = (wi + wo).normalize_or_zero();
    if n.dot(h) < 0.0 {
        h = -h;
    }
    let oh = wo.dot(h).abs();
    if oh <= 0.0 {
        return 0.0;
    }
    half_pdf(n.dot(h), alpha) / (4.0 * oh)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form of the lobe, written out from the formula above.
    fn formula(n: Vec3, wi: Vec3, wo: Vec3, alpha: f32) -> f32 {
        let h = (wi + wo).normalize();
        let th = n.dot(h).acos();
        (-(th.tan() / alpha).powi(2)).exp() / (4.0 * PI * alpha * alpha * (n.dot(wi) * n.dot(wo)).sqrt())
    }

    #[test]
    fn lobe_is_the_formula() {
        let n = Vec3::Z;
        for (wi, wo, a) in [
            (Vec3::new(0.3, 0.1, 1.0), Vec3::new(-0.2, 0.0, 1.0), 0.1),
            (Vec3::new(0.6, -0.4, 0.5), Vec3::new(-0.5, 0.3, 0.8), 0.3),
            (Vec3::new(0.0, 0.9, 0.2), Vec3::new(0.1, -0.8, 0.4), 0.05),
        ] {
            let (wi, wo) = (wi.normalize(), wo.normalize());
            let got = lobe(&geometry(n, wi, wo), a);
            let want = formula(n, wi, wo, a);
            assert!((got - want).abs() <= 1e-4 * want.max(1e-6), "{got} vs {want}");
        }
        // Below the horizon on either side there is no lobe.
        assert_eq!(lobe(&geometry(n, Vec3::new(0.0, 0.6, -0.8), Vec3::Z), 0.2), 0.0);
    }

    #[test]
    fn half_pdf_integrates_to_one() {
        for alpha in [0.05f32, 0.15, 0.4] {
            let total = crate::model::frame::hemisphere_integral(|c| half_pdf(c, alpha), 200_000);
            assert!((total - 1.0).abs() < 2e-3, "α = {alpha}: ∫ pdf = {total}");
        }
    }
}
