#pragma once
/// \file Linear bounds of one primitive over a time range (paper, figure 4), and the count of its
/// motion segments active in that range (the |X|_s of the MBSAH).

#include <cfloat>

#include "stbvh/math/lbbox.h"
#include "stbvh/motion/motion_geometry.h"
#include "stbvh/motion/simd_prim_box.h"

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
    // In SSE lanes, each the scalar operations of its axis in the scalar order (simd_prim_box.h; the test keeps the
    // scalar form as its reference): lerp is a * (1 - f) + b * f, std::min(x, y) is _mm_min_ps(y, x).
    const float r0 = range.lower, r1 = range.upper;
    const float l0 = geom.local_time(r0), l1 = geom.local_time(r1);
    SseBox b0 = simd_prim_box_at_local(geom, prim, l0);
    SseBox b1 = simd_prim_box_at_local(geom, prim, l1);
    const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7FFFFFFF));
    auto abs = [&](__m128 x) { return _mm_and_ps(x, abs_mask); };
    // std::max({|b0.lower|, |b0.upper|, |b1.lower|, |b1.upper|}) per axis (non-negative: any order is exact).
    auto magnitude = [&](const SseBox& a, const SseBox& b) {
        return _mm_max_ps(_mm_max_ps(abs(a.lo), abs(a.hi)), _mm_max_ps(abs(b.lo), abs(b.hi)));
    };
    if (r1 > r0) {
        const float tb = geom.time_range.lower, step_dt = (geom.time_range.upper - tb) / float(geom.segments());
        const uint32_t kmin = uint32_t(std::floor(l0));
        const uint32_t kmax = std::min(uint32_t(std::ceil(l1)), geom.segments());
        __m128 lo_shift = _mm_setzero_ps(), hi_shift = _mm_setzero_ps(), deviation = _mm_setzero_ps();
        for (uint32_t k = kmin; k <= kmax; ++k) {
            const float tk = tb + float(k) * step_dt;
            if (!(tk > r0 && tk < r1)) continue;
            const SseBox bk = simd_prim_box_at_step(geom, prim, k);
            const float f = (tk - r0) / (r1 - r0);
            const __m128 wa = _mm_set1_ps(1.0f - f), wb = _mm_set1_ps(f);
            const __m128 bt_lo = _mm_add_ps(_mm_mul_ps(b0.lo, wa), _mm_mul_ps(b1.lo, wb));
            const __m128 bt_hi = _mm_add_ps(_mm_mul_ps(b0.hi, wa), _mm_mul_ps(b1.hi, wb));
            const __m128 d_lo = _mm_sub_ps(bk.lo, bt_lo), d_hi = _mm_sub_ps(bk.hi, bt_hi);
            lo_shift = _mm_min_ps(d_lo, lo_shift);
            hi_shift = _mm_max_ps(d_hi, hi_shift);
            deviation = _mm_max_ps(_mm_max_ps(abs(d_hi), abs(d_lo)), deviation);
        }
        if (linear) {
            const __m128 tolerance = _mm_mul_ps(_mm_set1_ps(16.0f * FLT_EPSILON), magnitude(b0, b1));
            *linear = (_mm_movemask_ps(_mm_cmple_ps(deviation, tolerance)) & 7) == 7;
        }
        b0 = {_mm_add_ps(b0.lo, lo_shift), _mm_add_ps(b0.hi, hi_shift)};
        b1 = {_mm_add_ps(b1.lo, lo_shift), _mm_add_ps(b1.hi, hi_shift)};
    }
    // round_outward
    const __m128 e = _mm_add_ps(_mm_mul_ps(_mm_set1_ps(8.0f * FLT_EPSILON), magnitude(b0, b1)), _mm_set1_ps(FLT_MIN));
    alignas(16) float out[4][4];
    _mm_store_ps(out[0], _mm_sub_ps(b0.lo, e)), _mm_store_ps(out[1], _mm_add_ps(b0.hi, e));
    _mm_store_ps(out[2], _mm_sub_ps(b1.lo, e)), _mm_store_ps(out[3], _mm_add_ps(b1.hi, e));
    auto vec = [](const float* f) { return Vec3f(f[0], f[1], f[2]); };
    return {BBox3f(vec(out[0]), vec(out[1])), BBox3f(vec(out[2]), vec(out[3]))};
}

}  // namespace stbvh
