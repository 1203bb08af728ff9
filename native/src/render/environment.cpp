// Equirectangular environment: radiance lookups and luminance importance sampling.
#include "stbvh/render/environment.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "stbvh/render/image_io.h"

namespace stbvh::render {

namespace {
constexpr float kPi = float(M_PI);

/// Cycles' direction_to_equirectangular (full sphere): u from the azimuth, v from the elevation.
inline void dir_to_uv(Vec3f d, float& u, float& v) {
    u = -std::atan2(d.y, d.x) / (2.0f * kPi) + 0.5f;
    v = std::atan2(d.z, std::hypot(d.x, d.y)) / kPi + 0.5f;
}
inline Vec3f uv_to_dir(float u, float v) {
    const float phi = kPi * (1.0f - 2.0f * u), theta = kPi * (1.0f - v);  // theta from +z
    return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}
inline size_t find_interval(const float* cdf, size_t n, float u) {  // cdf has n + 1 entries
    const float* it = std::upper_bound(cdf, cdf + n + 1, u);
    return size_t(std::clamp<ptrdiff_t>(it - cdf - 1, 0, ptrdiff_t(n) - 1));
}
}  // namespace

EnvironmentMap::EnvironmentMap(const TextureDesc& texture, const float rotation[9], Vec3f scale)
    : tex_({texture}), scale_(scale) {
    std::copy(rotation, rotation + 9, R_);
    int w = 0, h = 0, c = 0;
    std::vector<float> px;
    try {
        px = read_image(texture.path, w, h, c);
    } catch (const std::runtime_error& e) {
        throw std::invalid_argument(std::string("environment: ") + e.what());
    }
    // The grid: the image box-filtered by an integer factor to at most 1024 columns.
    const int f = std::max(1, (w + 1023) / 1024);
    W_ = std::max(1, w / f);
    H_ = std::max(1, h / f);
    weight_.assign(size_t(W_) * H_, 0.0f);
    double total = 0.0;
    Vec3f sum(0.0f);
    for (int y = 0; y < H_; ++y) {
        const float theta = kPi * (float(y) + 0.5f) / float(H_);  // row 0 = top = +z
        const float sin_t = std::sin(theta);
        for (int x = 0; x < W_; ++x) {
            Vec3f acc(0.0f);
            for (int j = 0; j < f; ++j)
                for (int i = 0; i < f; ++i) {
                    const float* p = &px[(size_t(y * f + j) * w + size_t(x * f + i)) * size_t(c)];
                    Vec3f col = c >= 3 ? Vec3f(p[0], p[1], p[2]) : Vec3f(p[0]);
                    if (texture.srgb) {
                        for (int k = 0; k < 3; ++k)
                            col[k] = col[k] <= 0.04045f ? col[k] / 12.92f : std::pow((col[k] + 0.055f) / 1.055f, 2.4f);
                    }
                    acc += max(col, Vec3f(0.0f));
                }
            acc = acc * (1.0f / float(f * f)) * scale_;
            const float lum = std::max(0.0f, 0.2126f * acc.x + 0.7152f * acc.y + 0.0722f * acc.z);
            weight_[size_t(y) * W_ + x] = lum * sin_t;
            total += double(lum) * sin_t;
            sum += acc * sin_t;
        }
    }
    mean_ = sum * (kPi / (2.0f * float(H_) * float(W_)));  // ∫ L dω / 4π with dω = sinθ dθ dφ
    marginal_.assign(size_t(H_) + 1, 0.0f);
    conditional_.assign(size_t(H_) * (W_ + 1), 0.0f);
    if (!(total > 0.0)) return;
    for (int y = 0; y < H_; ++y) {
        float* cdf = &conditional_[size_t(y) * (W_ + 1)];
        double row = 0.0;
        for (int x = 0; x < W_; ++x) {
            row += weight_[size_t(y) * W_ + x];
            cdf[x + 1] = float(row);
        }
        for (int x = 1; x <= W_; ++x) cdf[x] = row > 0.0 ? float(cdf[x] / row) : float(x) / float(W_);
        marginal_[size_t(y) + 1] = float(marginal_[size_t(y)] + row / total);
    }
    marginal_.back() = 1.0f;
    for (float& wgt : weight_) wgt = float(wgt / total);
}

Vec3f EnvironmentMap::to_local(Vec3f d) const {
    return {R_[0] * d.x + R_[1] * d.y + R_[2] * d.z, R_[3] * d.x + R_[4] * d.y + R_[5] * d.z,
            R_[6] * d.x + R_[7] * d.y + R_[8] * d.z};
}
Vec3f EnvironmentMap::to_world(Vec3f d) const {  // R is a rotation: its inverse is its transpose
    return {R_[0] * d.x + R_[3] * d.y + R_[6] * d.z, R_[1] * d.x + R_[4] * d.y + R_[7] * d.z,
            R_[2] * d.x + R_[5] * d.y + R_[8] * d.z};
}

Vec3f EnvironmentMap::radiance(Vec3f d) const {
    float u, v;
    dir_to_uv(to_local(d), u, v);
    return max(tex_.lookup(0, u, v).color, Vec3f(0.0f)) * scale_;
}

Vec3f EnvironmentMap::sample(Sample2 s, float& pdf) const {
    pdf = 0.0f;
    if (!(marginal_.back() > 0.0f) || weight_.empty()) return {0.0f, 0.0f, 1.0f};
    const size_t y = find_interval(marginal_.data(), size_t(H_), s.y);
    const float* cdf = &conditional_[y * (W_ + 1)];
    const size_t x = find_interval(cdf, size_t(W_), s.x);
    // Uniform within the cell (in u, v), so the pdf is constant over it.
    const float fy = marginal_[y + 1] > marginal_[y] ? (s.y - marginal_[y]) / (marginal_[y + 1] - marginal_[y]) : 0.5f;
    const float fx = cdf[x + 1] > cdf[x] ? (s.x - cdf[x]) / (cdf[x + 1] - cdf[x]) : 0.5f;
    const float u = (float(x) + std::clamp(fx, 0.0f, 1.0f)) / float(W_);
    const float v = 1.0f - (float(y) + std::clamp(fy, 0.0f, 1.0f)) / float(H_);
    const Vec3f d = to_world(uv_to_dir(u, v));
    pdf = this->pdf(d);
    return d;
}

float EnvironmentMap::pdf(Vec3f d) const {
    if (weight_.empty() || !(marginal_.back() > 0.0f)) return 0.0f;
    float u, v;
    dir_to_uv(to_local(d), u, v);
    const int x = std::clamp(int(u * float(W_)), 0, W_ - 1);
    const int y = std::clamp(int((1.0f - v) * float(H_)), 0, H_ - 1);
    // Uniform in (u, v) within a cell of probability p: density p·W·H / (2π² sin θ) at d's own θ.
    const float s = std::sin(kPi * (1.0f - v));
    return s > 0.0f ? weight_[size_t(y) * W_ + x] * float(W_) * float(H_) / (2.0f * kPi * kPi * s) : 0.0f;
}

}  // namespace stbvh::render
