#pragma once
/// \file An equirectangular environment (Cycles' Environment Texture in a world Background):
/// radiance = colour × strength × texture(R·d) with Cycles' equirectangular mapping and a Mapping
/// node rotation R, importance sampled by luminance × sin θ over a pixel grid of at most 1024
/// columns (the image box-filtered down to the MIP level that fits), MIS-weighted against BSDFs.

#include <vector>

#include "stbvh/render/sampler.h"
#include "stbvh/render/texture.h"

namespace stbvh::render {

/// The world's environment map.
class EnvironmentMap {
   public:
    /// `texture`: the image (read through OIIO's TextureSystem for radiance); `rotation`: row-major
    /// 3x3 matrix applied to world directions before the lookup; `scale`: colour × strength.
    /// Throws std::invalid_argument if the image cannot be read.
    EnvironmentMap(const TextureDesc& texture, const float rotation[9], Vec3f scale);

    /// Radiance arriving from world direction d (unit).
    Vec3f radiance(Vec3f d) const;
    /// Sample a direction by luminance; returns its solid-angle pdf (0 if the map is black).
    Vec3f sample(Sample2 u, float& pdf) const;
    /// Solid-angle pdf with which `sample` returns d.
    float pdf(Vec3f d) const;
    /// Mean radiance over the sphere (of the sampling grid).
    Vec3f mean_radiance() const { return mean_; }

   private:
    Vec3f to_local(Vec3f d) const;
    Vec3f to_world(Vec3f d) const;
    TextureSet tex_;
    float R_[9];
    Vec3f scale_;
    int W_ = 0, H_ = 0;             ///< sampling grid
    std::vector<float> marginal_;   ///< CDF over rows (H + 1), row 0 = top (v = 1)
    std::vector<float> conditional_;///< per row CDF over columns (H × (W + 1))
    std::vector<float> weight_;     ///< per cell importance (normalized to sum 1)
    Vec3f mean_;
};

}  // namespace stbvh::render
