#pragma once
/// \file Image textures through OpenImageIO's shared TextureSystem (tile cache bounded in memory, MIP-maps
/// made on demand, filtered lookups with the node's interpolation and extension). Lookups take
/// Blender's UV convention (v up); sRGB images are decoded to linear after the filtered lookup.
/// The MIP level (and OIIO's anisotropic filter) follows the UV derivatives across the pixel
/// footprint; without them (0) a lookup reads the finest level: for Closest and Linear from the image's
/// texels held in memory (texel_image.h; within the same memory budget again), as Cycles reads images.

#include <memory>
#include <string>
#include <vector>

#include "stbvh/math/vec.h"
#include "stbvh/render/texture_options.h"

namespace stbvh::render {


/// One image as the node reads it.
struct TextureDesc {
    std::string path;
    bool srgb = true;  ///< colour space sRGB (else Non-Color / linear: values as stored)
    TextureInterpolation interpolation = TextureInterpolation::Linear;
    TextureExtension extension = TextureExtension::Repeat;
};

/// A texture lookup: linear colour and alpha (1 for images without alpha).
struct TexelValue {
    Vec3f color;
    float alpha = 1.0f;
};

/// The textures of a render, sharing one TextureSystem.
class TextureSet {
   public:
    TextureSet();
    /// Opens every image (throws std::invalid_argument naming the first that cannot be read).
    /// `linear_mips`: sRGB images also get a linear copy for minified lookups (linear_texture_copy.h: made once
    /// per process for each image content), whose texels are the cell means of Cycles' full-resolution
    /// reconstruction (bilinear in encoded values, then decoded), so MIP levels keep Cycles' mean;
    /// magnified lookups always interpolate encoded texels and decode after, as Cycles does.
    /// `footprints` false: every lookup is a point lookup of the finest level (the UV derivatives are ignored), as
    /// Cycles reads image textures, while the renderer may still carry ray differentials for Bump nodes.
    explicit TextureSet(std::vector<TextureDesc> textures, float max_memory_mb = 256.0f, bool linear_mips = false,
                        bool footprints = true);
    ~TextureSet();
    TextureSet(TextureSet&&) noexcept;
    TextureSet& operator=(TextureSet&&) noexcept;

    /// Number of textures.
    size_t size() const { return descs_.size(); }
    /// Filtered value of texture `index` at Blender UV (u, v) with the UV derivatives over the pixel
    /// footprint (pbrt's and OIIO's dsdx, dtdx, dsdy, dtdy; 0 = finest level); black for a bad index.
    TexelValue lookup(int index, float u, float v, float dudx = 0.0f, float dvdx = 0.0f, float dudy = 0.0f,
                      float dvdy = 0.0f) const;

   private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::vector<TextureDesc> descs_;
    std::vector<int> channels_;
    bool footprints_ = true;
};

}  // namespace stbvh::render
