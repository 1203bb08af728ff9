#pragma once
/// \file Shutter curve: ray times over the normalized shutter [0, 1], uniform by default or
/// distributed like a user curve (Cycles samples the curve at 256 points and inverts its CDF).

#include <stdexcept>
#include <vector>

#include "stbvh/render/cdf_table.h"

namespace stbvh::render {

/// Maps a uniform number to a shutter time.
class Shutter {
   public:
    /// Uniform shutter.
    Shutter() = default;
    /// Shutter weighted by `curve`: weights at equidistant times 0, 1/(n-1), ..., 1, linearly
    /// interpolated (n >= 2; all >= 0, not all 0). Throws std::invalid_argument otherwise.
    explicit Shutter(const std::vector<float>& curve) {
        if (curve.empty()) return;
        if (curve.size() < 2) throw std::invalid_argument("shutter curve needs at least 2 weights");
        std::vector<float> c = curve;
        table_ = InverseCdfTable(
            [c](double t) {
                const double s = t * double(c.size() - 1);
                const size_t i = std::min(size_t(s), c.size() - 2);
                const double f = s - double(i);
                return double(c[i]) * (1.0 - f) + double(c[i + 1]) * f;
            },
            0.0, 1.0, 256, false);
    }
    /// Time for a uniform number u in [0, 1).
    float time(float u) const { return table_.valid() ? std::clamp(table_.lookup(u), 0.0f, 1.0f) : u; }

   private:
    InverseCdfTable table_;
};

}  // namespace stbvh::render
