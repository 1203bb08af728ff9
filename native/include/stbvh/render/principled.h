#pragma once
/// \file Cycles 3.4's Principled BSDF (v1) as lobes: principled diffuse (× (1 - metallic)(1 -
/// transmission)), sheen, GGX specular with the principled Fresnel (cspec0 from specular, specular
/// tint and metallic), a GGX glass split by Fresnel for transmission, a GGX clearcoat, emission,
/// and alpha as a Transparent BSDF mixed in (Cycles' `PrincipledBsdfNode::expand`). Multiscatter
/// GGX and random-walk subsurface are approximated (single-scatter GGX; subsurface colour blended
/// into the diffuse colour).

#include "stbvh/render/shader.h"

namespace stbvh::render {

/// Append the lobes and emission of a Principled closure to `sp`.
void add_principled(const ClosureParams& c, float cos_no, bool backfacing, ShadedPoint& sp);

/// Cycles' `linear_rgb_to_gray` for the default (Rec. 709) scene linear space.
inline float rgb_luminance(Vec3f c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

}  // namespace stbvh::render
