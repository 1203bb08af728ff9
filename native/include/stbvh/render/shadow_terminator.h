#pragma once
/// \file Cycles' shadow terminator geometry offset (its object setting Shading > Shadow Terminator > Geometry
/// Offset, 0.1 by default; Hanika, "Hacking the Shadow Terminator", Ray Tracing Gems II, 2021): a triangle with
/// corner normals is shaded as the surface those normals describe, not as its flat facet, so a shadow ray toward a
/// light near that surface's terminator starts from a point lifted off the facet along the interpolated normal.
/// The lift is a parabola through the corners whose slopes are the corner normals, kept within each corner's
/// tangent-plane envelope. It matters most where corner normals differ strongly from the facet (custom split
/// normals of hard-surface models): a facet turned slightly away from a light that its normals face is lit.

#include <algorithm>

#include "stbvh/math/vec.h"

namespace stbvh::render {

/// Corners of a smooth triangle in its own space: positions v[i] and corner normals n[i].
struct SmoothTriangle {
    Vec3f v[3], n[3];
};

/// Height of the lifted surface above the facet at weights w (w[0] + w[1] + w[2] = 1 at P = sum w[i] v[i]) in units
/// of the interpolated normal, on the side where that normal agrees with the geometric normal of the light's
/// side (`same_side`); negative heights on the other.
inline float terminator_height(const SmoothTriangle& t, const float w[3], bool same_side) {
    const Vec3f& V0 = t.v[0];
    const Vec3f& V1 = t.v[1];
    const Vec3f& V2 = t.v[2];
    const Vec3f& N0 = t.n[0];
    const Vec3f& N1 = t.n[1];
    const Vec3f& N2 = t.n[2];
    const Vec3f P = V0 * w[0] + V1 * w[1] + V2 * w[2];
    // The parabola through the corners with the corner normals' slopes along the edges.
    const float a = dot(N2 - N0, V0 - V2), b = dot(N2 - N1, V1 - V2), c = dot(N1 - N0, V1 - V0);
    const float u = w[0], v = w[1];
    const float h = a * u * (u - 1.0f) + (a + b + c) * u * v + b * v * (v - 1.0f);
    // The envelope: no corner's tangent plane may be crossed by more than the facet already crosses it.
    const Vec3f* V[3] = {&V0, &V1, &V2};
    const Vec3f* N[3] = {&N0, &N1, &N2};
    float lo = 0.0f;
    for (int i = 0; i < 3; ++i) {
        const Vec3f& Vi = *V[i];
        const Vec3f& Ni = *N[i];
        const Vec3f& Vj = *V[(i + 1) % 3];
        const Vec3f& Vk = *V[(i + 2) % 3];
        const float s = same_side ? 1.0f : -1.0f;
        const float reach = std::max(std::max(s * dot(Vj - Vi, Ni), s * dot(Vk - Vi, Ni)), 0.0f);
        const float hi = std::max(s * dot(Vi - P, Ni) + reach, 0.0f);
        lo = i == 0 ? hi : std::min(lo, hi);
    }
    return same_side ? std::max(lo, 0.5f * h) : std::min(-lo, 0.5f * h);
}

/// How much of the lift a shadow ray toward L gets, from cos of L to the shading normal (`NL`, of the light's side,
/// so >= 0) and to the geometric normal of that side (`NgL`): all of it below `cutoff`, fading out above it.
inline float terminator_amount(float NL, float NgL, float cutoff) {
    if (!(cutoff > 0.0f)) return 0.0f;
    const float x = NL < cutoff ? 2.0f - (NgL + NL) / cutoff : 1.0f - NgL / cutoff;
    return std::clamp(x, 0.0f, 1.0f);
}

}  // namespace stbvh::render
