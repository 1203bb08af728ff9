#pragma once
/// \file A primitive's box at a time step or a local time, in two SSE registers (lanes 0-2; lane 3 unused): the
/// builder's linear bounds (linear_bounds.h) take most of a moving build's time there. Every lane performs the
/// scalar MotionGeometry::prim_bounds_at_step / prim_bounds_at_local operations in the same order (the project
/// builds with -ffp-contract=off), so the boxes are those functions' bit for bit, signed zeros included.

#include <immintrin.h>

#include <cmath>
#include <limits>

#include "stbvh/motion/motion_geometry.h"
#include "stbvh/util/inline.h"

namespace stbvh {

/// A box as (lower, upper) SSE registers.
struct SseBox {
    __m128 lo, hi;
};

/// The three floats of `v` in lanes 0-2, 0 in lane 3 (reads exactly 12 bytes).
STBVH_INLINE __m128 load_vec3(const Vec3f& v) {
    const __m128 xy = _mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(&v.x)));
    return _mm_movelh_ps(xy, _mm_load_ss(&v.z));
}

/// BBox3f::extend(Vec3f): lower = std::min(lower, p), upper = std::max(upper, p) (the same operand on ties).
STBVH_INLINE void extend(SseBox& b, __m128 p) { b.lo = _mm_min_ps(p, b.lo), b.hi = _mm_max_ps(p, b.hi); }

/// BBox3f::extend(BBox3f(lo, hi)), the same ties as above.
STBVH_INLINE void extend(SseBox& b, __m128 lo, __m128 hi) { b.lo = _mm_min_ps(lo, b.lo), b.hi = _mm_max_ps(hi, b.hi); }

/// An empty box (lower +inf, upper -inf), as BBox3f's default.
STBVH_INLINE SseBox empty_sse_box() {
    return {_mm_set1_ps(std::numeric_limits<float>::infinity()), _mm_set1_ps(-std::numeric_limits<float>::infinity())};
}

/// MotionGeometry::prim_bounds_at_step.
STBVH_INLINE SseBox simd_prim_box_at_step(const MotionGeometry& g, uint32_t prim, uint32_t k) {
    SseBox b = empty_sse_box();
    if (g.type == GeometryType::Triangles) {
        for (uint32_t c = 0; c < 3; ++c) extend(b, load_vec3(g.position(k, g.vertex(prim, c))));
    } else {
        for (uint32_t c = 0; c < 2; ++c) {
            const uint32_t v = g.vertex(prim, c);
            const __m128 r = _mm_set1_ps(g.radius(k, v)), p = load_vec3(g.position(k, v));
            extend(b, _mm_sub_ps(p, r), _mm_add_ps(p, r));
        }
    }
    return b;
}

/// MotionGeometry::prim_bounds_at_local (at local time s of a moving geometry).
STBVH_INLINE SseBox simd_prim_box_at_local(const MotionGeometry& g, uint32_t prim, float s) {
    const float maxi = float(g.segments() - 1);
    float i = std::floor(s);
    i = i < 0.0f ? 0.0f : (i > maxi ? maxi : i);
    const float f = s - i;
    if (f == 0.0f) return simd_prim_box_at_step(g, prim, uint32_t(i));
    if (f == 1.0f) return simd_prim_box_at_step(g, prim, uint32_t(i) + 1);
    const uint32_t k = uint32_t(i);
    // lerp(a, b, f) = a * (1 - f) + b * f
    const __m128 wa = _mm_set1_ps(1.0f - f), wb = _mm_set1_ps(f);
    const bool curves = g.type == GeometryType::Curves;
    SseBox b = empty_sse_box();
    for (uint32_t c = 0; c < g.verts_per_prim(); ++c) {
        const uint32_t v = g.vertex(prim, c);
        const __m128 p = _mm_add_ps(_mm_mul_ps(load_vec3(g.position(k, v)), wa), _mm_mul_ps(load_vec3(g.position(k + 1, v)), wb));
        const __m128 r = _mm_set1_ps(curves ? g.radius(k, v) * (1.0f - f) + g.radius(k + 1, v) * f : 0.0f);
        extend(b, _mm_sub_ps(p, r), _mm_add_ps(p, r));  // p - 0 and p + 0 for triangles, as the scalar code
    }
    return b;
}

}  // namespace stbvh
