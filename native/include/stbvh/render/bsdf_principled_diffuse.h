#pragma once
/// \file Cycles 3.4's principled diffuse (PRINCIPLED_DIFFUSE_FULL, Burley 2015 without the
/// subsurface part): a Lambert term darkened at grazing angles plus a roughness-driven
/// retro-reflection, cosine sampled (`bsdf_principled_diffuse.h`).

#include "stbvh/render/bsdf_common.h"

namespace stbvh::render {

/// Principled diffuse lobe.
struct PrincipledDiffuseBsdf {
    float roughness = 0.5f;

    BsdfEval eval(Vec3f wo, Vec3f wi) const {
        if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return {};
        const float FV = schlick_weight(wo.z), FL = schlick_weight(wi.z);
        float f = (1.0f - 0.5f * FV) * (1.0f - 0.5f * FL);
        const float LH2 = dot(wi, wo) + 1.0f;  // 2 cos²(half angle between L and V)
        const float RR = roughness * LH2;
        f += RR * (FL + FV + FL * FV * (RR - 1.0f));
        const float p = wi.z * kBsdfInvPi;
        return {Vec3f(f * p), p};
    }
    bool sample(Vec3f wo, Sample2 u, BsdfSample& s) const {
        s.wi = sample_cosine_local(u);
        const BsdfEval e = eval(wo, s.wi);
        if (!(e.pdf > 0.0f)) return false;
        s.pdf = e.pdf;
        s.weight = e.value / e.pdf;
        s.delta = s.transmission = false;
        return true;
    }
};

/// Cycles 3.4's principled sheen: f·cos = (1 - L·H)^5 · cos θi, cosine sampled.
struct PrincipledSheenBsdf {
    BsdfEval eval(Vec3f wo, Vec3f wi) const {
        if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return {};
        const Vec3f h = wi + wo;
        const float hl = length(h);
        const float LdotH = hl > 0.0f ? dot(wi, h) / hl : 0.0f;
        const float p = wi.z * kBsdfInvPi;
        return {Vec3f(schlick_weight(LdotH) * wi.z), p};
    }
    bool sample(Vec3f wo, Sample2 u, BsdfSample& s) const {
        s.wi = sample_cosine_local(u);
        const BsdfEval e = eval(wo, s.wi);
        if (!(e.pdf > 0.0f)) return false;
        s.pdf = e.pdf;
        s.weight = e.value / e.pdf;
        s.delta = s.transmission = false;
        return true;
    }
};

}  // namespace stbvh::render
