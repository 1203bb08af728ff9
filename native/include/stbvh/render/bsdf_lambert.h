#pragma once
/// \file Lambertian reflection (Cycles Diffuse BSDF at roughness 0): f = 1/π, cosine sampling.

#include "stbvh/render/bsdf_common.h"

namespace stbvh::render {

/// Lambert lobe (colour lives in the closure weight).
struct LambertBsdf {
    BsdfEval eval(Vec3f /*wo*/, Vec3f wi) const {
        if (!(wi.z > 0.0f)) return {};
        const float p = wi.z * kBsdfInvPi;
        return {Vec3f(p), p};
    }
    bool sample(Vec3f /*wo*/, Sample2 u, BsdfSample& s) const {
        s.wi = sample_cosine_local(u);
        if (!(s.wi.z > 0.0f)) return false;
        s.pdf = s.wi.z * kBsdfInvPi;
        s.weight = Vec3f(1.0f);
        s.delta = s.transmission = false;
        return true;
    }
};

}  // namespace stbvh::render
