//! The coated lobe, written once for the host: a dielectric coat of index η over a diffuse base,
//! as most paints, plastics and varnishes are.
//!
//! ```text
//! f(ωi, ωo) = ρd/π · T(θi) T(θo)
//!           + ρs · F(ωi·h) D(θh) G1(θi) G1(θo) / (4 cos θi cos θo)
//! D(θh)   = α² / (π cos⁴θh (α² + tan²θh)²)          GGX (Trowbridge–Reitz)
//! G1(θ)   = 2 / (1 + √(1 + α² tan²θ))               Smith, separable
//! T(θ)    = (1 − ρs F(cos θ)) / (1 − ρs F(1))        what the coat lets through, 1 head-on
//! ```
//!
//! with F the unpolarised Fresnel reflectance of a smooth dielectric of index η seen from air.
//! ρs (0–1) is the coat's strength: it reflects ρs F and lets the rest through, so ρs = 1 is a
//! clear coat and ρs = 0 leaves a Lambertian base. ρd is the base's albedo seen head-on, so a
//! Ward ρd and a coated ρd mean the same thing where light falls and leaves along the normal. α is GGX's α (glTF's
//! roughness squared).
//!
//! Indirect light reaches the base through the coat's mean transmission [`mean_transmission`]
//! (its cosine-weighted average over the hemisphere) instead of T(θi) per photon: the photon
//! maps' irradiance is gathered once for both models.
//!
//! The shaders carry their own copy (`shaders/common.wgsl`); the CPU mirrors in `src/cpu/` call
//! this module through `model::lobe`, and the independent path tracer of the synthetic
//! captures keeps its own (`src/truth/pathtrace.rs`).

use super::frame::LobeGeometry;
use glam::Vec3;
use std::f32::consts::PI;

/// The coat's index when a capture says nothing: most paints, plastics and varnishes lie
/// within 1.45–1.6 (F0 = 0.034–0.053).
pub const DEFAULT_IOR: f32 = 1.5;

/// Unpolarised Fresnel reflectance of a smooth dielectric of index `ior` seen from air at
/// cos θ = `c`.
pub fn fresnel(ior: f32, c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    let s2 = (1.0 - c * c) / (ior * ior);
    let ct = (1.0 - s2).max(0.0).sqrt();
    let rs = (c - ior * ct) / (c + ior * ct);
    let rp = (ior * c - ct) / (ior * c + ct);
    0.5 * (rs * rs + rp * rp)
}

/// The coat's transmission at cos θ = `c`, relative to head-on: (1 − F(c)) / (1 − F(1)).
pub fn transmission(ior: f32, c: f32) -> f32 {
    (1.0 - fresnel(ior, c)) / (1.0 - fresnel(ior, 1.0))
}

/// What a coat of strength ρs (at most 1) lets through at cos θ = `c`, relative to head-on:
/// (1 − ρs F(c)) / (1 − ρs F(1)). A coat that reflects ρs F transmits the rest; ρs = 0 is no
/// coat (Lambert's base), ρs = 1 a clear coat ([`transmission`]).
pub fn coat_transmission(ior: f32, rho_s: f32, c: f32) -> f32 {
    let k = rho_s.clamp(0.0, 1.0);
    (1.0 - k * fresnel(ior, c)) / (1.0 - k * fresnel(ior, 1.0))
}

/// The same for diffusely arriving light, whose cosine-weighted mean Fresnel reflectance is
/// 1 − [`mean_transmission`] (1 − F(1)).
pub fn mean_coat_transmission(ior: f32, rho_s: f32) -> f32 {
    let k = rho_s.clamp(0.0, 1.0);
    let f0 = fresnel(ior, 1.0);
    let mean_f = 1.0 - mean_transmission(ior) * (1.0 - f0);
    (1.0 - k * mean_f) / (1.0 - k * f0)
}

/// The cosine-weighted mean of [`transmission`] over the hemisphere, ∫ T(θ) 2 cos θ sin θ dθ:
/// the share of diffusely arriving light the base receives (0.95 at η = 1.5).
pub fn mean_transmission(ior: f32) -> f32 {
    // The fits ask once per observation, nearly always for one index: the last answer is
    // kept, its index and value in one atomic word.
    use std::sync::atomic::{AtomicU64, Ordering};
    static LAST: AtomicU64 = AtomicU64::new(0);
    let last = LAST.load(Ordering::Relaxed);
    if last >> 32 == ior.to_bits() as u64 && last != 0 {
        return f32::from_bits(last as u32);
    }
    let t = integrate_transmission(ior);
    LAST.store(((ior.to_bits() as u64) << 32) | t.to_bits() as u64, Ordering::Relaxed);
    t
}

