// Image textures: TextureSet lookups against known texels and against OpenImageIO's own
// TextureSystem::texture() for the same coordinates and options.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "stbvh/render/texture.h"

using namespace stbvh;
using namespace stbvh::render;

namespace {

/// A W x H RGBA float EXR with texel (x, y) = (x / W, y / H, 0.25, alpha pattern), rows top-down.
std::string write_test_image(const std::string& name, int W, int H, bool exr = true) {
    const std::string path = ::testing::TempDir() + name + (exr ? ".exr" : ".png");
    std::vector<float> px(size_t(W) * H * 4);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            float* p = &px[(size_t(y) * W + x) * 4];
            p[0] = float(x) / W;
            p[1] = float(y) / H;
            p[2] = 0.25f;
            p[3] = (x + y) % 2 ? 1.0f : 0.5f;
        }
    auto out = OIIO::ImageOutput::create(path);
    OIIO::ImageSpec spec(W, H, 4, exr ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
    EXPECT_TRUE(out && out->open(path, spec));
    out->write_image(OIIO::TypeDesc::FLOAT, px.data());
    out->close();
    return path;
}

float srgb_decode(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

}  // namespace

// Closest interpolation at texel centres returns the texels; Blender's v runs up from the bottom.
TEST(Texture, ClosestReturnsTexelsWithBlenderUV) {
    const int W = 8, H = 4;
    TextureDesc d;
    d.path = write_test_image("tex_closest", W, H);
    d.srgb = false;
    d.interpolation = TextureInterpolation::Closest;
    const TextureSet ts({d});
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const float u = (x + 0.5f) / W, v = 1.0f - (y + 0.5f) / H;  // row y from the top
            const TexelValue t = ts.lookup(0, u, v);
            EXPECT_FLOAT_EQ(t.color.x, float(x) / W);
            EXPECT_FLOAT_EQ(t.color.y, float(y) / H);
            EXPECT_FLOAT_EQ(t.color.z, 0.25f);
            EXPECT_FLOAT_EQ(t.alpha, (x + y) % 2 ? 1.0f : 0.5f);
        }
}

// Linear interpolation halfway between texel centres averages them; Repeat wraps, Clip is black
// and transparent outside [0, 1], Extend clamps.
TEST(Texture, LinearAndExtensions) {
    const int W = 8, H = 4;
    TextureDesc d;
    d.path = write_test_image("tex_linear", W, H);
    d.srgb = false;
    TextureDesc clip = d, extend = d;
    clip.extension = TextureExtension::Clip;
    extend.extension = TextureExtension::Extend;
    const TextureSet ts({d, clip, extend});
    const float v = 1.0f - 1.5f / H;
    EXPECT_NEAR(ts.lookup(0, 3.0f / W, v).color.x, 2.5f / W, 1e-5f);  // between texels 2 and 3
    EXPECT_NEAR(ts.lookup(0, 1.0f + 3.0f / W, v).color.x, 2.5f / W, 1e-5f);
    EXPECT_NEAR(ts.lookup(1, 1.5f, v).alpha, 0.0f, 1e-6f);
    EXPECT_NEAR(ts.lookup(1, 1.5f, v).color.x, 0.0f, 1e-6f);
    EXPECT_NEAR(ts.lookup(2, 1.5f, v).color.x, float(W - 1) / W, 1e-5f);
}

// An 8-bit sRGB image is decoded to linear; Non-Color keeps the stored values.
TEST(Texture, SrgbDecoding) {
    TextureDesc d;
    d.path = write_test_image("tex_srgb", 8, 4, false);
    d.interpolation = TextureInterpolation::Closest;
    TextureDesc raw = d;
    raw.srgb = false;
    const TextureSet ts({d, raw});
    const float u = 5.5f / 8, v = 1.0f - 0.5f / 4;
    const float stored = std::round(5.0f / 8 * 255.0f) / 255.0f;
    EXPECT_NEAR(ts.lookup(1, u, v).color.x, stored, 1e-6f);
    EXPECT_NEAR(ts.lookup(0, u, v).color.x, srgb_decode(stored), 1e-6f);
}

