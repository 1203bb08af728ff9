// MipImage, the linear copies' levels in memory: the levels as written, constant images constant at every
// footprint, agreement with OpenImageIO's TextureSystem::texture() on the same file and footprints (the filter it
// replaces), and its cost per lookup against OIIO's (printed; asserted only to be lower).
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "stbvh/render/linear_texture_copy.h"
#include "stbvh/render/mip_image.h"
#include "stbvh/render/srgb_cell_mean.h"

using namespace stbvh::render;

namespace {

/// An N x N 8-bit RGB PNG: smooth waves plus some texel noise, or one value.
std::string write_png(const std::string& name, int N, bool uniform) {
    const std::string path = ::testing::TempDir() + name + ".png";
    std::vector<float> px(size_t(N) * N * 3);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> noise(-0.08f, 0.08f);
    for (int y = 0; y < N; ++y)
        for (int x = 0; x < N; ++x)
            for (int c = 0; c < 3; ++c)
                px[(size_t(y) * N + x) * 3 + c] =
                    uniform ? 0.6f
                            : std::clamp(0.5f + 0.3f * std::sin(0.11f * float(x) * float(c + 1)) *
                                                    std::cos(0.07f * float(y)) + noise(rng), 0.0f, 1.0f);
    auto out = OIIO::ImageOutput::create(path);
    EXPECT_TRUE(out && out->open(path, OIIO::ImageSpec(N, N, 3, OIIO::TypeDesc::UINT8)));
    out->write_image(OIIO::TypeDesc::FLOAT, px.data());
    out->close();
    return path;
}

/// The linear copy of `png` (periodic, bilinear) in a disk cache of this test only.
std::string copy_of(const std::string& png) {
    const std::string dir = ::testing::TempDir() + "mip_cache_" + std::to_string(::getpid());
    ::setenv("STBVH_TEXTURE_CACHE", dir.c_str(), 1);
    const std::string lin = linear_texture_copy(png, true, true);
    ::unsetenv("STBVH_TEXTURE_CACHE");
    return lin;
}

struct Footprint {
    float s, t, dsdx, dtdx, dsdy, dtdy;
};

std::vector<Footprint> footprints(int count, int N) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<Footprint> f;
    for (int i = 0; i < count; ++i) {
        const float size = std::exp2(u(rng) * 7.0f) / float(N);  // 1 .. 128 texels
        const float aniso = 1.0f + 7.0f * u(rng) * u(rng);        // up to 8:1
        const float a = 6.2831853f * u(rng);
        f.push_back({u(rng), u(rng), size * aniso * std::cos(a), size * aniso * std::sin(a), -size * std::sin(a),
                     size * std::cos(a)});
    }
    return f;
}

}  // namespace

TEST(MipImage, LevelsOfTheLinearCopy) {
    const std::string lin = copy_of(write_png("mip_levels", 64, false));
    ASSERT_FALSE(lin.empty());
    const MipImage m = MipImage::read(lin, size_t(1) << 30);
    ASSERT_TRUE(m.loaded());
    EXPECT_EQ(m.width(), 64);
    EXPECT_EQ(m.channels(), 3);
    EXPECT_EQ(m.levels(), 7);  // 64, 32, ..., 1
    EXPECT_FALSE(MipImage::read(lin, 1000).loaded());  // over the budget
    EXPECT_FALSE(MipImage::read(::testing::TempDir() + "no_such.exr", size_t(1) << 30).loaded());
    EXPECT_EQ(MipImage::read_shared(lin, size_t(1) << 30), MipImage::read_shared(lin, size_t(1) << 30));
}

