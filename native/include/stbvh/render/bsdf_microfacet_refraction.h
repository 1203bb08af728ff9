#pragma once
/// \file GGX microfacet refraction (Walter et al. 2007 in Cycles 3.4's form, the refraction half of
/// the Glass BSDF and of Principled transmission): no Fresnel (Cycles splits glass into a
/// reflection closure weighted by F(N·I) and this one weighted by 1 - F), no 1/η² radiance scale
/// (as Cycles), so f(o→i) = η²·f(i→o) with η = index of wi's side / index of wo's side.
/// alpha² <= 1e-7 is a perfect refraction.

#include "stbvh/render/microfacet_ggx.h"

namespace stbvh::render {

/// GGX refraction lobe.
struct MicrofacetRefractionBsdf {
    float alpha = 0.0f;  ///< roughness²
    float eta = 1.5f;    ///< index of the far side (below) / index of wo's side

    bool singular() const { return alpha * alpha <= kSingularAlpha2; }

    BsdfEval eval(Vec3f wo, Vec3f wi) const {
        if (singular() || !(wo.z > 0.0f) || !(wi.z < 0.0f)) return {};
        Vec3f m = -(wi * eta + wo);  // generalised half vector
        const float ml = length(m);
        if (!(ml > 0.0f)) return {};
        m = m / ml;
        if (m.z < 0.0f) m = -m;
        const float cos_ho = dot(wo, m), cos_hi = dot(wi, m);
        if (!(cos_ho > 0.0f) || !(cos_hi < 0.0f)) return {};  // not a refraction through m
        const float ht = eta * cos_hi + cos_ho;
        const float D = ggx_D(m, alpha);
        const float G1o = ggx_G1(wo, alpha), G1i = ggx_G1(wi, alpha);
        const float common = D * eta * eta / (wo.z * ht * ht);
        const float jac = std::fabs(cos_hi * cos_ho) * common;
        return {Vec3f(G1o * G1i * jac), G1o * jac};
    }
    bool sample(Vec3f wo, Sample2 u, BsdfSample& s) const {
        if (!(wo.z > 0.0f)) return false;
        s.transmission = true;
        if (singular()) {
            if (!refract_about(wo, Vec3f(0.0f, 0.0f, 1.0f), eta, s.wi)) return false;
            s.weight = Vec3f(1.0f);
            s.pdf = 1.0f;
            s.delta = true;
            return true;
        }
        const Vec3f m = ggx_sample_visible_normal(wo, alpha, u);
        if (!refract_about(wo, m, eta, s.wi) || !(s.wi.z < 0.0f)) return false;
        const BsdfEval e = eval(wo, s.wi);
        if (!(e.pdf > 0.0f)) return false;
        s.pdf = e.pdf;
        s.weight = e.value / e.pdf;  // = G1(wi)
        s.delta = false;
        return true;
    }
};

}  // namespace stbvh::render
