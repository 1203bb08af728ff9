#pragma once
/// \file An image's finest level in memory for point lookups, the way Cycles reads image textures: the texel
/// nearest to the point (Closest) or the bilinear interpolation of the four around it (Linear), with the
/// node's extension beyond the edges. The same values as OpenImageIO's TextureSystem::texture() with zero
/// derivatives (tests/native/test_texture.cpp compares them), at a fraction of its per-call cost.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "stbvh/render/texture_options.h"

namespace stbvh::render {

/// Texels of an image's first subimage and level, 8-bit images as bytes and others as floats.
class TexelImage {
   public:
    /// Reads the image at `path` (OpenImageIO) if its texels take at most `max_bytes`; empty otherwise.
    static TexelImage read(const std::string& path, size_t max_bytes);
    /// read(), or the image read earlier in this process from a file with the same bytes: the process keeps
    /// the images of its latest reads up to `keep_bytes` in all (oldest dropped first), so that the frames of an
    /// animation and re-renders do not decode their images again. Null if the image is not read. Thread-safe.
    static std::shared_ptr<const TexelImage> read_shared(const std::string& path, size_t max_bytes, size_t keep_bytes);

    /// False if the image was not read.
    bool loaded() const { return width_ > 0; }
    /// Size and channels of the image (0 if not loaded).
    int width() const { return width_; }
    int height() const { return height_; }
    int channels() const { return channels_; }
    /// Bytes of texels held.
    size_t bytes() const { return bytes_.size() + floats_.size() * sizeof(float); }
    /// Whether lookup() serves this interpolation (Cubic and Smart are left to OpenImageIO).
    static bool serves(TextureInterpolation interpolation) {
        return interpolation == TextureInterpolation::Closest || interpolation == TextureInterpolation::Linear;
    }
    /// The first `n` channels (n <= 4) at texture coordinates (s, t), s to the right and t down from the top
    /// row (OpenImageIO's convention), as stored (not decoded); channels beyond the image's are 1. False (out
    /// untouched) if not loaded, for Cubic and Smart, and for |s| or |t| >= 1e6.
    bool lookup(float s, float t, TextureInterpolation interpolation, TextureExtension extension, int n,
                float* out) const;

   private:
    float texel(int x, int y, int c) const {
        const size_t i = (size_t(y) * size_t(width_) + size_t(x)) * size_t(channels_) + size_t(c);
        return bytes_.empty() ? floats_[i] : float(bytes_[i]) * (1.0f / 255.0f);
    }
    int width_ = 0, height_ = 0, channels_ = 0;
    std::vector<uint8_t> bytes_;
    std::vector<float> floats_;
};

}  // namespace stbvh::render
