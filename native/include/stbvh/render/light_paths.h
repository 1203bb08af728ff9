#pragma once
/// \file Cycles' Light Paths regularisation, each as Cycles' kernel does it (3.4 and 4.5 alike):
/// - Filter Glossy (`surface_shader_prepare_closures`): a path keeps the smallest pdf of its BSDF samples
///   (`min_ray_pdf`; singular samples count Cycles' 1e6 pdf, transparent pass-throughs none). Where
///   `min_ray_pdf / filter_glossy < 1`, every microfacet lobe of the next surface gets at least the
///   alpha (roughness²) `½·√(1 − min_ray_pdf / filter_glossy)` (`bsdf_blur`). 0 = off.
/// - Caustics (`__CAUSTICS_TRICKS__` in svm/closure.h): on a surface reached by a diffuse bounce
///   (PATH_RAY_DIFFUSE: the last non-transparent bounce was diffuse), reflective off drops the glossy
///   reflection lobes and refractive off the refraction lobes (shade(): ShadedPoint::drop_*).
/// - Light threshold (`light_sample_terminate`): a light sample whose unshadowed contribution (BSDF ×
///   light / pdf × MIS, without the path throughput) has max component c below the threshold survives
///   with probability c / threshold and is divided by it. 0 = off.

#include <algorithm>
#include <cmath>

#include "stbvh/render/shader.h"

namespace stbvh::render {

/// Cycles' pdf of a singular (delta) BSDF sample, what `min_ray_pdf` takes after one.
inline constexpr float kSingularPdf = 1e6f;

/// The blur alpha (roughness²) Filter Glossy gives the microfacet lobes at a surface reached with the path's
/// smallest BSDF pdf `min_ray_pdf` (0 = no blur: `filter_glossy` 0 means off, as Cycles' FLT_MAX).
inline float filter_glossy_alpha(float filter_glossy, float min_ray_pdf) {
    if (!(filter_glossy > 0.0f)) return 0.0f;
    const float blur_pdf = min_ray_pdf / filter_glossy;  // Cycles: (1 / filter_glossy) · min_ray_pdf
    if (!(blur_pdf < 1.0f)) return 0.0f;
    return std::sqrt(1.0f - blur_pdf) * 0.5f;
}

/// Cycles' bsdf_blur on every lobe: microfacet lobes (reflection, refraction) get alpha >= `alpha`
/// (a singular one becomes rough); diffuse, sheen and transparent lobes and Cycles 3.x's Sharp ones
/// (Lobe::sharp) are unchanged.
inline void blur_lobes(ShadedPoint& sp, float alpha) {
    if (!(alpha > 0.0f)) return;
    for (int i = 0; i < sp.count; ++i) {
        Lobe& l = sp.lobes[size_t(i)];
        if (l.sharp) continue;
        if (l.type == LobeType::Reflection) l.reflection.alpha = std::max(l.reflection.alpha, alpha);
        else if (l.type == LobeType::Refraction) l.refraction.alpha = std::max(l.refraction.alpha, alpha);
    }
}

/// Cycles' light_sample_terminate probability for an unshadowed light contribution `c` (1 = always kept):
/// min(1, max|c| / threshold); `threshold` 0 = off.
inline float light_keep_probability(Vec3f c, float threshold) {
    if (!(threshold > 0.0f)) return 1.0f;
    const float p = std::max({std::fabs(c.x), std::fabs(c.y), std::fabs(c.z)}) / threshold;
    return p < 1.0f ? p : 1.0f;
}

}  // namespace stbvh::render
