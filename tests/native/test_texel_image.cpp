// Images held in memory for point lookups: shared within the process by file content, within a byte budget.
// (Their lookups against OpenImageIO's are in test_texture.cpp, MatchesOiioTextureCall.)
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "test_images.h"
#include "stbvh/render/texel_image.h"

using namespace stbvh::render;

namespace {

std::string write_png(const std::string& name, float value) {
    const std::string path = ::testing::TempDir() + name;
    write_uniform_png(path, value, 8);
    return path;
}

}  // namespace

TEST(TexelImage, SharedByContentWithinTheBudget) {
    const std::string a = write_png("texel_a.png", 0.5f), b = ::testing::TempDir() + "texel_b.png";
    std::filesystem::copy_file(a, b, std::filesystem::copy_options::overwrite_existing);
    const size_t budget = 1 << 20;
    const auto ia = TexelImage::read_shared(a, budget, budget);
    ASSERT_TRUE(ia && ia->loaded());
    EXPECT_EQ(ia->bytes(), 8u * 8u * 3u);
    EXPECT_EQ(TexelImage::read_shared(b, budget, budget), ia);  // the same bytes under another path
    float rgb[3];
    ASSERT_TRUE(ia->lookup(0.3f, 0.6f, TextureInterpolation::Linear, TextureExtension::Repeat, 3, rgb));
    EXPECT_NEAR(rgb[0], 128.0f / 255.0f, 1e-6f);
    write_png("texel_b.png", 0.25f);  // changed bytes: read again
    const auto ib = TexelImage::read_shared(b, budget, budget);
    ASSERT_TRUE(ib);
    EXPECT_NE(ib, ia);
    ASSERT_TRUE(ib->lookup(0.3f, 0.6f, TextureInterpolation::Closest, TextureExtension::Clip, 3, rgb));
    EXPECT_NEAR(rgb[0], 64.0f / 255.0f, 1e-6f);
    EXPECT_FALSE(TexelImage::read_shared(a, 10, budget));  // larger than its allowance: not held
    // a budget of nothing keeps nothing: the same file is read anew
    const auto c1 = TexelImage::read_shared(write_png("texel_c.png", 0.75f), budget, 0);
    const auto c2 = TexelImage::read_shared(::testing::TempDir() + "texel_c.png", budget, 0);
    ASSERT_TRUE(c1 && c2);
    EXPECT_NE(c1, c2);
    EXPECT_FALSE(TexelImage::read_shared(::testing::TempDir() + "no_such_texel.png", budget, budget));
    EXPECT_FALSE(ia->lookup(2e6f, 0.5f, TextureInterpolation::Linear, TextureExtension::Repeat, 3, rgb));
    EXPECT_FALSE(ia->lookup(0.5f, 0.5f, TextureInterpolation::Cubic, TextureExtension::Repeat, 3, rgb));
}
