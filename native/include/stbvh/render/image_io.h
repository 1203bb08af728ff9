#pragma once
/// \file Writing images with OpenImageIO: EXR (and other float formats) keep linear floats; PNG,
/// JPEG and other 8-bit formats get sRGB-encoded colour with linear alpha.

#include <string>
#include <vector>

namespace stbvh::render {

/// Write `channels` (1, 3 or 4) float channels of a width × height image, rows top-down.
/// Throws std::runtime_error (with OpenImageIO's message) on failure.
void write_image(const std::string& path, const float* pixels, int width, int height, int channels);

/// Read an image as floats (rows top-down, channels interleaved); values as stored in the file
/// (8-bit data scaled to [0, 1], no colour conversion). Throws std::runtime_error on failure.
std::vector<float> read_image(const std::string& path, int& width, int& height, int& channels);

/// sRGB transfer function (linear → encoded), clamped to [0, 1].
float linear_to_srgb(float v);

}  // namespace stbvh::render
