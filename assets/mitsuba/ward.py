"""The isotropic Ward BSDF of gpu-reflect's capture format, as a Mitsuba 3 plugin.

    f(wi, wo) = rho_d / pi + rho_s * exp(-tan^2(theta_h) / alpha^2) / (4 pi alpha^2 sqrt(cos_i cos_o))

with theta_h the angle between the normal and h = normalize(wi + wo), and f = 0 where
cos_i <= 0 or cos_o <= 0 (surfaces are one-sided: the back absorbs). rho_d is RGB; rho_s and
alpha are one value per texel. The three parameters are textures (`diffuse`, `specular`,
`roughness`), read per texel as gpu-reflect reads them (nearest, no filtering).

Sampling: the diffuse lobe by the cosine, the specular lobe by Ward's half-vector sampling
(tan^2 theta_h = -alpha^2 ln u, phi = 2 pi v), chosen in proportion to rho_s and the mean rho_d.
"""

import drjit as dr
import mitsuba as mi

# gpu-reflect's smallest roughness (maps.rs MIN_ALPHA).
MIN_ALPHA = 0.01


class WardTexel(mi.BSDF):
    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        self.diffuse = props["diffuse"]
        self.specular = props["specular"]
        self.roughness = props["roughness"]
        diffuse = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
        glossy = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
        self.m_components = [diffuse, glossy]
        self.m_flags = diffuse | glossy

    def _params(self, si, active):
        rho_d = self.diffuse.eval(si, active)
        rho_s = self.specular.eval_1(si, active)
        alpha = dr.maximum(self.roughness.eval_1(si, active), MIN_ALPHA)
        return rho_d, rho_s, alpha

    def _specular_share(self, rho_d, rho_s):
        mean_d = (rho_d[0] + rho_d[1] + rho_d[2]) / 3.0
        return dr.select(rho_s + mean_d > 0, rho_s / (rho_s + mean_d), 0.0)

    def _eval_pdf(self, si, wo, active):
        rho_d, rho_s, alpha = self._params(si, active)
        cos_i = mi.Frame3f.cos_theta(si.wi)
        cos_o = mi.Frame3f.cos_theta(wo)
        valid = active & (cos_i > 0) & (cos_o > 0)
        h = dr.normalize(si.wi + wo)
        cos_h = dr.maximum(mi.Frame3f.cos_theta(h), 1e-7)
        tan2 = (1.0 - cos_h * cos_h) / (cos_h * cos_h)
        a2 = alpha * alpha
        lobe = dr.exp(-tan2 / a2)
        specular = rho_s * lobe / (4.0 * dr.pi * a2 * dr.sqrt(dr.maximum(cos_i * cos_o, 1e-12)))
        # Mitsuba's eval includes the cosine of the sampled direction.
        value = (rho_d * dr.inv_pi + specular) * cos_o
        p_spec = self._specular_share(rho_d, rho_s)
        pdf_h = lobe / (dr.pi * a2 * cos_h * cos_h * cos_h)
        pdf_spec = pdf_h / (4.0 * dr.maximum(dr.abs(dr.dot(wo, h)), 1e-7))
        pdf = (1.0 - p_spec) * cos_o * dr.inv_pi + p_spec * pdf_spec
        return dr.select(valid, value, 0.0), dr.select(valid, pdf, 0.0)

    def eval(self, ctx, si, wo, active=True):
        return self._eval_pdf(si, wo, active)[0]

    def pdf(self, ctx, si, wo, active=True):
        return self._eval_pdf(si, wo, active)[1]

    def eval_pdf(self, ctx, si, wo, active=True):
        return self._eval_pdf(si, wo, active)

    def sample(self, ctx, si, sample1, sample2, active=True):
        rho_d, rho_s, alpha = self._params(si, active)
        choose_specular = sample1 < self._specular_share(rho_d, rho_s)
        wo_diffuse = mi.warp.square_to_cosine_hemisphere(sample2)
        phi = 2.0 * dr.pi * sample2.y
        tan2 = -alpha * alpha * dr.log(dr.maximum(1.0 - sample2.x, 1e-12))
        cos_h = dr.rsqrt(1.0 + tan2)
        sin_h = dr.safe_sqrt(1.0 - cos_h * cos_h)
        h = mi.Vector3f(sin_h * dr.cos(phi), sin_h * dr.sin(phi), cos_h)
        wo_specular = 2.0 * dr.dot(si.wi, h) * h - si.wi
        wo = dr.select(choose_specular, wo_specular, wo_diffuse)
        value, pdf = self._eval_pdf(si, wo, active)
        bs = mi.BSDFSample3f()
        bs.wo = wo
        bs.pdf = pdf
        bs.eta = 1.0
        bs.sampled_type = dr.select(
            choose_specular,
            mi.UInt32(+mi.BSDFFlags.GlossyReflection),
            mi.UInt32(+mi.BSDFFlags.DiffuseReflection),
        )
        bs.sampled_component = dr.select(choose_specular, mi.UInt32(1), mi.UInt32(0))
        ok = active & (pdf > 0)
        return bs, dr.select(ok, value / dr.maximum(pdf, 1e-12), 0.0)

    def traverse(self, callback):
        callback.put_object("diffuse", self.diffuse, mi.ParamFlags.Differentiable)
        callback.put_object("specular", self.specular, mi.ParamFlags.Differentiable)
        callback.put_object("roughness", self.roughness, mi.ParamFlags.Differentiable)

    def parameters_changed(self, keys):
        pass

    def to_string(self):
        return "WardTexel[gpu-reflect capture-format Ward]"


def register():
    """Makes `<bsdf type="ward_texel">` known to Mitsuba (after mi.set_variant)."""
    mi.register_bsdf("ward_texel", lambda props: WardTexel(props))
