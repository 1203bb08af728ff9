#pragma once
/// \file Texture programs: the node graph between the geometry and one closure input, flattened by
/// the add-on into a short list of ops over a few colour registers (Cycles' SVM in miniature), run
/// per shading point. A scalar is held splatted in a register (x = y = z); colour-to-float
/// conversions are explicit ops, emitted where Blender converts sockets.
///
/// Finite differences: an op may re-run the `count` ops before it at the shading point moved by
/// dPdx and by dPdy (with the corner attributes moved along): Image Texture uses that for its
/// coordinate derivatives (MIP selection, OIIO's filtered lookup) and Bump for the height
/// gradient, as Cycles' bump nodes evaluate the height graph at P + dP.dx and P + dP.dy.

#include <array>
#include <cstdint>
#include <vector>

#include "stbvh/math/vec.h"
#include "stbvh/motion/transform_motion.h"

namespace stbvh::render {

class TextureSet;

/// Operation codes (the add-on's table in stbvh/closures.py must match).
enum class TexOpCode : uint8_t {
    Const,       ///< dst = (f0, f1, f2)
    Attribute,   ///< dst = corner attribute channels [index, index + 3) interpolated (index -1: the default UV map, z = 0)
    Position,    ///< dst = world position
    Normal,      ///< dst = shading normal (world)
    Transform,   ///< dst = M·a + t with M = f0..f8 (rows), t = f9..f11; sub 1: then normalize
    Math,        ///< dst = splat(op_sub(a.x, b.x, c.x)), clamp to [0, 1] if `clamp`
    Mix,         ///< dst = blend_sub(fac a.x, colour b, colour c), result clamped if `clamp` (Mix RGB)
    Invert,      ///< dst = lerp(b, 1 - b, a.x)
    Separate,    ///< dst = splat(a[sub])
    Combine,     ///< dst = (a.x, b.x, c.x)
    Luminance,   ///< dst = splat(Rec. 709 luminance of a): colour to float
    Average,     ///< dst = splat((a.x + a.y + a.z) / 3): vector to float
    Image,       ///< dst = colour, dst + 1 = splat(alpha) of texture `index` at (a.x, a.y); derivatives
                 ///< from re-running the `count` ops before it (0: finest level)
    NormalMap,   ///< dst = tangent-space normal map of colour a, strength b.x; tangent = attribute
                 ///< channels [index, index + 3), bitangent sign = channel index + 3
    Bump,        ///< dst = bumped normal: height = register `sub` after re-running the `count` ops
                 ///< before it; strength a.x, distance b.x, normal c (c < 0: shading normal); clamp = invert;
                 ///< f0 = filter width (heights at P + f0·dP; f0 <= 0: 1, the 3.x offset)
};

/// Math node operations (Cycles' NodeMathType order is not needed: the add-on maps names).
enum class MathOp : uint8_t { Add, Subtract, Multiply, Divide, Power, Minimum, Maximum, Clamp, MultiplyAdd,
                              Absolute, Modulo, Floor, Ceil, Fraction, Sqrt, LessThan, GreaterThan, Sine,
                              Cosine, Round, Logarithm, Exponent };
/// Mix RGB blend types.
enum class MixBlend : uint8_t { Mix, Add, Multiply, Subtract, Screen, Divide, Difference, Darken, Lighten,
                                Overlay, Dodge, Burn, SoftLight, LinearLight };

/// One op of a texture program.
struct TextureOp {
    TexOpCode code = TexOpCode::Const;
    uint8_t sub = 0;            ///< MathOp, MixBlend, channel, Transform flags or Bump height register
    int8_t dst = 0, a = -1, b = -1, c = -1;  ///< registers (-1 = unused)
    bool clamp = false;
    int32_t index = -1;         ///< texture or attribute channel offset
    int32_t count = 0;          ///< ops before this one re-run for finite differences
    std::array<float, 12> f{};  ///< constants
};

/// Registers of a program.
constexpr int kTextureRegisters = 32;

/// A program and the register holding its result.
struct TextureProgram {
    std::vector<TextureOp> ops;
    int out = 0;
    /// Check registers, counts and texture indices (throws std::invalid_argument naming `what`).
    void validate(size_t textures, const char* what) const;
};

/// What a program reads at a shading point (a triangle hit).
struct ShadingContext {
    Vec3f P;            ///< world position
    Vec3f N;            ///< shading normal (world, facing the viewer side)
    Vec3f Ng;           ///< geometric normal facing the viewer side
    bool backfacing = false;
    float b1 = 0, b2 = 0;          ///< barycentrics
    Vec3f grad_b1, grad_b2;        ///< world-space gradients of b1 and b2 on the triangle plane
    const float* uv = nullptr;     ///< default UV map of the triangle: [3][2] (nullptr: (0, 0))
    const float* attributes = nullptr;  ///< corner attributes of the triangle: [3][channels]
    int channels = 0;
    Vec3f dPdx, dPdy;   ///< footprint of the pixel on the surface (0: none; finest MIP)
    Vec3f bump_dx, bump_dy;  ///< Cycles 3.4's compact footprint for Bump: the ray's width, along make_orthonormals(Ng)
    bool object_tangents = false;   ///< tangent channels are in object space (an instance's prototype) ...
    AffineTransform object_to_world;  ///< ... and go to world space with this (the instance at the ray time)

    /// Attribute channels [offset, offset + 3) (offset -1: default UV) at barycentrics (b1, b2).
    Vec3f attribute(int offset, float b1, float b2) const;
    /// The context moved by a world offset d on the surface (barycentrics moved along).
    ShadingContext moved(Vec3f d) const;
};

/// Run a program; the value of register `program.out`.
Vec3f run_texture_program(const TextureProgram& program, const ShadingContext& ctx, const TextureSet& textures);

}  // namespace stbvh::render
