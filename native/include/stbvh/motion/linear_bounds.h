#pragma once
/// \file Linear bounds of one primitive over a time range (paper, figure 4), and the count of its
/// motion segments active in that range (the |X|_s of the MBSAH).

#include <cfloat>

#include "stbvh/math/lbbox.h"
#include "stbvh/motion/motion_geometry.h"

namespace stbvh {

/// Motion segments [first, last) of `geom` that overlap `range` with positive length.
/// Static geometry has one segment. Returns an empty pair when the geometry is not alive in range.
STBVH_INLINE std::pair<uint32_t, uint32_t> active_segments(const MotionGeometry& geom, TimeRange range) {
    const TimeRange r = intersect(range, geom.time_range);
    if (r.is_empty()) return {0, 0};
    if (geom.steps == 1) return {0, 1};
    const float l0 = geom.local_time(r.lower), l1 = geom.local_time(r.upper);
    // Shrink slightly before floor/ceil so a range that ends on a step does not count the next segment.
    uint32_t first = uint32_t(std::floor(l0 * (1.0f + 2.0f * FLT_EPSILON)));
    uint32_t last = uint32_t(std::ceil(l1 * (1.0f - 2.0f * FLT_EPSILON)));
    first = std::min(first, geom.segments() - 1);
    last = std::max(std::min(last, geom.segments()), first + 1);
    return {first, last};
}

/// Number of motion segments of `geom` active in `range` (0 if not alive there).
inline uint32_t active_segment_count(const MotionGeometry& geom, TimeRange range) {
    auto [a, b] = active_segments(geom, range);
    return b - a;
}

/// Widen both boxes by a few ulps of the largest magnitude on each axis: vertices interpolated to a ray
/// time, and the interpolated line itself, are computed in float.
STBVH_INLINE LBBox3f round_outward(LBBox3f lb) {
    BBox3f& b0 = lb.bounds0;
    BBox3f& b1 = lb.bounds1;
    for (int a = 0; a < 3; ++a) {
        const float m = std::max({std::fabs(b0.lower[a]), std::fabs(b0.upper[a]), std::fabs(b1.lower[a]),
                                  std::fabs(b1.upper[a])});
        const float e = 8.0f * FLT_EPSILON * m + FLT_MIN;
        b0.lower[a] -= e; b1.lower[a] -= e;
        b0.upper[a] += e; b1.upper[a] += e;
    }
    return lb;
}

/// Local linear bounds of primitive `prim` over `range`: bounds at both ends, shifted outward by the
/// largest violation at the time steps inside the range (paper, figure 4), then rounded outward.
/// Outside its own time range the geometry is treated as frozen at its first or last step, so the
/// result is valid (conservative) over the whole `range` wherever the primitive is alive. If `linear` is given it
/// is set to whether the bounds move linearly over the range: every inner time step's box lies on the line
/// between the end boxes up to rounding (16 FLT_EPSILON of the axis' magnitude, either way), so no sub-range has
/// other bounds than the line's (static primitives and straight translation; not rotation, curved paths or
/// non-uniform deformation, nor a box that shrinks inside the line between steps).
inline LBBox3f prim_linear_bounds(const MotionGeometry& geom, uint32_t prim, TimeRange range, bool* linear = nullptr) {
    if (linear) *linear = true;
    if (geom.steps == 1) return round_outward(LBBox3f(geom.prim_bounds_at_step(prim, 0)));
    const float r0 = range.lower, r1 = range.upper;
    const float l0 = geom.local_time(r0), l1 = geom.local_time(r1);
    BBox3f b0 = geom.prim_bounds_at_local(prim, l0);
    BBox3f b1 = geom.prim_bounds_at_local(prim, l1);
    if (r1 > r0) {
        const float tb = geom.time_range.lower, step_dt = (geom.time_range.upper - tb) / float(geom.segments());
        const uint32_t kmin = uint32_t(std::floor(l0));
        const uint32_t kmax = std::min(uint32_t(std::ceil(l1)), geom.segments());
        Vec3f lo_shift(0.0f), hi_shift(0.0f), deviation(0.0f);  // deviation: largest |step box - line| per axis
        for (uint32_t k = kmin; k <= kmax; ++k) {
            const float tk = tb + float(k) * step_dt;
            if (!(tk > r0 && tk < r1)) continue;
            const BBox3f bk = geom.prim_bounds_at_step(prim, k);
            const BBox3f bt = lerp(b0, b1, (tk - r0) / (r1 - r0));
            lo_shift = min(lo_shift, bk.lower - bt.lower);
            hi_shift = max(hi_shift, bk.upper - bt.upper);
            deviation = max(deviation, max(abs(bk.lower - bt.lower), abs(bk.upper - bt.upper)));
        }
        if (linear)
            for (int a = 0; a < 3; ++a) {
                const float m = std::max({std::fabs(b0.lower[a]), std::fabs(b0.upper[a]), std::fabs(b1.lower[a]),
                                          std::fabs(b1.upper[a])});
                *linear = *linear && deviation[a] <= 16.0f * FLT_EPSILON * m;
            }
        b0 = BBox3f(b0.lower + lo_shift, b0.upper + hi_shift);
        b1 = BBox3f(b1.lower + lo_shift, b1.upper + hi_shift);
    }
    return round_outward({b0, b1});
}

}  // namespace stbvh
