// A MIP-mapped image in memory with a trilinear, anisotropic filtered lookup.
#include "stbvh/render/mip_image.h"

#include <OpenImageIO/imageio.h>

#if defined(__F16C__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <mutex>
#include <utility>

namespace stbvh::render {

namespace {

/// IEEE half to float, every one of the 65536 values (exact: each half is a float).
float half_to_float_exact(uint16_t h) {
    const uint32_t sign = uint32_t(h & 0x8000u) << 16;
    uint32_t exp = (h >> 10) & 0x1Fu, mant = h & 0x3FFu, bits;
    if (exp == 0) {
        if (mant == 0) {
            bits = sign;
        } else {  // subnormal: normalise
            int e = -1;
            do {
                ++e;
                mant <<= 1;
            } while ((mant & 0x400u) == 0);
            bits = sign | (uint32_t(127 - 15 - e) << 23) | ((mant & 0x3FFu) << 13);
        }
    } else if (exp == 31) {
        bits = sign | 0x7F800000u | (mant << 13);
    } else {
        bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
    }
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}

const float* half_table() {
    static const std::vector<float> table = [] {
        std::vector<float> t(65536);
        for (uint32_t i = 0; i < 65536; ++i) t[i] = half_to_float_exact(uint16_t(i));
        return t;
    }();
    return table.data();
}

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

MipImage MipImage::read(const std::string& path, size_t max_bytes) {
    MipImage im;
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
        (void)OIIO::geterror();
        return im;
    }
    const int C = in->spec().nchannels;
    if (C < 1 || in->spec().depth > 1) return im;
    size_t total = 0;
    std::vector<Level> levels;
    for (int level = 0; in->seek_subimage(0, level); ++level) {
        const OIIO::ImageSpec& s = in->spec();
        if (s.width < 1 || s.height < 1 || s.nchannels != C) return im;
        total += size_t(s.width) * size_t(s.height) * size_t(C) * 2;
        if (total > max_bytes) return im;
        Level l;
        l.width = s.width, l.height = s.height;
        // 4 halves of padding: the lookup loads 4 channels at a time (the 4th of RGB images is not used)
        l.texels.resize(size_t(s.width) * size_t(s.height) * size_t(C) + 4);
        if (!in->read_image(0, level, 0, C, OIIO::TypeDesc::HALF, l.texels.data())) {
            (void)in->geterror();
            return im;
        }
        levels.push_back(std::move(l));
    }
    (void)in->geterror();  // seeking past the last level sets an error
    im.levels_ = std::move(levels);
    im.channels_ = im.levels_.empty() ? 0 : C;
    return im;
}

std::shared_ptr<const MipImage> MipImage::read_shared(const std::string& path, size_t max_bytes) {
    static std::mutex mutex;
    // the latest images read, up to max_bytes in all (oldest dropped first): the frames of an animation and
    // re-renders in one process do not read them again
    static std::deque<std::pair<std::string, std::shared_ptr<const MipImage>>> kept;
    {
        std::lock_guard<std::mutex> lock(mutex);
        for (const auto& [p, image] : kept)
            if (p == path && image->bytes() <= max_bytes) return image;
    }
    auto image = std::make_shared<const MipImage>(read(path, max_bytes));
    if (!image->loaded()) return nullptr;
    std::lock_guard<std::mutex> lock(mutex);
    kept.emplace_back(path, image);
    size_t total = 0;
    for (const auto& e : kept) total += e.second->bytes();
    while (total > max_bytes && !kept.empty()) {
        total -= kept.front().second->bytes();
        kept.pop_front();
    }
    return image;
}

size_t MipImage::bytes() const {
    size_t b = 0;
    for (const Level& l : levels_) b += (l.texels.size() - 4) * sizeof(uint16_t);
    return b;
}

void MipImage::bilinear(const Level& l, float s, float t, TextureExtension e, int m, float w, float* acc) const {
    const float* half = half_table();
    const float fs = s * float(l.width) - 0.5f, ft = t * float(l.height) - 0.5f;
    const float x0f = std::floor(fs), y0f = std::floor(ft);
    const float ws = fs - x0f, wt = ft - y0f;
    const int x0 = wrap(int(x0f), l.width, e), x1 = wrap(int(x0f) + 1, l.width, e);
    const int y0 = wrap(int(y0f), l.height, e), y1 = wrap(int(y0f) + 1, l.height, e);
    const float w00 = (1 - ws) * (1 - wt) * w, w10 = ws * (1 - wt) * w, w01 = (1 - ws) * wt * w, w11 = ws * wt * w;
#if defined(__F16C__)
    __m128 sum = _mm_loadu_ps(acc);
    auto add = [&](int x, int y, float wk) {
        if (x < 0 || y < 0) return;  // Clip: black
        const uint16_t* p = &l.texels[(size_t(y) * size_t(l.width) + size_t(x)) * size_t(channels_)];
        const __m128 v = _mm_cvtph_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)));  // 4 halves
        sum = _mm_add_ps(sum, _mm_mul_ps(_mm_set1_ps(wk), v));
    };
    (void)half;
