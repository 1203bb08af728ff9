#pragma once
/// \file Cycles' Denoising Data at one shaded point (kernel/film/denoising_passes.h,
/// film_write_denoising_features_surface): every closure adds to the normal feature, only the
/// diffuse-like ones (specular roughness² > 0.075², i.e. GGX alpha > 0.075) to the albedo. When 75% or
/// more of the sample weight is specular-like (mirrors, clear glass, transparency), the features are
/// not written here: the path carries on with its feature throughput scaled by the specular albedo,
/// and the next surface (or the world it escapes to) writes them.

#include "stbvh/render/shader.h"

namespace stbvh::render {

/// The features of one shaded point.
struct DenoisingFeatureHit {
    bool write = false;     ///< diffuse-like enough: write the features here and stop looking
    Vec3f diffuse_albedo;   ///< sum of the diffuse-like closure albedos (when `write`)
    Vec3f specular_albedo;  ///< sum of the specular-like closure albedos (the throughput factor otherwise)
    bool has_closures = false;  ///< any BSDF lobe at all (else the normal feature is 0, as Cycles)
};

/// Cycles' bsdf_albedo: the closure weight, times the Fresnel term at the viewing angle for
/// principled microfacet reflection (`cos_no` = cosine of the shading normal with the viewer).
inline Vec3f lobe_albedo(const Lobe& l, float cos_no) {
    if (l.type == LobeType::Reflection) return l.weight * l.reflection.fresnel(cos_no);
    return l.weight;
}

/// Cycles' bsdf_get_specular_roughness_squared: 0 for delta lobes, alpha² for microfacets, 1 else.
inline float lobe_specular_roughness_squared(const Lobe& l) {
    if (l.delta()) return 0.0f;
    if (l.type == LobeType::Reflection) return l.reflection.alpha * l.reflection.alpha;
    if (l.type == LobeType::Refraction) return l.refraction.alpha * l.refraction.alpha;
    return 1.0f;
}

/// Split a shaded point's lobes into the diffuse-like albedo and the specular-like albedo, and
/// decide whether the features are written here (Cycles: sum_nonspecular_weight * 4 > sum_weight,
/// or no closure at all).
inline DenoisingFeatureHit denoising_features_at(const ShadedPoint& sp, float cos_no) {
    DenoisingFeatureHit out;
    float sum_weight = 0.0f, nonspecular_weight = 0.0f;
    for (int i = 0; i < sp.count; ++i) {
        const Lobe& l = sp.lobes[size_t(i)];
        sum_weight += l.sample_weight;
        const Vec3f a = lobe_albedo(l, cos_no);
        if (lobe_specular_roughness_squared(l) > 0.075f * 0.075f) {
            out.diffuse_albedo += a;
            nonspecular_weight += l.sample_weight;
        } else {
            out.specular_albedo += a;
        }
    }
    out.has_closures = sum_weight != 0.0f;
    out.write = sum_weight == 0.0f || nonspecular_weight * 4.0f > sum_weight;
    return out;
}

}  // namespace stbvh::render
