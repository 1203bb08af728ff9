// The cell means of an sRGB image's bilinear reconstruction, decoded: the texels of its linear MIP copy.
#include "stbvh/render/srgb_cell_mean.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>

namespace stbvh::render {

float srgb_to_linear(float c) {
    if (!(c > 0.0f)) return 0.0f;
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

namespace {

/// srgb_to_linear on [0, 1] by a table of kSteps + 1 exact values and linear interpolation between them: the
/// curve's second derivative is below 3.1 there, so the error is below 3.1 / (8 kSteps^2) = 2.3e-8.
class SrgbDecodeTable {
   public:
    SrgbDecodeTable() {
        for (int i = 0; i <= kSteps; ++i) table_[size_t(i)] = srgb_to_linear(float(double(i) / kSteps));
        table_[kSteps + 1] = table_[kSteps];
    }
    float operator()(float c) const {
        if (!(c >= 0.0f && c <= 1.0f)) return srgb_to_linear(c);
        const float x = c * kSteps;
        const int i = int(x);
        const float f = x - float(i);
        return table_[size_t(i)] + f * (table_[size_t(i) + 1] - table_[size_t(i)]);
    }

    /// operator() for c known to be in [0, 1] (up to rounding above 1): no branch, so loops of it vectorize.
    float unit(float c) const {
        const float x = c * kSteps;
        const int i = std::min(int(x), kSteps);
        const float f = x - float(i);
        return table_[size_t(i)] + f * (table_[size_t(i) + 1] - table_[size_t(i)]);
    }

   private:
    static constexpr int kSteps = 4096;
    std::array<float, kSteps + 2> table_{};
};

/// The 4 x 4 sample points of a cell, in texel-centre coordinates, fall at offsets -0.375, -0.125, 0.125, 0.375
/// from the texel's centre: the first two interpolate between the texel before and this one, the last two
/// between this one and the next, with these weights on the second of the pair.
constexpr int kSub = 4;
constexpr int kFirst[kSub] = {-1, -1, 0, 0};
constexpr float kWeight[kSub] = {0.625f, 0.875f, 0.125f, 0.375f};

const SrgbDecodeTable& decode_table() {
    static const SrgbDecodeTable table;
    return table;
}

}  // namespace

float srgb_decode_fast(float c) { return decode_table()(c); }

std::vector<float> srgb_cell_means(const float* encoded, int W, int H, int C, bool bilinear, bool periodic) {
    const SrgbDecodeTable& decode = decode_table();
    if (W < 1 || H < 1 || C < 1 || !encoded) return {};
    std::vector<float> out(encoded, encoded + size_t(W) * H * C);
    const int colour = C >= 3 ? 3 : 1;  // grey (and grey + alpha) images: channel 0
    auto wrap_x = [&](int x) { return periodic ? ((x % W) + W) % W : std::clamp(x, 0, W - 1); };
    auto wrap_y = [&](int y) { return periodic ? ((y % H) + H) % H : std::clamp(y, 0, H - 1); };
    // encoded colour values all in [0, 1] (8-bit images always): every sample point is too (a convex combination)
    bool unit_range = true;
    for (size_t k = 0; k < size_t(W) * H && unit_range; ++k)
        for (int c = 0; c < colour; ++c) {
            const float e = encoded[k * C + size_t(c)];
            unit_range = unit_range && e >= 0.0f && e <= 1.0f;
        }
    tbb::enumerable_thread_specific<std::pair<std::vector<float>, std::vector<double>>> scratch;
    tbb::parallel_for(tbb::blocked_range<int>(0, H, 16), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y) {
            if (!bilinear) {
                for (int x = 0; x < W; ++x)
                    for (int c = 0; c < colour; ++c) {
                        float& v = out[(size_t(y) * W + x) * C + size_t(c)];
                        v = decode(v);
                    }
                continue;
            }
            // The 4 sample rows of this row's cells, interpolated vertically once per column (shared by the three
            // cells each column is a neighbour of), for the columns -1 .. W (wrapped), per colour channel.
            const float* row[3];
            for (int k = 0; k < 3; ++k) row[k] = &encoded[size_t(wrap_y(y + k - 1)) * W * C];
            auto& [v, acc] = scratch.local();
            v.resize(size_t(kSub) * size_t(W + 2));
            acc.resize(size_t(W));
            for (int c = 0; c < colour; ++c) {
                for (int j = 0; j < kSub; ++j) {
                    const float* a = row[kFirst[j] + 1];
                    const float* b = row[kFirst[j] + 2];
                    const float ty = kWeight[j];
                    float* vj = &v[size_t(j) * size_t(W + 2)];
                    for (int x = -1; x <= W; ++x) {
                        const size_t i = size_t(x < 0 || x >= W ? wrap_x(x) : x) * C + size_t(c);
                        vj[x + 1] = (1 - ty) * a[i] + ty * b[i];
                    }
                }
                if (unit_range) {  // the same sums in the same order, a column at a time: vectorized
                    std::fill(acc.begin(), acc.end(), 0.0);
                    for (int j = 0; j < kSub; ++j) {
                        const float* vj = &v[size_t(j) * size_t(W + 2)];
                        for (int i = 0; i < kSub; ++i) {
                            const float* p0 = vj + (kFirst[i] + 1);
                            const float tx = kWeight[i];
                            for (int x = 0; x < W; ++x) acc[size_t(x)] += decode.unit((1 - tx) * p0[x] + tx * p0[x + 1]);
                        }
                    }
                    for (int x = 0; x < W; ++x) out[(size_t(y) * W + x) * C + size_t(c)] = float(acc[size_t(x)] / (kSub * kSub));
                    continue;
                }
                for (int x = 0; x < W; ++x) {
                    double sum = 0.0;
                    for (int j = 0; j < kSub; ++j) {
                        const float* vj = &v[size_t(j) * size_t(W + 2) + size_t(x)];  // columns x-1, x, x+1
                        for (int i = 0; i < kSub; ++i) {
                            const int q = kFirst[i] + 1;
                            const float tx = kWeight[i];
                            sum += decode((1 - tx) * vj[q] + tx * vj[q + 1]);
                        }
                    }
                    out[(size_t(y) * W + x) * C + size_t(c)] = float(sum / (kSub * kSub));
                }
            }
        }
    });
    return out;
}

}  // namespace stbvh::render
