#pragma once
// Small image files for the texture tests.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <string>
#include <vector>

/// Writes an N x N 8-bit RGB PNG of one value at `path`.
inline void write_uniform_png(const std::string& path, float value, int N = 16) {
    std::vector<float> px(size_t(N) * N * 3, value);
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out && out->open(path, OIIO::ImageSpec(N, N, 3, OIIO::TypeDesc::UINT8)));
    out->write_image(OIIO::TypeDesc::FLOAT, px.data());
    out->close();
}
