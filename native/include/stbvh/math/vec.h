#pragma once
/// \file Small fixed-size vectors (3 floats) with the arithmetic the BVH and renderer need.

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace stbvh {

/// A 3-component float vector: positions, directions, colours.
struct Vec3f {
    float x = 0, y = 0, z = 0;
    constexpr Vec3f() = default;
    constexpr Vec3f(float x_, float y_, float z_) : x(x_), y(y_), z(z_) {}
    constexpr explicit Vec3f(float s) : x(s), y(s), z(s) {}
    constexpr float operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    constexpr float& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
};

constexpr Vec3f operator+(Vec3f a, Vec3f b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
constexpr Vec3f operator-(Vec3f a, Vec3f b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
constexpr Vec3f operator-(Vec3f a) { return {-a.x, -a.y, -a.z}; }
constexpr Vec3f operator*(Vec3f a, Vec3f b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
constexpr Vec3f operator*(Vec3f a, float s) { return {a.x * s, a.y * s, a.z * s}; }
constexpr Vec3f operator*(float s, Vec3f a) { return a * s; }
constexpr Vec3f operator/(Vec3f a, float s) { return {a.x / s, a.y / s, a.z / s}; }
constexpr Vec3f operator/(Vec3f a, Vec3f b) { return {a.x / b.x, a.y / b.y, a.z / b.z}; }
inline Vec3f& operator+=(Vec3f& a, Vec3f b) { return a = a + b; }
inline Vec3f& operator-=(Vec3f& a, Vec3f b) { return a = a - b; }
inline Vec3f& operator*=(Vec3f& a, float s) { return a = a * s; }
inline Vec3f& operator*=(Vec3f& a, Vec3f b) { return a = a * b; }

/// Dot product.
constexpr float dot(Vec3f a, Vec3f b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
/// Cross product.
constexpr Vec3f cross(Vec3f a, Vec3f b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
/// Euclidean length.
inline float length(Vec3f a) { return std::sqrt(dot(a, a)); }
/// Unit vector in the direction of a (a must not be zero).
inline Vec3f normalize(Vec3f a) { return a * (1.0f / length(a)); }
/// Component-wise minimum.
inline Vec3f min(Vec3f a, Vec3f b) { return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)}; }
/// Component-wise maximum.
inline Vec3f max(Vec3f a, Vec3f b) { return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)}; }
/// Component-wise absolute value.
inline Vec3f abs(Vec3f a) { return {std::fabs(a.x), std::fabs(a.y), std::fabs(a.z)}; }
/// Largest component.
inline float reduce_max(Vec3f a) { return std::max(a.x, std::max(a.y, a.z)); }
/// Smallest component.
inline float reduce_min(Vec3f a) { return std::min(a.x, std::min(a.y, a.z)); }
/// Linear interpolation (1-f)*a + f*b, written the same way everywhere so results are bit-identical.
inline Vec3f lerp(Vec3f a, Vec3f b, float f) { return a * (1.0f - f) + b * f; }
/// Linear interpolation of scalars, same formula as the vector version.
inline float lerp(float a, float b, float f) { return a * (1.0f - f) + b * f; }
/// Index of the largest component.
inline int max_axis(Vec3f a) { return a.x >= a.y ? (a.x >= a.z ? 0 : 2) : (a.y >= a.z ? 1 : 2); }
/// True if all components are finite.
inline bool is_finite(Vec3f a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

}  // namespace stbvh