fn integrate_transmission(ior: f32) -> f32 {
    // ∫₀¹ T(c) 2c dc by the midpoint rule: T is smooth, 64 steps hold it to 1e-4.
    const STEPS: usize = 64;
    (0..STEPS)
        .map(|i| {
            let c = (i as f32 + 0.5) / STEPS as f32;
            transmission(ior, c) * 2.0 * c
        })
        .sum::<f32>()
        / STEPS as f32
}

/// The lobe's geometry for normal `n`, incident `wi` and outgoing `wo`: tan²θh, the factor
/// F(ωi·h) / (4 cos θi cos θo), and tan²θi, tan²θo for the shadowing; `k = 0` where either
/// cosine is not positive (no lobe).
pub fn geometry(ior: f32, n: Vec3, wi: Vec3, wo: Vec3) -> LobeGeometry {
    let (ci, co) = (n.dot(wi), n.dot(wo));
    if ci <= 0.0 || co <= 0.0 {
        return LobeGeometry::default();
    }
    let h = (wi + wo).normalize_or_zero();
    let ch = n.dot(h).max(1e-6);
    let tan2 = |c: f32| (1.0 - c * c).max(0.0) / (c * c);
    LobeGeometry {
        tan2: tan2(ch),
        k: fresnel(ior, wi.dot(h)) / (4.0 * ci * co),
        ti2: tan2(ci),
        to2: tan2(co),
    }
}

/// GGX's distribution of normals at tan²θh = `tan2` (per steradian of half vectors, over the
/// projected area: ∫ D cos θh dω = 1).
pub fn distribution(tan2: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let c2 = 1.0 / (1.0 + tan2);
    let t = a2 + tan2;
    a2 / (PI * c2 * c2 * t * t)
}

/// Smith's shadowing of one direction at tan²θ = `tan2`.
pub fn shadowing(tan2: f32, alpha: f32) -> f32 {
    2.0 / (1.0 + (1.0 + alpha * alpha * tan2).sqrt())
}

/// The ρs = 1 lobe from its geometry and α.
pub fn lobe(g: &LobeGeometry, alpha: f32) -> f32 {
    if g.k == 0.0 {
        return 0.0;
    }
    g.k * distribution(g.tan2, alpha) * shadowing(g.ti2, alpha) * shadowing(g.to2, alpha)
}

/// A half vector around `n` distributed as D cos θh, from two uniform numbers
/// (`sample_ggx_h` in common.wgsl): tan²θh = α² u1 / (1 − u1), φ = 2π u2.
pub fn sample_half(n: Vec3, alpha: f32, u1: f32, u2: f32) -> Vec3 {
    let tan2 = alpha * alpha * u1 / (1.0 - u1).max(1e-7);
    let cos_h = 1.0 / (1.0 + tan2).sqrt();
    let sin_h = tan2.sqrt() * cos_h;
    let phi = 2.0 * PI * u2;
    super::frame::basis(n) * Vec3::new(sin_h * phi.cos(), sin_h * phi.sin(), cos_h)
}

