#pragma once
/// \file What every BSDF lobe shares: the local shading frame (normal = +z, facing the outgoing
/// direction), the result of an evaluation and of a sample, and Cycles' conventions: `value` is
/// f·|cos θi| (the cosine of the incoming direction included), pdfs are per solid angle, and a
/// sample's `weight` is value / pdf (for delta lobes the weight of the single direction).

#include <cmath>

#include "stbvh/math/vec.h"
#include "stbvh/render/light.h"
#include "stbvh/render/sampler.h"

namespace stbvh::render {

inline constexpr float kBsdfPi = float(M_PI);
inline constexpr float kBsdfInvPi = float(M_1_PI);

/// Value (f·|cos θi|) and solid-angle pdf of a lobe for a pair of directions.
struct BsdfEval {
    Vec3f value;
    float pdf = 0.0f;
};

/// A sampled incoming direction.
struct BsdfSample {
    Vec3f wi;                   ///< local incoming direction (unit)
    Vec3f weight;               ///< value / pdf
    float pdf = 0.0f;           ///< solid-angle pdf (1 for delta lobes)
    bool delta = false;         ///< a single direction (mirror, smooth glass, transparent)
    bool transmission = false;  ///< wi is below the surface (wi.z < 0)
};

/// Orthonormal frame around a unit normal: world <-> local (normal = +z).
struct ShadingFrame {
    Vec3f t, b, n;
    explicit ShadingFrame(Vec3f normal) : n(normal) { make_basis(normal, t, b); }
    Vec3f to_local(Vec3f v) const { return {dot(v, t), dot(v, b), dot(v, n)}; }
    Vec3f to_world(Vec3f v) const { return t * v.x + b * v.y + n * v.z; }
};

/// Cosine-weighted direction in the upper local hemisphere (pdf cos θ / π).
inline Vec3f sample_cosine_local(Sample2 u) {
    float dx, dy;
    concentric_disk(u, dx, dy);
    return {dx, dy, std::sqrt(std::max(0.0f, 1.0f - dx * dx - dy * dy))};
}

/// Schlick's weight (1 - u)^5 with u clamped to [0, 1] (Cycles `schlick_fresnel`).
inline float schlick_weight(float u) {
    const float m = std::clamp(1.0f - u, 0.0f, 1.0f);
    const float m2 = m * m;
    return m2 * m2 * m;
}

/// Unpolarised Fresnel reflectance of a dielectric for the cosine to the normal and the relative
/// index eta (transmitted side over incident side); 1 under total internal reflection
/// (Cycles `fresnel_dielectric_cos`).
inline float fresnel_dielectric_cos(float cosi, float eta) {
    const float c = std::fabs(cosi);
    float g = eta * eta - 1.0f + c * c;
    if (!(g > 0.0f)) return 1.0f;
    g = std::sqrt(g);
    const float A = (g - c) / (g + c);
    const float B = (c * (g + c) - 1.0f) / (c * (g - c) + 1.0f);
    return 0.5f * A * A * (1.0f + B * B);
}

/// Cycles' principled Fresnel: a blend from the colour cspec0 at normal incidence to white, by
/// the dielectric Fresnel of `ior` renormalised to [0, 1] (`interpolate_fresnel_color`).
inline Vec3f principled_fresnel(float cos_lh, float ior, Vec3f cspec0) {
    const float F0 = fresnel_dielectric_cos(1.0f, ior);
    const float FH = (fresnel_dielectric_cos(cos_lh, ior) - F0) / (1.0f - F0);
    return cspec0 * (1.0f - FH) + Vec3f(FH);
}

/// Average of the components (Cycles' `average`, used for closure sampling weights).
inline float average(Vec3f v) { return (v.x + v.y + v.z) * (1.0f / 3.0f); }

}  // namespace stbvh::render
