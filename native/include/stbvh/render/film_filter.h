#pragma once
/// \file Pixel filters by filter importance sampling (Cycles `scene/film.cpp`): every sample lands at
/// pixel + 0.5 + (dx, dy) with dx, dy drawn independently from the 1-D filter, weight 1; the pixel is
/// the plain mean of its samples.

#include <cmath>
#include <string>

#include "stbvh/render/cdf_table.h"

namespace stbvh::render {

/// Which filter.
enum class FilterType { Box, BlackmanHarris, Gaussian };

/// Parse "box", "blackman_harris", "gaussian"; throws std::invalid_argument otherwise.
inline FilterType parse_filter_type(const std::string& s) {
    if (s == "box") return FilterType::Box;
    if (s == "blackman_harris") return FilterType::BlackmanHarris;
    if (s == "gaussian") return FilterType::Gaussian;
    throw std::invalid_argument("unknown filter '" + s + "'");
}

/// A separable pixel filter sampled through an inverse-CDF table (1024 entries, as Cycles).
class PixelFilter {
   public:
    /// Box has width 1 whatever `width` says (Blender forces it); Blackman–Harris has support
    /// ±width; Gaussian exp(-8 v² / w²) truncated at ±1.5 w.
    PixelFilter(FilterType type = FilterType::BlackmanHarris, float width = 1.5f) : type_(type) {
        const double w = width;
        if (type == FilterType::Box) {
            support_ = 0.5;
            table_ = InverseCdfTable([](double) { return 1.0; }, 0.0, 0.5, 1024, true);
        } else if (type == FilterType::BlackmanHarris) {
            support_ = w;
            table_ = InverseCdfTable(
                [w](double v) {
                    const double phi = 2.0 * M_PI * (v / (2.0 * w) + 0.5);
                    return std::max(0.0, 0.35875 - 0.48829 * std::cos(phi) + 0.14128 * std::cos(2 * phi) -
                                             0.01168 * std::cos(3 * phi));
                },
                0.0, w, 1024, true);
        } else {
            support_ = 1.5 * w;
            table_ = InverseCdfTable([w](double v) { return std::exp(-8.0 * v * v / (w * w)); }, 0.0, 1.5 * w,
                                     1024, true);
        }
    }
    /// Offset from the pixel centre for a uniform number u.
    float sample(float u) const { return table_.lookup(u); }
    /// Half width of the support in pixels.
    double support() const { return support_; }
    /// The filter type.
    FilterType type() const { return type_; }

   private:
    FilterType type_;
    double support_ = 0.5;
    InverseCdfTable table_;
};

}  // namespace stbvh::render
