#pragma once
/// \file One BSDF lobe of a shaded point with its closure weight: the union of the lobe types
/// (one file each) behind one eval / sample dispatch, and the class Cycles counts bounces by.

#include <cstdint>

#include "stbvh/render/bsdf_lambert.h"
#include "stbvh/render/bsdf_microfacet_reflection.h"
#include "stbvh/render/bsdf_microfacet_refraction.h"
#include "stbvh/render/bsdf_principled_diffuse.h"
#include "stbvh/render/bsdf_sheen.h"
#include "stbvh/render/bsdf_transparent.h"

namespace stbvh::render {

/// Lobe types.
enum class LobeType : uint8_t { Lambert, PrincipledDiffuse, Sheen, Reflection, Refraction, Transparent, SheenV2 };

/// Bounce classes (Cycles' diffuse / glossy / transmission / transparent bounce limits).
enum class BounceClass : uint8_t { Diffuse, Glossy, Transmission, Transparent };

/// A weighted lobe.
struct Lobe {
    LobeType type = LobeType::Lambert;
    Vec3f weight{1.0f};           ///< closure weight (colour × mix factors)
    float sample_weight = 1.0f;   ///< probability weight for picking this lobe (Cycles: |average(weight)|, × Fresnel estimate for principled specular)
    bool explicit_sample_weight = false;  ///< sample_weight was set by the closure (Principled v2), not from the weight
    bool sharp = false;           ///< Cycles 3.x's Sharp distribution: Filter Glossy leaves it singular (light_paths.h)
    PrincipledDiffuseBsdf diffuse;
    MicrofacetReflectionBsdf reflection;
    MicrofacetRefractionBsdf refraction;
    SheenBsdf sheen;  ///< SheenV2 (Cycles 4 microfiber)

    /// True for single-direction lobes (mirror, smooth refraction, transparent).
    bool delta() const {
        return type == LobeType::Transparent || (type == LobeType::Reflection && reflection.singular()) ||
               (type == LobeType::Refraction && refraction.singular());
    }
    /// Bounce class of a sample of this lobe.
    BounceClass bounce_class() const {
        switch (type) {
            case LobeType::Lambert: case LobeType::PrincipledDiffuse: case LobeType::Sheen: case LobeType::SheenV2:
                return BounceClass::Diffuse;
            case LobeType::Reflection: return BounceClass::Glossy;
            case LobeType::Refraction: return BounceClass::Transmission;
            default: return BounceClass::Transparent;
        }
    }
    /// Unweighted value (f·|cos θi|) and pdf.
    BsdfEval eval(Vec3f wo, Vec3f wi) const {
        switch (type) {
            case LobeType::Lambert: return LambertBsdf{}.eval(wo, wi);
            case LobeType::PrincipledDiffuse: return diffuse.eval(wo, wi);
            case LobeType::Sheen: return PrincipledSheenBsdf{}.eval(wo, wi);
            case LobeType::Reflection: return reflection.eval(wo, wi);
            case LobeType::Refraction: return refraction.eval(wo, wi);
            case LobeType::SheenV2: return sheen.eval(wo, wi);
            default: return {};
        }
    }
    /// Sample an incoming direction (unweighted: s.weight excludes `weight`).
    bool sample(Vec3f wo, Sample2 u, BsdfSample& s) const {
        switch (type) {
            case LobeType::Lambert: return LambertBsdf{}.sample(wo, u, s);
            case LobeType::PrincipledDiffuse: return diffuse.sample(wo, u, s);
            case LobeType::Sheen: return PrincipledSheenBsdf{}.sample(wo, u, s);
            case LobeType::Reflection: return reflection.sample(wo, u, s);
            case LobeType::Refraction: return refraction.sample(wo, u, s);
            case LobeType::SheenV2: return sheen.sample(wo, u, s);
            default: return TransparentBsdf{}.sample(wo, u, s);
        }
    }
};

}  // namespace stbvh::render