/// Density of [`sample_half`] per steradian of half vectors at cos θh = `cos_h`: D cos θh.
pub fn half_pdf(cos_h: f32, alpha: f32) -> f32 {
    if cos_h <= 0.0 {
        return 0.0;
    }
    let c2 = cos_h * cos_h;
    distribution((1.0 - c2) / c2, alpha) * cos_h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coated specular term written out from the textbook form: F D G / (4 cos θi cos θo)
    /// with D = α² / (π (cos²θh (α² − 1) + 1)²) and G1 = 2 cos θ / (cos θ + √(α² + (1 − α²) cos²θ)).
    fn textbook(ior: f32, n: Vec3, wi: Vec3, wo: Vec3, alpha: f32) -> f32 {
        let h = (wi + wo).normalize();
        let a2 = alpha * alpha;
        let ch = n.dot(h);
        let d = a2 / (PI * (ch * ch * (a2 - 1.0) + 1.0).powi(2));
        let g1 = |c: f32| 2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt());
        let (ci, co) = (n.dot(wi), n.dot(wo));
        fresnel(ior, wi.dot(h)) * d * g1(ci) * g1(co) / (4.0 * ci * co)
    }

    #[test]
    fn lobe_is_the_textbook_formula() {
        let n = Vec3::Z;
        for (wi, wo, a) in [
            (Vec3::new(0.3, 0.1, 1.0), Vec3::new(-0.2, 0.0, 1.0), 0.1),
            (Vec3::new(0.6, -0.4, 0.5), Vec3::new(-0.5, 0.3, 0.8), 0.3),
            (Vec3::new(0.0, 0.9, 0.2), Vec3::new(0.1, -0.8, 0.4), 0.05),
            (Vec3::new(0.9, 0.0, 0.1), Vec3::new(-0.9, 0.0, 0.12), 0.2),
        ] {
            let (wi, wo) = (wi.normalize(), wo.normalize());
            let got = lobe(&geometry(1.5, n, wi, wo), a);
            let want = textbook(1.5, n, wi, wo, a);
            assert!((got - want).abs() <= 2e-4 * want.max(1e-6), "{got} vs {want}");
        }
        assert_eq!(lobe(&geometry(1.5, n, Vec3::new(0.0, 0.6, -0.8), Vec3::Z), 0.2), 0.0);
    }

    #[test]
    fn fresnel_is_f0_head_on_and_one_at_grazing() {
        let f0 = ((1.5f32 - 1.0) / (1.5 + 1.0)).powi(2);
        assert!((fresnel(1.5, 1.0) - f0).abs() < 1e-6);
        assert!((fresnel(1.5, 0.0) - 1.0).abs() < 1e-6);
        assert!((transmission(1.5, 1.0) - 1.0).abs() < 1e-6);
        let t = mean_transmission(1.5);
        assert!(t > 0.9 && t < 1.0, "mean transmission {t}");
        // The kept answer follows the index asked for.
        for ior in [1.7f32, 1.5, 1.7, 1.33] {
            assert_eq!(mean_transmission(ior), integrate_transmission(ior));
        }
        assert!(mean_transmission(1.7) < t);
    }

    #[test]
    fn half_pdf_integrates_to_one() {
        for alpha in [0.05f32, 0.15, 0.4] {
            // GGX's tail is long: finer steps than Ward's.
            let total = crate::model::frame::hemisphere_integral(|c| half_pdf(c, alpha), 400_000);
            assert!((total - 1.0).abs() < 3e-3, "α = {alpha}: ∫ pdf = {total}");
        }
    }

    /// White furnace: a clear coat (ρs = 1, no base) reflects at most all the light, and nearly
    /// all of it at low roughness and grazing view (Fresnel), never more.
    #[test]
    fn clear_coat_conserves_energy() {
        let n = Vec3::Z;
        for alpha in [0.05f32, 0.2, 0.5] {
            for theta_o in [0.0f32, 0.8, 1.3] {
                let wo = Vec3::new(theta_o.sin(), 0.0, theta_o.cos());
                // ∫ f cos θi dωi by a midpoint grid over the hemisphere.
                let (nt, np) = (1500, 300);
                let mut sum = 0.0f64;
                for i in 0..nt {
                    let t = (i as f32 + 0.5) / nt as f32 * std::f32::consts::FRAC_PI_2;
                    for j in 0..np {
                        let p = (j as f32 + 0.5) / np as f32 * 2.0 * PI;
                        let wi = Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
                        let f = lobe(&geometry(1.5, n, wi, wo), alpha);
                        sum += (f * t.cos() * t.sin()) as f64;
                    }
                }
                let albedo = sum
                    * (std::f64::consts::FRAC_PI_2 / nt as f64)
                    * (2.0 * std::f64::consts::PI / np as f64);
                let f_o = fresnel(1.5, theta_o.cos()) as f64;
                assert!(albedo <= 1.0, "α {alpha}, θo {theta_o}: albedo {albedo}");
                // Near-specular: the coat reflects about its Fresnel reflectance (less the
                // shadowing's loss at roughness).
                if alpha <= 0.05 {
                    assert!(
                        (albedo - f_o).abs() < 0.1 * f_o + 0.01,
                        "α {alpha}, θo {theta_o}: {albedo} vs F {f_o}"
                    );
                }
            }
        }
    }
}