TEST(MipImage, ConstantImageIsConstantAtEveryFootprint) {
    const std::string lin = copy_of(write_png("mip_uniform", 32, true));
    const MipImage m = MipImage::read(lin, size_t(1) << 30);
    ASSERT_TRUE(m.loaded());
    const float expect = srgb_to_linear(std::round(0.6f * 255.0f) / 255.0f);
    for (const Footprint& f : footprints(500, 32))
        for (TextureExtension e : {TextureExtension::Repeat, TextureExtension::Extend, TextureExtension::Mirror}) {
            float out[4] = {0, 0, 0, 0};
            ASSERT_TRUE(m.lookup(f.s, f.t, f.dsdx, f.dtdx, f.dsdy, f.dtdy, e, 4, out));
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(out[c], expect, 1e-3f);
            EXPECT_EQ(out[3], 1.0f);  // a channel the image lacks
        }
    float out[3];
    EXPECT_FALSE(m.lookup(NAN, 0.5f, 0.1f, 0, 0, 0.1f, TextureExtension::Repeat, 3, out));
    EXPECT_FALSE(m.lookup(0.5f, 0.5f, INFINITY, 0, 0, 0.1f, TextureExtension::Repeat, 3, out));
}

TEST(MipImage, AgreesWithOiioFilteredLookupsAndCostsLess) {
    const int N = 512;
    const std::string lin = copy_of(write_png("mip_waves", N, false));
    const MipImage m = MipImage::read(lin, size_t(1) << 30);
    ASSERT_TRUE(m.loaded());
    OIIO::TextureSystem* ts = OIIO::TextureSystem::create(false);
    const OIIO::ustring name(lin);
    OIIO::TextureOpt opt;
    opt.swrap = opt.twrap = OIIO::TextureOpt::WrapPeriodic;
    opt.interpmode = OIIO::TextureOpt::InterpBilinear;
    opt.anisotropic = MipImage::kMaxProbes;  // TextureSet's setting with OIIO
    const std::vector<Footprint> fs = footprints(4000, N);
    double diff = 0.0, spread = 0.0, mean_oiio = 0.0, mean_mip = 0.0;
    std::vector<float> ref(fs.size() * 3), got(fs.size() * 3);
    for (size_t i = 0; i < fs.size(); ++i) {
        const Footprint& f = fs[i];
        ASSERT_TRUE(ts->texture(name, opt, f.s, f.t, f.dsdx, f.dtdx, f.dsdy, f.dtdy, 3, &ref[i * 3]));
        ASSERT_TRUE(m.lookup(f.s, f.t, f.dsdx, f.dtdx, f.dsdy, f.dtdy, TextureExtension::Repeat, 3, &got[i * 3]));
        for (int c = 0; c < 3; ++c) {
            mean_oiio += ref[i * 3 + c], mean_mip += got[i * 3 + c];
            diff += std::fabs(ref[i * 3 + c] - got[i * 3 + c]);
        }
    }
    const double n = double(fs.size() * 3);
    mean_oiio /= n, mean_mip /= n, diff /= n;
    for (size_t i = 0; i < ref.size(); ++i) spread += std::fabs(ref[i] - mean_oiio);
    spread /= n;
    std::printf("filtered lookups: mean OIIO %.4f, MipImage %.4f; mean |difference| %.4f against a mean |deviation| "
                "of %.4f\n", mean_oiio, mean_mip, diff, spread);
    EXPECT_NEAR(mean_mip, mean_oiio, 0.003);
    EXPECT_LT(diff, 0.25 * spread);
    // cost per lookup, the same footprints again
    auto time = [&](auto&& f) {
        const auto t0 = std::chrono::steady_clock::now();
        for (int r = 0; r < 25; ++r) f();
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / (25.0 * double(fs.size()));
    };
    float sink = 0.0f;
    const double t_oiio = time([&] {
        float o[3];
        for (const Footprint& f : fs) ts->texture(name, opt, f.s, f.t, f.dsdx, f.dtdx, f.dsdy, f.dtdy, 3, o), sink += o[0];
    });
    const double t_mip = time([&] {
        float o[3];
        for (const Footprint& f : fs)
            m.lookup(f.s, f.t, f.dsdx, f.dtdx, f.dsdy, f.dtdy, TextureExtension::Repeat, 3, o), sink += o[0];
    });
    std::printf("per filtered lookup: OIIO %.0f ns, MipImage %.0f ns (%.1fx) [%g]\n", t_oiio * 1e9, t_mip * 1e9,
                t_oiio / t_mip, double(sink));
    EXPECT_LT(t_mip, t_oiio);
    OIIO::TextureSystem::destroy(ts);
}