#else
    auto add = [&](int x, int y, float wk) {
        if (x < 0 || y < 0) return;  // Clip: black
        const uint16_t* p = &l.texels[(size_t(y) * size_t(l.width) + size_t(x)) * size_t(channels_)];
        for (int c = 0; c < m; ++c) acc[c] += wk * half[p[c]];
    };
#endif
    add(x0, y0, w00);
    add(x1, y0, w10);
    add(x0, y1, w01);
    add(x1, y1, w11);
#if defined(__F16C__)
    float all[4];
    _mm_storeu_ps(all, sum);
    for (int c = 0; c < m; ++c) acc[c] = all[c];  // channels beyond m (the next texel's, for m < 4) dropped
#endif
}

bool MipImage::lookup(float s, float t, float dsdx, float dtdx, float dsdy, float dtdy, TextureExtension extension,
                      int n, float* out) const {
    if (!loaded() || !(std::fabs(s) < 1e6f && std::fabs(t) < 1e6f) ||
        !std::isfinite(dsdx + dtdx + dsdy + dtdy))
        return false;
    const int m = std::min(n, channels_);
    // the footprint's axes in texels of level 0
    const float W = float(levels_[0].width), H = float(levels_[0].height);
    const float ax = dsdx * W, ay = dtdx * H, bx = dsdy * W, by = dtdy * H;
    const float la = std::sqrt(ax * ax + ay * ay), lb = std::sqrt(bx * bx + by * by);
    float major = std::max(la, lb), minor = std::min(la, lb);
    float mx = la >= lb ? dsdx : dsdy, my = la >= lb ? dtdx : dtdy;  // the major axis in s, t
    if (minor * kMaxProbes < major) minor = major / kMaxProbes;  // at most kMaxProbes probes: blur the minor axis
    const int probes = major > 0.0f ? std::clamp(int(std::ceil(major / std::max(minor, 1e-12f) - 0.01f)), 1, kMaxProbes) : 1;
    // the level whose texels are as wide as the minor axis, blended with the next (trilinear)
    const float level = std::clamp(std::log2(std::max(minor, 1e-12f)), 0.0f, float(levels_.size() - 1));
    const int l0 = int(level);
    const int l1 = std::min(l0 + 1, int(levels_.size()) - 1);
    const float f = level - float(l0);
    float acc[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    for (int k = 0; k < probes; ++k) {
        const float o = probes == 1 ? 0.0f : (float(k) + 0.5f) / float(probes) - 0.5f;
        const float ps = s + o * mx, pt = t + o * my;
        const float w = 1.0f / float(probes);
        bilinear(levels_[size_t(l0)], ps, pt, extension, m, w * (1.0f - f), acc);
        if (f > 0.0f && l1 != l0) bilinear(levels_[size_t(l1)], ps, pt, extension, m, w * f, acc);
    }
    for (int c = 0; c < m; ++c) out[c] = acc[c];
    for (int c = m; c < n; ++c) out[c] = 1.0f;
    return true;
}

}  // namespace stbvh::render
