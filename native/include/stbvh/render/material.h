#pragma once
/// \file Materials: a Lambertian (Cycles Diffuse BSDF, roughness 0) base colour and a two-sided
/// emission (colour × strength, radiance, no π: Cycles' Emission shader).

#include <vector>

#include "stbvh/math/vec.h"

namespace stbvh::render {

/// One material slot.
struct Material {
    Vec3f base_color{0.8f};  ///< diffuse albedo, linear RGB in [0, 1]
    Vec3f emission{0.0f};    ///< emitted radiance (colour × strength), both sides
    /// True if the material emits.
    bool emissive() const { return reduce_max(emission) > 0.0f; }
};

/// The material table; primitives index it (an index out of range uses the default material).
struct MaterialTable {
    std::vector<Material> materials;
    /// Material for an index (default material when out of range).
    const Material& get(uint32_t i) const {
        static const Material fallback;
        return i < materials.size() ? materials[i] : fallback;
    }
};

}  // namespace stbvh::render
