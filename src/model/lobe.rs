//! Which specular lobe a texel's parameters hold, and the one door every host caller goes
//! through: Ward's ([`super::ward`], the paper's and the demo's) or the coated GGX lobe
//! ([`super::ggx`], real paints and plastics). A texel carries its lobe in [`TexelParams`]'s
//! `lobe` and `ior` fields, so the shaders and their CPU twins pick the model per texel; a map
//! set holds one (`maps.json`).

pub use super::frame::LobeGeometry;
use super::layout::TexelParams;
use super::{ggx, ward};
use glam::Vec3;

/// `TexelParams::lobe` of a Ward texel.
pub const LOBE_WARD: u32 = 0;
/// `TexelParams::lobe` of a coated (GGX) texel.
pub const LOBE_GGX: u32 = 1;

/// A specular lobe model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lobe {
    /// Isotropic Ward (capture-format.md, Reflectance model).
    Ward,
    /// A dielectric coat of index `ior` over a diffuse base: GGX, Smith, Fresnel.
    Ggx {
        /// The coat's refractive index.
        ior: f32,
    },
}

impl Lobe {
    /// The lobe texel `p` holds.
    pub fn of(p: &TexelParams) -> Lobe {
        if p.lobe == LOBE_GGX {
            Lobe::Ggx { ior: p.ior }
        } else {
            Lobe::Ward
        }
    }

    /// `p` holding this lobe (its parameters unchanged).
    pub fn stamp(self, p: &mut TexelParams) {
        (p.lobe, p.ior) = match self {
            Lobe::Ward => (LOBE_WARD, 0.0),
            Lobe::Ggx { ior } => (LOBE_GGX, ior),
        };
    }

    /// Its name in `maps.json` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Lobe::Ward => "ward",
            Lobe::Ggx { .. } => "ggx",
        }
    }

    /// The geometry of the ρs = 1 lobe for normal `n`, incident `wi`, outgoing `wo`.
    pub fn geometry(self, n: Vec3, wi: Vec3, wo: Vec3) -> LobeGeometry {
        match self {
            Lobe::Ward => ward::geometry(n, wi, wo),
            Lobe::Ggx { ior } => ggx::geometry(ior, n, wi, wo),
        }
    }

    /// The ρs = 1 lobe from its geometry and α.
    pub fn eval(self, g: &LobeGeometry, alpha: f32) -> f32 {
        match self {
            Lobe::Ward => ward::lobe(g, alpha),
            Lobe::Ggx { .. } => ggx::lobe(g, alpha),
        }
    }

    /// The ρs = 1 lobe at these directions.
    pub fn at(self, n: Vec3, wi: Vec3, wo: Vec3, alpha: f32) -> f32 {
        self.eval(&self.geometry(n, wi, wo), alpha)
    }

    /// What the diffuse base's ρd/π is multiplied by for light from `wi` leaving toward `wo`
    /// under a lobe of strength `rho_s`: 1 for Ward, what the coat lets through in and out for
    /// the coated lobe ([`ggx::coat_transmission`]).
    pub fn base_weight(self, rho_s: f32, n: Vec3, wi: Vec3, wo: Vec3) -> f32 {
        match self {
            Lobe::Ward => 1.0,
            Lobe::Ggx { ior } => {
                ggx::coat_transmission(ior, rho_s, n.dot(wi)) * ggx::coat_transmission(ior, rho_s, n.dot(wo))
            }
        }
    }

    /// The same for indirect irradiance (gathered without its directions) leaving toward `wo`:
    /// the coat's mean transmission in ([`ggx::mean_coat_transmission`]).
    pub fn indirect_weight(self, rho_s: f32, n: Vec3, wo: Vec3) -> f32 {
        match self {
            Lobe::Ward => 1.0,
            Lobe::Ggx { ior } => {
                ggx::mean_coat_transmission(ior, rho_s) * ggx::coat_transmission(ior, rho_s, n.dot(wo))
            }
        }
    }

    /// The full BRDF per RGB channel of texel `p` (which holds this lobe).
    pub fn brdf(self, p: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
        if n.dot(wi) <= 0.0 || n.dot(wo) <= 0.0 {
            return Vec3::ZERO;
        }
        Vec3::from(p.rho_d) / std::f32::consts::PI * self.base_weight(p.rho_s, n, wi, wo)
            + Vec3::splat(p.rho_s * self.at(n, wi, wo, p.alpha))
    }
}

/// The full BRDF of texel `p` under the lobe it holds.
pub fn brdf(p: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    Lobe::of(p).brdf(p, n, wi, wo)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The README's worked value of the coated lobe (section "The maps' reflectance models").
    #[test]
    fn the_readmes_worked_value() {
        let c = 30f32.to_radians();
        let (wi, wo) = (Vec3::new(c.sin(), 0.0, c.cos()), Vec3::new(-c.sin(), 0.0, c.cos()));
        let mut p = TexelParams { rho_d: [0.5, 0.4, 0.3], rho_s: 1.0, alpha: 0.1, ..Default::default() };
        Lobe::Ggx { ior: 1.5 }.stamp(&mut p);
        let f = brdf(&p, Vec3::Z, wi, wo);
        for (got, want) in f.to_array().into_iter().zip([0.59849, 0.56676, 0.53503]) {
            assert!((got - want).abs() < 2e-5, "{f} against the README's (0.59849, 0.56676, 0.53503)");
        }
        // And the CPU twin of the shaders agrees.
        let twin = crate::cpu::common::brdf(&p, Vec3::Z, wi, wo);
        assert!((twin - f).abs().max_element() < 1e-5, "{twin} vs {f}");
    }
}
