#pragma once
/// \file Materials as a flat list of closures (Cycles' shader closures after Mix / Add Shader are
/// folded into weights): Diffuse, Glossy, Glass, Refraction, Transparent, Emission and Cycles 3.4's
/// Principled BSDF, each with its parameters. `shade` (shader.h) turns a material into lobes at a
/// shading point. The old two-colour form (a Lambertian base colour and an emission) is the
/// material with no closures.

#include <cstdint>
#include <vector>

#include "stbvh/math/vec.h"

namespace stbvh::render {

/// Closure kinds (Blender's shader nodes).
enum class ClosureKind : uint8_t { Diffuse, Glossy, Glass, Refraction, Transparent, Emission, Principled };

/// Closure parameters that an image texture may drive (per shading point).
enum class ClosureParam : uint8_t { Color, Roughness, Metallic, Specular, Alpha, Transmission, SubsurfaceColor };
/// Which output of the Image Texture node is linked: Color (a scalar input takes its luminance,
/// as Cycles converts colour to float) or Alpha.
enum class TextureChannel : uint8_t { Color, Alpha };

/// A parameter read from a texture (through the geometry's UV map).
struct TextureInput {
    ClosureParam param = ClosureParam::Color;
    int32_t texture = -1;  ///< index into the render's TextureSet
    TextureChannel channel = TextureChannel::Color;
};

/// A Mix Shader factor read from a texture: the closure weight is multiplied by f (or 1 - f).
struct WeightFactor {
    int32_t texture = -1;
    TextureChannel channel = TextureChannel::Color;
    bool invert = false;  ///< the closure is on the Mix Shader's first input (weight 1 - f)
};

/// One closure with its mix weight and parameters (unused parameters are ignored by the kind).
struct ClosureDesc {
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
    std::vector<TextureInput> inputs;    ///< parameters read from textures (replace the constants)
    std::vector<WeightFactor> factors;   ///< Mix Shader factors read from textures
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
    /// True if some closure reads a texture.
    bool textured() const {
        for (const ClosureDesc& c : closures)
            if (!c.inputs.empty() || !c.factors.empty()) return true;
        return false;
    }
};

/// The constant emission of a closure list (Emission closures and Principled emission, with weights
/// and Principled alpha), for light sampling.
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
