#pragma once
/// \file Inverse-CDF lookup tables of 1-D functions (Cycles `util_cdf_inverted`): the pixel filter
/// and the shutter curve are importance sampled through such a table, linearly interpolated.

#include <algorithm>
#include <functional>
#include <stdexcept>
#include <vector>

namespace stbvh::render {

/// A table of `size` values x(u) with u = i / (size - 1), mapping a uniform number to a sample
/// distributed like f over [lo, hi] (or over [-hi, hi] for `mirror`, f treated as even).
class InverseCdfTable {
   public:
    InverseCdfTable() = default;
    /// Tabulate f on `resolution` points of [lo, hi], build its CDF (trapezoids), invert into
    /// `size` entries. Throws std::invalid_argument when f integrates to zero or is negative.
    InverseCdfTable(const std::function<double(double)>& f, double lo, double hi, int size, bool mirror,
                    int resolution = 4096) {
        std::vector<double> xs(resolution), cdf(resolution);
        double prev = 0.0;
        for (int i = 0; i < resolution; ++i) {
            xs[i] = lo + (hi - lo) * double(i) / double(resolution - 1);
            const double fi = f(xs[i]);
            if (!(fi >= 0.0)) throw std::invalid_argument("importance function must be non-negative");
            if (i == 0) cdf[i] = 0.0;
            else cdf[i] = cdf[i - 1] + 0.5 * (prev + fi) * (xs[i] - xs[i - 1]);
            prev = fi;
        }
        const double total = cdf.back();
        if (!(total > 0.0)) throw std::invalid_argument("importance function integrates to zero");
        for (double& c : cdf) c /= total;
        table_.resize(size);
        for (int i = 0; i < size; ++i) {
            double u = double(i) / double(size - 1);
            if (mirror) u = std::abs(2.0 * u - 1.0);
            // Invert the piecewise-linear CDF (linear within an interval: small error, like Cycles).
            auto it = std::lower_bound(cdf.begin(), cdf.end(), u);
            size_t k = size_t(std::max<ptrdiff_t>(1, it - cdf.begin()));
            k = std::min(k, cdf.size() - 1);
            const double c0 = cdf[k - 1], c1 = cdf[k];
            const double t = c1 > c0 ? (u - c0) / (c1 - c0) : 0.0;
            double x = xs[k - 1] + t * (xs[k] - xs[k - 1]);
            if (mirror && double(i) / double(size - 1) < 0.5) x = -x;
            table_[i] = float(x);
        }
    }
    /// Look up u in [0, 1] with linear interpolation.
    float lookup(float u) const {
        const float s = std::clamp(u, 0.0f, 1.0f) * float(table_.size() - 1);
        const size_t i = std::min(size_t(s), table_.size() - 2);
        const float f = s - float(i);
        return table_[i] * (1.0f - f) + table_[i + 1] * f;
    }
    /// True once built.
    bool valid() const { return table_.size() >= 2; }

   private:
    std::vector<float> table_;
};

}  // namespace stbvh::render
