#pragma once
/// \file Materials as a flat list of closures (Cycles' shader closures after Mix / Add Shader are
/// folded into weights): Diffuse, Glossy, Glass, Refraction, Transparent, Emission, Cycles 3.4's
/// Principled BSDF (v1) and Cycles 4's Principled BSDF (v2), each with its parameters. `shade` (shader.h) turns a material into lobes at a
/// shading point. The old two-colour form (a Lambertian base colour and an emission) is the
/// material with no closures.

#include <cstdint>
#include <vector>

#include "stbvh/math/vec.h"
#include "stbvh/render/texture_program.h"

namespace stbvh::render {

/// Closure kinds (Blender's shader nodes).
enum class ClosureKind : uint8_t { Diffuse, Glossy, Glass, Refraction, Transparent, Emission, Principled, PrincipledV2 };

/// Closure parameters that a texture program may drive (per shading point). Scalars take the
/// program's x; Normal is a world-space normal that replaces the shading normal.
enum class ClosureParam : uint8_t { Color, Roughness, Metallic, Specular, Alpha, Transmission, SubsurfaceColor,
                                    Emission, Strength, Normal };

/// A parameter computed by a texture program (texture_program.h).
struct TextureInput {
    ClosureParam param = ClosureParam::Color;
    TextureProgram program;
};

/// A Mix Shader factor computed by a texture program: the closure weight is multiplied by
/// f (or 1 - f), f = the program's x clamped to [0, 1].
struct WeightFactor {
    TextureProgram program;
    bool invert = false;  ///< the closure is on the Mix Shader's first input (weight 1 - f)
};

/// One closure's kind, mix weight and parameters (unused parameters are ignored by the kind): what shading reads.
struct ClosureParams {
    ClosureKind kind = ClosureKind::Diffuse;
    Vec3f weight{1.0f};              ///< product of the Mix Shader factors above it (Add Shader: 1)
    Vec3f color{0.8f};               ///< Color / Base Color
    float roughness = 0.5f;          ///< Roughness (Diffuse: Oren-Nayar sigma, approximated as Lambert)
    float ior = 1.45f;               ///< IOR (Glass, Refraction, Principled transmission)
    float strength = 1.0f;           ///< Emission Strength
    float metallic = 0.0f;
    float specular = 0.5f;
    float specular_tint = 0.0f;
    float transmission = 0.0f;
    float transmission_roughness = 0.0f;
    Vec3f emission{0.0f};            ///< Principled Emission colour (× strength)
    float alpha = 1.0f;              ///< Principled Alpha
    float sheen = 0.0f, sheen_tint = 0.5f;
    float clearcoat = 0.0f, clearcoat_roughness = 0.03f;
    float subsurface = 0.0f;         ///< approximated: the diffuse colour blends to subsurface_color
    Vec3f subsurface_color{0.8f};
    // Principled v2 (Blender 4.x). It reuses: color = Base Color, specular = Specular IOR Level,
    // sheen = Sheen Weight, clearcoat / clearcoat_roughness = Coat Weight / Roughness, subsurface =
    // Subsurface Weight, transmission = Transmission Weight, emission × strength = Emission.
    Vec3f specular_tint_color{1.0f};  ///< v2 Specular Tint (colour)
    Vec3f sheen_tint_color{1.0f};     ///< v2 Sheen Tint (colour)
    float sheen_roughness = 0.5f;     ///< v2 Sheen Roughness
    float coat_ior = 1.5f;            ///< v2 Coat IOR
    Vec3f coat_tint{1.0f};            ///< v2 Coat Tint
    bool multiscatter = true;         ///< Multiscatter GGX, Cycles 4's (Principled v2 and Glossy; false: GGX)
    /// Glossy GGX with Cycles 4's height-correlated masking (its Glossy BSDF's GGX); false: Cycles 3.4's separable
    /// masking. Multiscatter GGX is always height-correlated.
    bool height_correlated = false;
    /// Glossy / Glass / Refraction with Cycles 3.x's Sharp distribution: roughness 0 whatever the input, and
    /// Filter Glossy does not blur it (3.x's REFLECTION / REFRACTION closures have no bsdf_blur).
    bool sharp = false;
};

/// One closure: its parameters and the texture programs that compute some of them per shading point.
struct ClosureDesc : ClosureParams {
    std::vector<TextureInput> inputs;    ///< parameters computed per shading point (replace the constants)
    std::vector<WeightFactor> factors;   ///< Mix Shader factors computed per shading point
};

/// One material slot.
struct Material {
    Material() = default;
    /// The two-colour form.
    Material(Vec3f base, Vec3f emit) : base_color(base), emission(emit) {}
    Vec3f base_color{0.8f};  ///< diffuse albedo of the two-colour form (also the albedo AOV without closures)
    Vec3f emission{0.0f};    ///< constant emitted radiance (colour × strength, both sides): what light sampling uses
    std::vector<ClosureDesc> closures;  ///< empty = the two-colour form (Lambert base_color + emission)
    /// True if the material emits.
    bool emissive() const { return reduce_max(emission) > 0.0f; }
    /// True if some closure has a per-shading-point input.
    bool textured() const {
        for (const ClosureDesc& c : closures)
            if (!c.inputs.empty() || !c.factors.empty()) return true;
        return false;
    }
};

/// The constant emission of a closure list (Emission closures and Principled emission, with weights
/// and Principled alpha), for light sampling. A closure whose emission, strength, weight or alpha is
/// computed per shading point counts 0 here: it is reached by BSDF sampling only (MIS weight 1).
Vec3f closure_emission(const std::vector<ClosureDesc>& closures);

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
