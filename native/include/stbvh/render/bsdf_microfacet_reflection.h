#pragma once
/// \file GGX microfacet reflection (Cycles Glossy BSDF "GGX", the Principled specular and clearcoat
/// lobes): f = D·G·F / (4 cos θo cos θi), visible-normal sampling, separable Smith G. The Fresnel
/// is either 1 (Glossy: the colour is the closure weight) or Cycles' principled blend from cspec0
/// to white. Single scattering only: energy lost to multiple bounces between microfacets is not
/// returned (Cycles' Multiscatter GGX adds it back; see the furnace test for the size).
/// alpha² <= 1e-7 is a perfect mirror.

#include "stbvh/render/microfacet_ggx.h"

namespace stbvh::render {

/// GGX reflection lobe.
struct MicrofacetReflectionBsdf {
    float alpha = 0.25f;        ///< roughness²
    bool principled = false;    ///< use the principled Fresnel (else F = 1)
    float ior = 1.5f;           ///< index for the principled Fresnel shape
    Vec3f cspec0{1.0f};         ///< principled reflectance at normal incidence

    bool singular() const { return alpha * alpha <= kSingularAlpha2; }
    Vec3f fresnel(float cos_lh) const { return principled ? principled_fresnel(cos_lh, ior, cspec0) : Vec3f(1.0f); }

    BsdfEval eval(Vec3f wo, Vec3f wi) const {
        if (singular() || !(wo.z > 0.0f) || !(wi.z > 0.0f)) return {};
        const Vec3f m = normalize(wo + wi);
        const float cos_ho = dot(wo, m);
        if (!(cos_ho > 0.0f)) return {};
        const float D = ggx_D(m, alpha);
        const float G1o = ggx_G1(wo, alpha), G1i = ggx_G1(wi, alpha);
        const float common = D / (4.0f * wo.z);
        return {fresnel(dot(wi, m)) * (G1o * G1i * common), G1o * common};
    }
    bool sample(Vec3f wo, Sample2 u, BsdfSample& s) const {
        if (!(wo.z > 0.0f)) return false;
        s.transmission = false;
        if (singular()) {
            s.wi = {-wo.x, -wo.y, wo.z};
            s.weight = fresnel(wo.z);
            s.pdf = 1.0f;
            s.delta = true;
            return true;
        }
        const Vec3f m = ggx_sample_visible_normal(wo, alpha, u);
        s.wi = reflect_about(wo, m);
        if (!(s.wi.z > 0.0f)) return false;
        const BsdfEval e = eval(wo, s.wi);
        if (!(e.pdf > 0.0f)) return false;
        s.pdf = e.pdf;
        s.weight = e.value / e.pdf;  // = F·G1(wi)
        s.delta = false;
        return true;
    }
};

}  // namespace stbvh::render
