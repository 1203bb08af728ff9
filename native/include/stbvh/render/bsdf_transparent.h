#pragma once
/// \file Transparent BSDF: light passes straight through (a delta lobe, wi = -wo, weight 1).

#include "stbvh/render/bsdf_common.h"

namespace stbvh::render {

/// Straight pass-through (Cycles Transparent BSDF, and Principled Alpha < 1).
struct TransparentBsdf {
    BsdfEval eval(Vec3f, Vec3f) const { return {}; }  // delta: never hit by a chosen direction
    bool sample(Vec3f wo, Sample2, BsdfSample& s) const {
        s.wi = -wo;
        s.weight = Vec3f(1.0f);
        s.pdf = 1.0f;
        s.delta = s.transmission = true;
        return true;
    }
};

}  // namespace stbvh::render
