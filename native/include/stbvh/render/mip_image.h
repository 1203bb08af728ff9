#pragma once
/// \file A MIP-mapped image held in memory (half floats) with a filtered lookup over a pixel footprint: trilinear
/// between the two levels around the footprint's minor axis, with up to kMaxProbes bilinear probes along its
/// major axis (the anisotropic filter of OpenImageIO's TextureSystem and pbrt, in its simple form). It serves the
/// linear copies (linear_texture_copy.h) from memory: OpenImageIO's TextureSystem::texture() costs 1-3 us per
/// filtered call against about a tenth of that here, and camera hits on minified textures make millions of them.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "stbvh/render/texture_options.h"

namespace stbvh::render {

/// The levels of a MIP-mapped image (the first subimage's MIP levels of a file, as make_texture writes them).
class MipImage {
   public:
    /// Probes along the major axis at most (OIIO's default is 32; TextureSet used 8 with OIIO).
    static constexpr int kMaxProbes = 8;

    /// Reads every MIP level of the file at `path` (OpenImageIO) as half floats if they take at most `max_bytes`;
    /// not loaded otherwise (unreadable, too large, 3D, or no channels).
    static MipImage read(const std::string& path, size_t max_bytes);
    /// read(), or the same file read earlier in this process (by path: the files are linear copies, named by their
    /// content); the process keeps the latest images read up to `max_bytes` in all. Null if not loaded.
    /// Thread-safe.
    static std::shared_ptr<const MipImage> read_shared(const std::string& path, size_t max_bytes);

    /// False if nothing was read.
    bool loaded() const { return !levels_.empty(); }
    /// Size of level 0 and channels.
    int width() const { return levels_.empty() ? 0 : levels_[0].width; }
    int height() const { return levels_.empty() ? 0 : levels_[0].height; }
    int channels() const { return channels_; }
    int levels() const { return int(levels_.size()); }
    /// Bytes of texels held.
    size_t bytes() const;

    /// The first `n` channels (n <= 4; channels beyond the image's are 1) filtered over the footprint with
    /// derivatives (dsdx, dtdx), (dsdy, dtdy) at texture coordinates (s, t) (OpenImageIO's convention: s right, t
    /// down from the top row, 0..1 over the image), bilinear within levels, with the extension beyond the edges
    /// (Clip: black). False (out untouched) if not loaded or for non-finite or |s|, |t| >= 1e6.
    bool lookup(float s, float t, float dsdx, float dtdx, float dsdy, float dtdy, TextureExtension extension, int n,
                float* out) const;

   private:
    struct Level {
        int width = 0, height = 0;
        std::vector<uint16_t> texels;  // half floats, channels interleaved, rows top-down
    };
    void bilinear(const Level& l, float s, float t, TextureExtension e, int m, float w, float* acc) const;
    std::vector<Level> levels_;
    int channels_ = 0;
};

}  // namespace stbvh::render
