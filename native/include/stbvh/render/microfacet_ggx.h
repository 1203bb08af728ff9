#pragma once
/// \file The isotropic GGX (Trowbridge-Reitz) microfacet distribution: normal distribution D,
/// Smith shadowing G1, and sampling of the visible normals (Heitz, "Sampling the GGX Distribution
/// of Visible Normals", JCGT 2018). Local frame: macro normal = +z. `alpha` = roughness².

#include <cmath>

#include "stbvh/render/bsdf_common.h"

namespace stbvh::render {

/// Below this alpha² a microfacet lobe is a perfect (delta) lobe, as in Cycles (1e-7).
inline constexpr float kSingularAlpha2 = 1e-7f;

/// GGX normal distribution D(m) (m unit, either hemisphere: only cos² of m.z enters).
inline float ggx_D(Vec3f m, float alpha) {
    const float a2 = alpha * alpha;
    const float c2 = m.z * m.z;
    const float d = c2 * (a2 - 1.0f) + 1.0f;
    return a2 / (kBsdfPi * d * d);
}

/// Smith masking G1 of a direction (uncorrelated, Cycles' separable form).
inline float ggx_G1(Vec3f w, float alpha) {
    const float c2 = w.z * w.z;
    if (!(c2 > 0.0f)) return 0.0f;
    const float t2 = std::max(0.0f, 1.0f - c2) / c2;
    return 2.0f / (1.0f + std::sqrt(1.0f + alpha * alpha * t2));
}

/// Smith Λ of a direction (Cycles 4's height-correlated G = 1 / (1 + Λo + Λi); G1 = 1 / (1 + Λ)).
inline float ggx_lambda(Vec3f w, float alpha) {
    const float c2 = w.z * w.z;
    if (!(c2 > 0.0f)) return 0.0f;
    const float t2 = std::max(0.0f, 1.0f / c2 - 1.0f);
    return 0.5f * (std::sqrt(1.0f + alpha * alpha * t2) - 1.0f);
}

/// Sample a visible microfacet normal for the view direction wo (wo.z > 0). Pdf of m:
/// G1(wo)·max(0, wo·m)·D(m) / wo.z.
inline Vec3f ggx_sample_visible_normal(Vec3f wo, float alpha, Sample2 u) {
    const Vec3f vh = normalize(Vec3f(alpha * wo.x, alpha * wo.y, wo.z));
    const float lensq = vh.x * vh.x + vh.y * vh.y;
    const Vec3f t1 = lensq > 0.0f ? Vec3f(-vh.y, vh.x, 0.0f) / std::sqrt(lensq) : Vec3f(1.0f, 0.0f, 0.0f);
    const Vec3f t2 = cross(vh, t1);
    const float r = std::sqrt(u.x), phi = 2.0f * kBsdfPi * u.y;
    const float p1 = r * std::cos(phi);
    float p2 = r * std::sin(phi);
    const float s = 0.5f * (1.0f + vh.z);
    p2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - p1 * p1)) + s * p2;
    const Vec3f nh = t1 * p1 + t2 * p2 + vh * std::sqrt(std::max(0.0f, 1.0f - p1 * p1 - p2 * p2));
    return normalize(Vec3f(alpha * nh.x, alpha * nh.y, std::max(1e-7f, nh.z)));
}

/// Mirror of w about the unit normal m.
inline Vec3f reflect_about(Vec3f w, Vec3f m) { return m * (2.0f * dot(w, m)) - w; }

/// Refraction of w (pointing away from the surface, w·m > 0) through the unit normal m, with
/// eta = index of the transmitted side / index of w's side. False under total internal reflection.
inline bool refract_about(Vec3f w, Vec3f m, float eta, Vec3f& out) {
    const float c = dot(w, m);
    const float inv = 1.0f / eta;
    const float k = 1.0f - inv * inv * (1.0f - c * c);
    if (!(k > 0.0f)) return false;
    out = normalize(-w * inv + m * (inv * c - std::sqrt(k)));
    return true;
}

}  // namespace stbvh::render
