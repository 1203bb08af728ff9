#pragma once
/// \file Linear bounds: a pair of boxes whose interpolation bounds moving geometry over a time range.

#include <cfloat>

#include "stbvh/math/bbox.h"
#include "stbvh/math/interval.h"

namespace stbvh {

/// Linear bounds: `bounds0` at the start of a time range, `bounds1` at its end; the box at fraction f
/// of the range is lerp(bounds0, bounds1, f). Whether the pair is local (range ends) or global
/// (t = 0 and t = 1) is up to the holder.
struct LBBox3f {
    BBox3f bounds0, bounds1;

    LBBox3f() = default;
    explicit LBBox3f(const BBox3f& b) : bounds0(b), bounds1(b) {}
    LBBox3f(const BBox3f& b0, const BBox3f& b1) : bounds0(b0), bounds1(b1) {}

    /// Box at fraction f of the range.
    BBox3f interpolate(float f) const { return lerp(bounds0, bounds1, f); }
    /// Box at the centre of the range (SA' of the MBSAH is this box's area).
    BBox3f center_box() const { return interpolate(0.5f); }
    /// Mean of the half areas at both ends (Embree's expectedApproxHalfArea).
    float expected_half_area() const { return 0.5f * (bounds0.half_area() + bounds1.half_area()); }
    /// Merge two linear bounds over the same range (tight: linear bounds merge endpoint-wise).
    void extend(const LBBox3f& o) { bounds0.extend(o.bounds0); bounds1.extend(o.bounds1); }
    /// True if both ends are empty.
    bool is_empty() const { return bounds0.is_empty() && bounds1.is_empty(); }
    /// Union of both end boxes.
    BBox3f union_box() const { return merge(bounds0, bounds1); }

    /// Extrapolate local bounds over `range` to global bounds at t = 0 and t = 1, then widen so that
    /// evaluating lower + t * (upper1 - upper0) in float stays outside the geometry for t in `range`.
    LBBox3f global(TimeRange range) const {
        const float dt = range.upper - range.lower;
        if (!(dt > 0.0f)) return LBBox3f(union_box());
        // bounds(t) = b0 + (t - r0)/dt * (b1 - b0) ==> at 0: b0 - r0/dt*(b1-b0); at 1: b0 + (1-r0)/dt*(b1-b0)
        const float s0 = -range.lower / dt, s1 = (1.0f - range.lower) / dt;
        auto ex = [&](Vec3f a, Vec3f b, float s) { return a + (b - a) * s; };
        BBox3f g0(ex(bounds0.lower, bounds1.lower, s0), ex(bounds0.upper, bounds1.upper, s0));
        BBox3f g1(ex(bounds0.lower, bounds1.lower, s1), ex(bounds0.upper, bounds1.upper, s1));
        // Rounding slack, relative to the largest magnitude m of the local and global bounds (u = FLT_EPSILON / 2):
        // - extrapolation g = fl(b0 + fl(fl(b1 - b0) * s)) against the exact X = b0 + (b1 - b0) s: three roundings
        //   of the term (b1 - b0) s = X - b0, whose size is at most |X| + |b0| <= 2m, and one of b0: <= 7um;
        // - the padding itself, fl(g -+ e): <= um;
        // - traversal's lower + t * delta with delta = fl(g1' - g0'), |delta| <= 2m, t in [0, 1], with or without
        //   a fused multiply-add: <= 5um.
        // Together at most 13um below (above) the exact line through X0 and X1, which is the local bound at every
        // t of the range. The slack below is 32um (and FLT_MIN for underflow). The extrapolation factor |s| needs
        // no term of its own: it enters only through |g|, which is part of m.
        const float k = 16.0f * FLT_EPSILON;
        for (int a = 0; a < 3; ++a) {
            float mlo = std::max(std::max(std::fabs(bounds0.lower[a]), std::fabs(bounds1.lower[a])),
                                 std::max(std::fabs(g0.lower[a]), std::fabs(g1.lower[a])));
            float mhi = std::max(std::max(std::fabs(bounds0.upper[a]), std::fabs(bounds1.upper[a])),
                                 std::max(std::fabs(g0.upper[a]), std::fabs(g1.upper[a])));
            float elo = k * mlo + FLT_MIN, ehi = k * mhi + FLT_MIN;
            g0.lower[a] = clamp_finite(g0.lower[a] - elo);
            g1.lower[a] = clamp_finite(g1.lower[a] - elo);
            g0.upper[a] = clamp_finite(g0.upper[a] + ehi);
            g1.upper[a] = clamp_finite(g1.upper[a] + ehi);
        }
        return {g0, g1};
    }

   private:
    static float clamp_finite(float v) { return std::min(std::max(v, -FLT_MAX), FLT_MAX); }
};

/// Merge of two linear bounds over the same range.
inline LBBox3f merge(const LBBox3f& a, const LBBox3f& b) {
    return {merge(a.bounds0, b.bounds0), merge(a.bounds1, b.bounds1)};
}

}  // namespace stbvh
