// Linear copies of sRGB images: made once per process for each image content and options, found again for
// the same bytes under another path, made anew when the image's bytes change.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "test_images.h"
#include "stbvh/render/linear_texture_copy.h"
#include "stbvh/render/srgb_cell_mean.h"
#include "stbvh/render/texture.h"

using namespace stbvh::render;

TEST(LinearTextureCopy, MadeOncePerImageContentAndOptions) {
    // a disk cache of this run only: copies left by earlier runs would be found, not made
    const std::string cache_dir = ::testing::TempDir() + "stbvh_texture_cache_" + std::to_string(::getpid());
    std::filesystem::remove_all(cache_dir);
    ::setenv("STBVH_TEXTURE_CACHE", cache_dir.c_str(), 1);
    const std::string a = ::testing::TempDir() + "copy_a.png", b = ::testing::TempDir() + "copy_b.png";
    write_uniform_png(a, 0.5f);
    std::filesystem::copy_file(a, b, std::filesystem::copy_options::overwrite_existing);
    const int before = linear_texture_copies_made();
    const std::string ca = linear_texture_copy(a, true, true);
    ASSERT_FALSE(ca.empty());
    EXPECT_TRUE(std::filesystem::exists(ca));
    EXPECT_EQ(linear_texture_copy(a, true, true), ca);   // the same image again: found
    EXPECT_EQ(linear_texture_copy(b, true, true), ca);   // the same bytes under another path: found
    EXPECT_EQ(linear_texture_copies_made(), before + 1);
    EXPECT_NE(linear_texture_copy(a, true, false), ca);  // other options: another copy
    EXPECT_EQ(linear_texture_copies_made(), before + 2);
    write_uniform_png(b, 0.25f);                                  // the file changed: a new copy of its new bytes
    const std::string cb = linear_texture_copy(b, true, true);
    EXPECT_NE(cb, ca);
    EXPECT_EQ(linear_texture_copies_made(), before + 3);
    EXPECT_EQ(linear_texture_copy(::testing::TempDir() + "no_such_image.png", true, true), "");
    // and a set built twice reads the copy, and sees the new bytes
    TextureDesc d;
    d.path = b;
    const float wide = 2.0f;  // the coarsest level: the linear copy
    const float v1 = TextureSet({d}, 64.0f, true).lookup(0, 0.5f, 0.5f, wide, 0.0f, 0.0f, wide).color.x;
    const float v2 = TextureSet({d}, 64.0f, true).lookup(0, 0.5f, 0.5f, wide, 0.0f, 0.0f, wide).color.x;
    EXPECT_EQ(linear_texture_copies_made(), before + 3);
    EXPECT_EQ(v1, v2);
    EXPECT_NEAR(v1, srgb_to_linear(std::round(0.25f * 255.0f) / 255.0f), 2e-3);
    EXPECT_EQ(ca.rfind(cache_dir, 0), 0u);  // the copies are entries of the disk cache
    ::unsetenv("STBVH_TEXTURE_CACHE");
    std::filesystem::remove_all(cache_dir);
}