// Random coordinates and every interpolation: the same values as OIIO's texture() with the
// options the node maps to (t = 1 - v).
// Point lookups (zero footprint) against OIIO's own texture() call: every interpolation and extension, on a float
// EXR and an 8-bit PNG (Closest and Linear come from the texels held in memory, Cubic and Smart from OIIO).
TEST(Texture, MatchesOiioTextureCall) {
    const TextureInterpolation modes[] = {TextureInterpolation::Closest, TextureInterpolation::Linear,
                                          TextureInterpolation::Cubic, TextureInterpolation::Smart};
    const OIIO::TextureOpt::InterpMode oiio_modes[] = {OIIO::TextureOpt::InterpClosest, OIIO::TextureOpt::InterpBilinear,
                                                       OIIO::TextureOpt::InterpBicubic, OIIO::TextureOpt::InterpSmartBicubic};
    const TextureExtension extensions[] = {TextureExtension::Repeat, TextureExtension::Extend, TextureExtension::Clip,
                                           TextureExtension::Mirror};
    const OIIO::TextureOpt::Wrap oiio_wraps[] = {OIIO::TextureOpt::WrapPeriodic, OIIO::TextureOpt::WrapClamp,
                                                 OIIO::TextureOpt::WrapBlack, OIIO::TextureOpt::WrapMirror};
    OIIO::TextureSystem* ref = OIIO::TextureSystem::create(false);
    for (const bool exr : {true, false}) {
        TextureDesc d;
        d.path = write_test_image(exr ? "tex_oiio" : "tex_oiio8", 16, 8, exr);
        d.srgb = false;
        std::vector<TextureDesc> descs;
        for (TextureExtension e : extensions)
            for (TextureInterpolation m : modes) {
                descs.push_back(d);
                descs.back().interpolation = m;
                descs.back().extension = e;
            }
        const TextureSet ts(descs);
        std::mt19937 rng(3);
        std::uniform_real_distribution<float> U(-1.5f, 2.5f);
        for (int e = 0; e < 4; ++e)
            for (int i = 0; i < 4; ++i) {
                OIIO::TextureOpt opt;
                opt.swrap = opt.twrap = oiio_wraps[e];
                opt.interpmode = oiio_modes[i];
                opt.fill = 1.0f;
                for (int k = 0; k < 200; ++k) {
                    const float u = k == 0 ? 0.0f : U(rng), v = k == 0 ? 1.0f : U(rng);
                    float r[4];
                    ASSERT_TRUE(ref->texture(OIIO::ustring(d.path), opt, u, 1.0f - v, 0, 0, 0, 0, 4, r));
                    if (extensions[e] == TextureExtension::Clip && (u < 0.0f || u > 1.0f || v < 0.0f || v > 1.0f))
                        r[3] = 0.0f;  // Cycles' Clip: transparent outside the image
                    const TexelValue t = ts.lookup(e * 4 + i, u, v);
                    const std::string where = (exr ? "exr" : "png") + std::string(" extension ") + std::to_string(e) +
                                              " interpolation " + std::to_string(i) + " at " + std::to_string(u) + ", " +
                                              std::to_string(v);
                    EXPECT_NEAR(t.color.x, r[0], 1e-6f) << where;
                    EXPECT_NEAR(t.color.y, r[1], 1e-6f) << where;
                    EXPECT_NEAR(t.color.z, r[2], 1e-6f) << where;
                    EXPECT_NEAR(t.alpha, r[3], 1e-6f) << where;
                }
            }
    }
    OIIO::TextureSystem::destroy(ref);
}

TEST(Texture, MissingFileIsAnError) {
    TextureDesc d;
    d.path = "/nonexistent/stbvh_missing.png";
    EXPECT_THROW(TextureSet({d}), std::invalid_argument);
}

