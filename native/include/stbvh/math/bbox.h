#pragma once
/// \file Axis-aligned bounding boxes.

#include <limits>

#include "stbvh/math/vec.h"
#include "stbvh/util/inline.h"

namespace stbvh {

/// An axis-aligned box; the default box is empty (lower = +inf, upper = -inf).
struct BBox3f {
    Vec3f lower{std::numeric_limits<float>::infinity()};
    Vec3f upper{-std::numeric_limits<float>::infinity()};

    BBox3f() = default;
    BBox3f(Vec3f lo, Vec3f hi) : lower(lo), upper(hi) {}
    /// Box around a single point.
    explicit BBox3f(Vec3f p) : lower(p), upper(p) {}

    /// Grow to contain p.
    STBVH_INLINE void extend(Vec3f p) { lower = min(lower, p); upper = max(upper, p); }
    /// Grow to contain b.
    STBVH_INLINE void extend(const BBox3f& b) { lower = min(lower, b.lower); upper = max(upper, b.upper); }
    /// True if lower <= upper on every axis.
    bool is_empty() const { return !(lower.x <= upper.x && lower.y <= upper.y && lower.z <= upper.z); }
    /// Extent per axis.
    Vec3f size() const { return upper - lower; }
    /// Centre point.
    Vec3f center() const { return (lower + upper) * 0.5f; }
    /// Half the surface area (the SAH only needs ratios); 0 for empty boxes.
    float half_area() const {
        if (is_empty()) return 0.0f;
        Vec3f d = size();
        return d.x * d.y + d.y * d.z + d.z * d.x;
    }
    /// True if p lies inside (closed).
    bool contains(Vec3f p) const {
        return p.x >= lower.x && p.y >= lower.y && p.z >= lower.z && p.x <= upper.x && p.y <= upper.y &&
               p.z <= upper.z;
    }
    /// True if b lies inside (closed).
    bool contains(const BBox3f& b) const { return contains(b.lower) && contains(b.upper); }
};

/// Union of two boxes.
inline BBox3f merge(const BBox3f& a, const BBox3f& b) { return {min(a.lower, b.lower), max(a.upper, b.upper)}; }
/// Interpolate both corners: the box of linear bounds at fraction f.
STBVH_INLINE BBox3f lerp(const BBox3f& a, const BBox3f& b, float f) {
    return {lerp(a.lower, b.lower, f), lerp(a.upper, b.upper, f)};
}

}  // namespace stbvh
