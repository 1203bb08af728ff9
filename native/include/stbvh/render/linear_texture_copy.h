#pragma once
/// \file Linear copies of sRGB images for minified lookups: tiled, MIP-mapped half-float EXR files whose texels
/// are srgb_cell_means of the image, so that MIP levels average linear values and keep Cycles' mean. A copy is
/// made once per process for each image content and options, and removed when the process exits: the frames of
/// an animation (`blender -b -a`) and re-renders read it again instead of remaking it.

#include <string>

namespace stbvh::render {

/// The path of the linear copy of the sRGB image at `path` (`bilinear`: of Cycles' full-resolution
/// reconstruction, neighbours wrapped if `periodic`; else of its decoded texels), made now or found among the
/// copies of images with the same bytes; "" if the image cannot be read or converted. Thread-safe.
std::string linear_texture_copy(const std::string& path, bool bilinear, bool periodic);

/// How many copies linear_texture_copy has made in this process (not found): for tests.
int linear_texture_copies_made();

}  // namespace stbvh::render