// MIP filtering over a wide footprint keeps the mean of the decoded image: sRGB images are decoded
// to linear before their MIP levels are made (linear_mips), while filtering the encoded values would
// darken a checker (Jensen). Footprint 0 still reads the finest level.
TEST(Texture, LinearMipsKeepTheMeanOfAnSrgbChecker) {
    const int N = 32;
    const std::string path = ::testing::TempDir() + std::string("tex_checker.png");
    std::vector<float> px(size_t(N) * N * 4);
    double mean_linear = 0.0;
    for (int y = 0; y < N; ++y)
        for (int x = 0; x < N; ++x) {
            float* p = &px[(size_t(y) * N + x) * 4];
            p[0] = p[1] = p[2] = ((x / 4 + y / 4) % 2) ? 0.85f : 0.15f;
            p[3] = 1.0f;
            mean_linear += srgb_decode(std::round(p[0] * 255.0f) / 255.0f);
        }
    mean_linear /= double(N) * N;
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out && out->open(path, OIIO::ImageSpec(N, N, 4, OIIO::TypeDesc::UINT8)));
    out->write_image(OIIO::TypeDesc::FLOAT, px.data());
    out->close();
    TextureDesc d;
    d.path = path;
    d.srgb = true;
    d.interpolation = TextureInterpolation::Closest;  // the mean of the decoded texels (Linear: see below)
    const TextureSet lin({d}, 64.0f, true), enc({d}, 64.0f, false);
    const float wide = 2.0f;  // a footprint of two whole images: the coarsest level
    const float m_lin = lin.lookup(0, 0.3f, 0.6f, wide, 0.0f, 0.0f, wide).color.x;
    const float m_enc = enc.lookup(0, 0.3f, 0.6f, wide, 0.0f, 0.0f, wide).color.x;
    std::printf("checker mean: linear %.4f, linear MIPs %.4f, encoded MIPs %.4f\n", mean_linear, m_lin, m_enc);
    EXPECT_NEAR(m_lin, mean_linear, 0.01);
    EXPECT_LT(m_enc, mean_linear - 0.05);  // what filtering encoded values does
    // intermediate levels, averaged over many positions: the mean again (anisotropic footprints too)
    for (float f : {1.5f / N, 4.0f / N, 9.0f / N})
        for (float aniso : {1.0f, 6.0f}) {
            double sum = 0.0;
            const int K = 64;
            for (int i = 0; i < K; ++i)
                for (int j = 0; j < K; ++j)
                    sum += lin.lookup(0, (i + 0.37f) / K, (j + 0.71f) / K, f, 0.0f, 0.0f, f * aniso).color.x;
            std::printf("footprint %.3f x %.1f: mean %.4f\n", f, aniso, sum / (K * K));
            EXPECT_NEAR(sum / (K * K), mean_linear, 0.01) << "footprint " << f << " anisotropy " << aniso;
        }
    // Linear interpolation: minified lookups keep the mean of the finest level's reconstruction
    d.interpolation = TextureInterpolation::Linear;
    const TextureSet bl({d}, 64.0f, true), bl_enc({d}, 64.0f, false);
    double fine = 0.0, coarse = 0.0;
    for (int i = 0; i < 128; ++i)
        for (int j = 0; j < 128; ++j) {
            fine += bl_enc.lookup(0, (i + 0.5f) / 128, (j + 0.5f) / 128).color.x;
            coarse += bl.lookup(0, (i + 0.5f) / 128, (j + 0.5f) / 128, 8.0f / N, 0.0f, 0.0f, 8.0f / N).color.x;
        }
    std::printf("bilinear reconstruction mean %.4f, its linear MIPs %.4f\n", fine / (128 * 128), coarse / (128 * 128));
    EXPECT_NEAR(coarse / (128 * 128), fine / (128 * 128), 0.005);
    // finest level at a texel centre: both decode the texel
    const float t_lin = lin.lookup(0, 0.5f / N, 1.0f - 0.5f / N).color.x;
    const float t_enc = enc.lookup(0, 0.5f / N, 1.0f - 0.5f / N).color.x;
    EXPECT_NEAR(t_lin, t_enc, 1e-3);
}

// footprints = false (Texture Filtering off): the derivatives are ignored, every lookup reads the finest level.
TEST(Texture, WithoutFootprintsEveryLookupIsAPointLookup) {
    TextureDesc d;
    d.path = write_test_image("tex_nofootprint", 16, 16);
    d.srgb = false;
    const TextureSet point({d}, 64.0f, false, false), filtered({d}, 64.0f, false, true);
    for (float u : {0.1f, 0.37f, 0.8f}) {
        const TexelValue a = point.lookup(0, u, 0.6f, 0.5f, 0.0f, 0.0f, 0.5f);  // a footprint of 8 texels
        const TexelValue b = point.lookup(0, u, 0.6f);
        const TexelValue c = filtered.lookup(0, u, 0.6f, 0.5f, 0.0f, 0.0f, 0.5f);
        EXPECT_EQ(a.color.x, b.color.x);
        EXPECT_EQ(a.alpha, b.alpha);
        EXPECT_NE(a.alpha, c.alpha);  // filtered over the footprint: the alpha checker averaged
    }
}
