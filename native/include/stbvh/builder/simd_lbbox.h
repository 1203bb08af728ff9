#pragma once
/// \file Linear bounds held in SSE registers, for the builder's hot merging loops (binning, set figures).

#include <immintrin.h>

#include <cstddef>
#include <limits>

#include "stbvh/builder/prim_ref.h"
#include "stbvh/util/inline.h"

namespace stbvh {

/// Linear bounds in four SSE registers (lane 3 unused) for fast merging while binning.
struct SimdLBBox {
    __m128 lo0, hi0, lo1, hi1;
    void clear() {
        lo0 = lo1 = _mm_set1_ps(std::numeric_limits<float>::infinity());
        hi0 = hi1 = _mm_set1_ps(-std::numeric_limits<float>::infinity());
    }
    /// Merge a reference's bounds: its 12 floats are loaded as four overlapping 4-float rows.
    void extend(const PrimRef& p) {
        const float* f = &p.lbounds.bounds0.lower.x;
        static_assert(sizeof(LBBox3f) == 12 * sizeof(float) && offsetof(PrimRef, lbounds) == 0);
        lo0 = _mm_min_ps(lo0, _mm_loadu_ps(f + 0));
        hi0 = _mm_max_ps(hi0, _mm_loadu_ps(f + 3));
        lo1 = _mm_min_ps(lo1, _mm_loadu_ps(f + 6));
        hi1 = _mm_max_ps(hi1, _mm_loadu_ps(f + 9));
    }
    /// Merge only the bounds at the start of the range (a set whose bounds are static: see static_to_end).
    void extend_start(const PrimRef& p) {
        const float* f = &p.lbounds.bounds0.lower.x;
        lo0 = _mm_min_ps(lo0, _mm_loadu_ps(f + 0));
        hi0 = _mm_max_ps(hi0, _mm_loadu_ps(f + 3));
    }
    /// After extend_start only: the end bounds are the start bounds (what extend would have merged).
    void static_to_end() { lo1 = lo0, hi1 = hi0; }
    void extend(const SimdLBBox& o) {
        lo0 = _mm_min_ps(lo0, o.lo0), hi0 = _mm_max_ps(hi0, o.hi0);
        lo1 = _mm_min_ps(lo1, o.lo1), hi1 = _mm_max_ps(hi1, o.hi1);
    }
    /// Half area of the box at the centre of the range, computed as LBBox3f::center_box().half_area().
    float center_half_area() const {
        const __m128 h = _mm_set1_ps(0.5f);
        const __m128 lo = _mm_add_ps(_mm_mul_ps(lo0, h), _mm_mul_ps(lo1, h));
        const __m128 hi = _mm_add_ps(_mm_mul_ps(hi0, h), _mm_mul_ps(hi1, h));
        alignas(16) float l[4], u[4];
        _mm_store_ps(l, lo), _mm_store_ps(u, hi);
        if (!(l[0] <= u[0] && l[1] <= u[1] && l[2] <= u[2])) return 0.0f;
        const float dx = u[0] - l[0], dy = u[1] - l[1], dz = u[2] - l[2];
        return dx * dy + dy * dz + dz * dx;
    }
    /// Back to an LBBox3f.
    LBBox3f get() const {
        alignas(16) float a[4], b[4], c[4], d[4];
        _mm_store_ps(a, lo0), _mm_store_ps(b, hi0), _mm_store_ps(c, lo1), _mm_store_ps(d, hi1);
        return {BBox3f({a[0], a[1], a[2]}, {b[0], b[1], b[2]}), BBox3f({c[0], c[1], c[2]}, {d[0], d[1], d[2]})};
    }
};

/// The reference's centre, PrimRef::center() bit for bit (the same products and sums, lane by lane), in lanes 0-2;
/// lane 3 holds a finite value of no meaning. Binning and set figures take it in one register.
STBVH_INLINE __m128 simd_center(const PrimRef& p) {
    const float* f = &p.lbounds.bounds0.lower.x;
    const __m128 h = _mm_set1_ps(0.5f);
    // Lane 3 of the last row is the geometry id; zero it so that no lane computes with a denormal.
    const __m128 hi1 = _mm_blend_ps(_mm_loadu_ps(f + 9), _mm_setzero_ps(), 8);
    const __m128 lo = _mm_add_ps(_mm_mul_ps(_mm_loadu_ps(f + 0), h), _mm_mul_ps(_mm_loadu_ps(f + 6), h));
    const __m128 hi = _mm_add_ps(_mm_mul_ps(_mm_loadu_ps(f + 3), h), _mm_mul_ps(hi1, h));
    return _mm_mul_ps(_mm_add_ps(lo, hi), h);
}

}  // namespace stbvh
