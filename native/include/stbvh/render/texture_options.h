#pragma once
/// \file The Image Texture node's interpolation and extension options.

#include <cstdint>

namespace stbvh::render {

/// Interpolation of the Image Texture node.
enum class TextureInterpolation : uint8_t { Closest, Linear, Cubic, Smart };
/// Extension of the Image Texture node.
enum class TextureExtension : uint8_t { Repeat, Extend, Clip, Mirror };

}  // namespace stbvh::render
