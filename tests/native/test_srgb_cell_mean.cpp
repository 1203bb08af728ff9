// The texels of an sRGB image's linear copy (srgb_cell_means) against the definition computed directly: the
// mean over 4 x 4 points of each cell of the exact decode of the bilinear interpolation of the encoded texels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "stbvh/render/srgb_cell_mean.h"

using namespace stbvh::render;

namespace {

double exact_decode(double c) { return c <= 0.0 ? 0.0 : c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

/// The definition, point by point in double.
double reference_mean(const std::vector<float>& enc, int W, int H, int C, int x, int y, int c, bool periodic) {
    auto at = [&](int px, int py) {
        if (periodic) px = ((px % W) + W) % W, py = ((py % H) + H) % H;
        else px = std::clamp(px, 0, W - 1), py = std::clamp(py, 0, H - 1);
        return double(enc[(size_t(py) * W + px) * C + size_t(c)]);
    };
    double sum = 0.0;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
            const double fx = x + (i + 0.5) / 4 - 0.5, fy = y + (j + 0.5) / 4 - 0.5;
            const int x0 = int(std::floor(fx)), y0 = int(std::floor(fy));
            const double tx = fx - x0, ty = fy - y0;
            sum += exact_decode((1 - tx) * (1 - ty) * at(x0, y0) + tx * (1 - ty) * at(x0 + 1, y0) +
                                (1 - tx) * ty * at(x0, y0 + 1) + tx * ty * at(x0 + 1, y0 + 1));
        }
    return sum / 16.0;
}

}  // namespace

TEST(SrgbCellMean, MatchesTheDefinitionOnRandomImages) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    for (const int C : {1, 2, 3, 4})
        for (const bool periodic : {false, true}) {
            const int W = 7, H = 5;  // odd sizes: wrapping and clamping at every border
            std::vector<float> enc(size_t(W) * H * C);
            for (float& v : enc) v = std::round(u01(rng) * 255.0f) / 255.0f;
            enc[0] = 0.0f, enc[size_t(C)] = 1.0f;  // the table's two ends
            const std::vector<float> got = srgb_cell_means(enc.data(), W, H, C, true, periodic);
            const int colour = C >= 3 ? 3 : 1;
            double worst = 0.0;
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x)
                    for (int c = 0; c < C; ++c) {
                        const size_t k = (size_t(y) * W + x) * C + size_t(c);
                        const double want = c < colour ? reference_mean(enc, W, H, C, x, y, c, periodic) : enc[k];
                        worst = std::max(worst, std::fabs(got[k] - want));
                    }
            EXPECT_LT(worst, 2e-7) << "channels " << C << (periodic ? " periodic" : " clamped");
        }
}

TEST(SrgbCellMean, ClosestDecodesEachTexelAndKeepsAlpha) {
    const std::vector<float> enc = {0.0f, 0.02f, 0.5f, 0.25f, 1.0f, 0.7f, 1.5f, 0.9f};  // 2 RGBA texels
    const std::vector<float> got = srgb_cell_means(enc.data(), 2, 1, 4, false, false);
    for (int k : {0, 1, 2, 4, 5, 6})  // the table's interpolation error plus float rounding
        EXPECT_NEAR(got[size_t(k)], exact_decode(enc[size_t(k)]), 3e-8 + 2e-7 * exact_decode(enc[size_t(k)])) << k;
    EXPECT_EQ(got[3], 0.25f);
    EXPECT_EQ(got[7], 0.9f);
    EXPECT_FLOAT_EQ(srgb_to_linear(1.5f), float(exact_decode(1.5)));  // outside the table: exact
}
