// An image's finest level in memory for point lookups (Closest and Linear, every extension).
#include "stbvh/render/texel_image.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <fstream>
#include <functional>
#include <iterator>
#include <mutex>
#include <utility>

namespace stbvh::render {

namespace {

/// Texel index `i` of a row or column of `n` texels under the extension; -1 = outside (Clip: black).
inline int wrap(int i, int n, TextureExtension e) {
    if (i >= 0 && i < n) return i;
    switch (e) {
        case TextureExtension::Repeat: i %= n; return i < 0 ? i + n : i;
        case TextureExtension::Extend: return i < 0 ? 0 : n - 1;
        case TextureExtension::Clip: return -1;
        case TextureExtension::Mirror: {
            i %= 2 * n;
            if (i < 0) i += 2 * n;
            return i < n ? i : 2 * n - 1 - i;
        }
    }
    return -1;
}

}  // namespace

TexelImage TexelImage::read(const std::string& path, size_t max_bytes) {
    // Straight from the file (ImageInput), not through an ImageBuf: that would be backed by the process's shared
    // ImageCache, which keeps its own copy of an untiled image's pixels (one whole-image tile) beside these texels
    // until the cache is invalidated (issue 21: tens of MB at the render's start on a textured scene).
    TexelImage im;
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
        (void)OIIO::geterror();
        return im;
    }
    const OIIO::ImageSpec spec = in->spec();
    const bool bytes = spec.format == OIIO::TypeDesc::UINT8;
    const size_t n = size_t(std::max(spec.width, 0)) * size_t(std::max(spec.height, 0)) * size_t(std::max(spec.nchannels, 0));
    if (spec.width < 1 || spec.height < 1 || spec.nchannels < 1 || spec.depth > 1 ||
        n * (bytes ? 1 : sizeof(float)) > max_bytes)
        return im;
    bool ok;
    if (bytes) {
        im.bytes_.resize(n);
        ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, im.bytes_.data());
    } else {
        im.floats_.resize(n);
        ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, im.floats_.data());
    }
    if (!ok) {
        (void)in->geterror();
        return TexelImage();
    }
    in->close();
    im.width_ = spec.width, im.height_ = spec.height, im.channels_ = spec.nchannels;
    return im;
}

std::shared_ptr<const TexelImage> TexelImage::read_shared(const std::string& path, size_t max_bytes,
                                                          size_t keep_bytes) {
    struct Entry {
        size_t size, hash;
        std::shared_ptr<const TexelImage> image;
    };
    static std::mutex mutex;
    static std::deque<Entry> kept;  // oldest first
    std::ifstream in(path, std::ios::binary);
    if (!in) return nullptr;
    const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t hash = std::hash<std::string>{}(file);
    {
        std::lock_guard<std::mutex> lock(mutex);
        for (const Entry& e : kept)
            if (e.size == file.size() && e.hash == hash && e.image->bytes() <= max_bytes) return e.image;
    }
    auto image = std::make_shared<const TexelImage>(read(path, max_bytes));
    if (!image->loaded()) return nullptr;
    std::lock_guard<std::mutex> lock(mutex);
    kept.push_back({file.size(), hash, image});
    size_t total = 0;
    for (const Entry& e : kept) total += e.image->bytes();
    while (total > keep_bytes && !kept.empty()) {
        total -= kept.front().image->bytes();
        kept.pop_front();
    }
    return image;
}

bool TexelImage::lookup(float s, float t, TextureInterpolation interpolation, TextureExtension extension, int n,
                        float* out) const {
    if (!(std::fabs(s) < 1e6f && std::fabs(t) < 1e6f) || !serves(interpolation) || !loaded()) return false;
    const int m = std::min(n, channels_);
    for (int c = m; c < n; ++c) out[c] = 1.0f;  // as OpenImageIO's fill for channels the image lacks
    if (interpolation == TextureInterpolation::Closest) {
        // the nearest texel centre, a tie going to the lower texel (as OpenImageIO)
        auto nearest = [](float f) {
            const float f0 = std::floor(f - 0.5f);
            return int(f0) + (f - 0.5f - f0 > 0.5f ? 1 : 0);
        };
        const int x = wrap(nearest(s * float(width_)), width_, extension);
        const int y = wrap(nearest(t * float(height_)), height_, extension);
        for (int c = 0; c < m; ++c) out[c] = x < 0 || y < 0 ? 0.0f : texel(x, y, c);
        return true;
    }
    // bilinear between texel centres, as OpenImageIO: s W - 1/2 splits into a texel and a fraction
    const float fs = s * float(width_) - 0.5f, ft = t * float(height_) - 0.5f;
    const float x0f = std::floor(fs), y0f = std::floor(ft);
    const float ws = fs - x0f, wt = ft - y0f;
    const int x0 = wrap(int(x0f), width_, extension), x1 = wrap(int(x0f) + 1, width_, extension);
    const int y0 = wrap(int(y0f), height_, extension), y1 = wrap(int(y0f) + 1, height_, extension);
    if (!bytes_.empty() && x0 >= 0 && x1 >= 0 && y0 >= 0 && y1 >= 0) {
        // 8-bit texels inside the image (or wrapped into it): the four texels' rows addressed once, the same
        // arithmetic as below
        const size_t row = size_t(width_) * size_t(channels_), ch = size_t(channels_);
        const uint8_t* r0 = bytes_.data() + size_t(y0) * row;
        const uint8_t* r1 = bytes_.data() + size_t(y1) * row;
        const uint8_t *p00 = r0 + size_t(x0) * ch, *p10 = r0 + size_t(x1) * ch;
        const uint8_t *p01 = r1 + size_t(x0) * ch, *p11 = r1 + size_t(x1) * ch;
        constexpr float k = 1.0f / 255.0f;
        for (int c = 0; c < m; ++c) {
            const float top = (1.0f - ws) * (float(p00[c]) * k) + ws * (float(p10[c]) * k);
            const float bottom = (1.0f - ws) * (float(p01[c]) * k) + ws * (float(p11[c]) * k);
            out[c] = (1.0f - wt) * top + wt * bottom;
        }
        return true;
    }
    auto at = [&](int x, int y, int c) { return x < 0 || y < 0 ? 0.0f : texel(x, y, c); };
    for (int c = 0; c < m; ++c) {
        const float top = (1.0f - ws) * at(x0, y0, c) + ws * at(x1, y0, c);
        const float bottom = (1.0f - ws) * at(x0, y1, c) + ws * at(x1, y1, c);
        out[c] = (1.0f - wt) * top + wt * bottom;
    }
    return true;
}

}  // namespace stbvh::render
