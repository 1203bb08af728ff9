#pragma once
/// \file GGX microfacet reflection (Cycles Glossy BSDF "GGX", the Principled specular and clearcoat
/// lobes): f = D·G·F / (4 cos θo cos θi), visible-normal sampling. Two forms:
/// - Cycles 3.4 (`v2 == FresnelV2::Off`): separable Smith G; the Fresnel is either 1 (Glossy: the
///   colour is the closure weight) or Cycles' principled blend from cspec0 to white.
/// - Cycles 4.x (Principled v2 lobes and the Multiscatter GGX Glossy BSDF, `bsdf_microfacet.h`): height-correlated Smith G
///   1 / (1 + Λo + Λi), one of Cycles 4's Fresnel models (dielectric, generalized Schlick on the
///   real Fresnel curve, F82 tint), and `energy_scale`, Multiscatter GGX's energy-preservation
///   factor 1 / E(roughness, cos θo) (microfacet_energy.h) applied to the value, not to the pdf.
/// alpha² <= 1e-7 is a perfect mirror.

#include <cstdint>

#include "stbvh/render/microfacet_ggx.h"

namespace stbvh::render {

/// Cycles 4's Fresnel models of a reflection lobe (`MicrofacetFresnel`); Off = the Cycles 3.4 lobe.
enum class FresnelV2 : uint8_t {
    Off,         ///< Cycles 3.4: separable G, F = 1 or the principled v1 blend
    Constant,    ///< F = 1, the colour in the closure weight (Cycles 4's Glossy BSDF, `MicrofacetFresnel::NONE`)
    Dielectric,  ///< real dielectric Fresnel of `ior` (Principled v2 coat)
    Schlick,     ///< generalized Schlick on the real curve: mix(f0, 1, remap of F(ior)) (Principled v2 specular)
    F82Tint,     ///< Schlick from f0 minus b·cos·(1 - cos)^6 (Principled v2 metal)
};

/// Cycles 4's F82-tint Fresnel (`fresnel_f82`).
inline Vec3f fresnel_f82(float cosi, Vec3f f0, Vec3f b) {
    const float s = std::clamp(1.0f - cosi, 0.0f, 1.0f);
    const float s5 = (s * s) * (s * s) * s;
    const Vec3f schlick = f0 * (1.0f - s5) + Vec3f(s5);
    return min(max(schlick - b * (cosi * s5 * s), Vec3f(0.0f)), Vec3f(1.0f));
}

/// Cycles 4's generalized Schlick with a negative exponent: the real Fresnel curve of `ior`
/// remapped from [F0(ior), 1] to [f0, 1].
inline Vec3f fresnel_schlick_real(float cosi, float ior, Vec3f f0) {
    const float F = fresnel_dielectric_cos(cosi, ior);
    const float r = (ior - 1.0f) / (ior + 1.0f);
    const float F0 = r * r;
    const float s = std::clamp(F0 < 1.0f ? (F - F0) / (1.0f - F0) : 0.0f, 0.0f, 1.0f);
    return f0 * (1.0f - s) + Vec3f(s);
}

/// GGX reflection lobe.
struct MicrofacetReflectionBsdf {
    float alpha = 0.25f;        ///< roughness²
    bool principled = false;    ///< use the principled Fresnel (else F = 1)
    float ior = 1.5f;           ///< index for the principled Fresnel shape
    Vec3f cspec0{1.0f};         ///< principled reflectance at normal incidence
    FresnelV2 v2 = FresnelV2::Off;  ///< Cycles 4 form and Fresnel (Off: the 3.4 lobe above)
    Vec3f f0{0.0f};             ///< Schlick / F82: reflectance at normal incidence (tinted)
    Vec3f b{0.0f};              ///< F82: the tint term (fresnel_f82tint_B)
    float energy_scale = 1.0f;  ///< Multiscatter GGX: 1 / E (1 = single scatter)

    bool singular() const { return alpha * alpha <= kSingularAlpha2; }
    Vec3f fresnel(float cos_lh) const {
        switch (v2) {
            case FresnelV2::Off: return principled ? principled_fresnel(cos_lh, ior, cspec0) : Vec3f(1.0f);
            case FresnelV2::Constant: return Vec3f(1.0f);
            case FresnelV2::Dielectric: return Vec3f(fresnel_dielectric_cos(cos_lh, ior));
            case FresnelV2::Schlick: return fresnel_schlick_real(cos_lh, ior, f0);
            case FresnelV2::F82Tint: return fresnel_f82(cos_lh, f0, b);
        }
        return Vec3f(1.0f);
    }

    BsdfEval eval(Vec3f wo, Vec3f wi) const {
        if (singular() || !(wo.z > 0.0f) || !(wi.z > 0.0f)) return {};
        const Vec3f m = normalize(wo + wi);
        const float cos_ho = dot(wo, m);
        if (!(cos_ho > 0.0f)) return {};
        const float D = ggx_D(m, alpha);
        const float common = D / (4.0f * wo.z);
        if (v2 != FresnelV2::Off) {
            const float lo = ggx_lambda(wo, alpha), li = ggx_lambda(wi, alpha);
            return {fresnel(cos_ho) * (energy_scale * common / (1.0f + lo + li)), common / (1.0f + lo)};
        }
        const float G1o = ggx_G1(wo, alpha), G1i = ggx_G1(wi, alpha);
        return {fresnel(dot(wi, m)) * (G1o * G1i * common), G1o * common};
    }
    bool sample(Vec3f wo, Sample2 u, BsdfSample& s) const {
        if (!(wo.z > 0.0f)) return false;
        s.transmission = false;
        if (singular()) {
            s.wi = {-wo.x, -wo.y, wo.z};
            s.weight = fresnel(wo.z) * energy_scale;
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
        s.weight = e.value / e.pdf;  // = F·G1(wi) (3.4), F·(1 + Λo)/(1 + Λo + Λi)·energy_scale (4.x)
        s.delta = false;
        return true;
    }
};

}  // namespace stbvh::render
