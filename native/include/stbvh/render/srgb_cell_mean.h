#pragma once
/// \file The texels of an sRGB image's linear copy: for each texel, the mean over its cell of what Cycles shows
/// there at full resolution (the bilinear interpolation of the encoded texels, then decoded), so that MIP levels
/// made from the copy keep Cycles' mean when a texture is minified.

#include <vector>

namespace stbvh::render {

/// sRGB decode (IEC 61966-2-1) of one encoded value; 0 for values <= 0 or NaN.
float srgb_to_linear(float c);

/// srgb_to_linear through a table with linear interpolation (error < 3e-8 on [0, 1]; exact outside): several
/// times cheaper than its pow.
float srgb_decode_fast(float c);

/// The linear copy of a W x H image of C interleaved channels (row-major, encoded values).
/// `bilinear`: each colour texel is the mean of srgb_to_linear over 4 x 4 points of its cell of the bilinear
/// interpolation of the encoded texels (neighbours wrapped if `periodic`, else clamped); otherwise (Closest) each
/// colour texel is decoded. Colour channels are the first 3 (or channel 0 of grey images); others (alpha) are
/// copied. Decodes values in [0, 1] through a table with linear interpolation (interpolation error < 3e-8), others exactly;
/// parallel over rows.
std::vector<float> srgb_cell_means(const float* encoded, int W, int H, int C, bool bilinear, bool periodic);

}  // namespace stbvh::render
