#pragma once
/// \file Four triangles against one ray in one SSE pass: the watertight test of triangle_intersector.h with the
/// same floating-point operations in the same order per lane, so every lane's result is bit-identical to the
/// scalar test (the project builds with -ffp-contract=off). Leaves gather their triangles, interpolated to
/// the ray time, into this structure-of-arrays block.

#include <immintrin.h>

#include "stbvh/geometry/triangle_intersector.h"
#include "stbvh/util/inline.h"

namespace stbvh {

/// Up to four triangles in SoA layout: v[corner][axis][lane].
struct alignas(16) Triangle4 {
    float v[3][3][4];
    /// Store triangle (a, b, c) in `lane`.
    void set(int lane, Vec3f a, Vec3f b, Vec3f c) {
        for (int k = 0; k < 3; ++k) v[0][k][lane] = a[k], v[1][k][lane] = b[k], v[2][k][lane] = c[k];
    }
    /// Corner `corner` of the triangle in `lane`.
    Vec3f corner(int corner, int lane) const { return {v[corner][0][lane], v[corner][1][lane], v[corner][2][lane]}; }
};

/// Hits of the first `count` lanes within [tnear, tfar]: returns the lane mask, writes t, u, v per lane.
/// Everything stays in SSE registers; only a lane on an edge (some U, V or W exactly 0, rare) is stored and
/// recomputed in double as the scalar test does. The rejection rules are the scalar test's, lane by lane
/// (NaN included: a comparison the scalar code negates is negated here too).
STBVH_INLINE uint32_t intersect_triangle4(const WatertightRay& r, float tnear, float tfar, const Triangle4& tri, int count,
                                    float* t_out, float* u_out, float* v_out) {
    const __m128 ox = _mm_set1_ps(r.org[r.kx]), oy = _mm_set1_ps(r.org[r.ky]), oz = _mm_set1_ps(r.org[r.kz]);
    const __m128 sx = _mm_set1_ps(r.Sx), sy = _mm_set1_ps(r.Sy), sz = _mm_set1_ps(r.Sz);
    __m128 X[3], Y[3], Z[3];
    for (int c = 0; c < 3; ++c) {
        const __m128 px = _mm_sub_ps(_mm_load_ps(tri.v[c][r.kx]), ox);
        const __m128 py = _mm_sub_ps(_mm_load_ps(tri.v[c][r.ky]), oy);
        const __m128 pz = _mm_sub_ps(_mm_load_ps(tri.v[c][r.kz]), oz);
        X[c] = _mm_sub_ps(px, _mm_mul_ps(sx, pz));
        Y[c] = _mm_sub_ps(py, _mm_mul_ps(sy, pz));
        Z[c] = pz;
    }
    // U = Cx*By - Cy*Bx, V = Ax*Cy - Ay*Cx, W = Bx*Ay - By*Ax
    __m128 u = _mm_sub_ps(_mm_mul_ps(X[2], Y[1]), _mm_mul_ps(Y[2], X[1]));
    __m128 v = _mm_sub_ps(_mm_mul_ps(X[0], Y[2]), _mm_mul_ps(Y[0], X[2]));
    __m128 w = _mm_sub_ps(_mm_mul_ps(X[1], Y[0]), _mm_mul_ps(Y[1], X[0]));
    const __m128 zero = _mm_setzero_ps();
    const uint32_t lanes = (1u << count) - 1u;
    const uint32_t on_edge = uint32_t(_mm_movemask_ps(_mm_or_ps(_mm_or_ps(_mm_cmpeq_ps(u, zero), _mm_cmpeq_ps(v, zero)),
                                                                _mm_cmpeq_ps(w, zero)))) & lanes;
    if (on_edge) {  // on an edge: recompute those lanes in double, exactly as the scalar test does
        alignas(16) float U[4], V[4], W[4], Xs[3][4], Ys[3][4];
        _mm_store_ps(U, u), _mm_store_ps(V, v), _mm_store_ps(W, w);
        for (int c = 0; c < 3; ++c) _mm_store_ps(Xs[c], X[c]), _mm_store_ps(Ys[c], Y[c]);
        for (uint32_t m = on_edge; m; m &= m - 1) {
            const int i = __builtin_ctz(m);
            const double Ax = Xs[0][i], Ay = Ys[0][i], Bx = Xs[1][i], By = Ys[1][i], Cx = Xs[2][i], Cy = Ys[2][i];
            U[i] = float(Cx * By - Cy * Bx);
            V[i] = float(Ax * Cy - Ay * Cx);
            W[i] = float(Bx * Ay - By * Ax);
        }
        u = _mm_load_ps(U), v = _mm_load_ps(V), w = _mm_load_ps(W);
    }
    const __m128 any_neg = _mm_or_ps(_mm_or_ps(_mm_cmplt_ps(u, zero), _mm_cmplt_ps(v, zero)), _mm_cmplt_ps(w, zero));
    const __m128 any_pos = _mm_or_ps(_mm_or_ps(_mm_cmpgt_ps(u, zero), _mm_cmpgt_ps(v, zero)), _mm_cmpgt_ps(w, zero));
    uint32_t mask = uint32_t(~_mm_movemask_ps(_mm_and_ps(any_neg, any_pos))) & lanes;
    if (!mask) return 0;
    const __m128 det = _mm_add_ps(_mm_add_ps(u, v), w);
    const __m128 uA = _mm_mul_ps(u, _mm_mul_ps(sz, Z[0])), vB = _mm_mul_ps(v, _mm_mul_ps(sz, Z[1])),
                 wC = _mm_mul_ps(w, _mm_mul_ps(sz, Z[2]));
    const __m128 T = _mm_add_ps(_mm_add_ps(uA, vB), wC);
    // depths_cancel, lane by lane: those lanes skip the pre-test and take plane_distance below.
    const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7FFFFFFF));
    const __m128 sum_abs = _mm_add_ps(_mm_add_ps(_mm_and_ps(uA, abs_mask), _mm_and_ps(vB, abs_mask)), _mm_and_ps(wC, abs_mask));
    const __m128 cancel = _mm_cmpgt_ps(sum_abs, _mm_mul_ps(_mm_set1_ps(kTriangleCancellation), _mm_and_ps(T, abs_mask)));
    // Division-free range pre-test, sign-aware (det > 0 or not, as the scalar branch), and det == 0.
    const __m128 near_det = _mm_mul_ps(_mm_mul_ps(_mm_set1_ps(tnear), det), _mm_set1_ps(kTriangleNearSlack));
    const __m128 far_det = _mm_mul_ps(_mm_mul_ps(_mm_set1_ps(tfar), det), _mm_set1_ps(kTriangleFarSlack));
    const __m128 pos = _mm_cmpgt_ps(det, zero);
    const __m128 out_pos = _mm_and_ps(pos, _mm_or_ps(_mm_cmplt_ps(T, near_det), _mm_cmpgt_ps(T, far_det)));
    const __m128 out_neg = _mm_andnot_ps(pos, _mm_or_ps(_mm_cmpgt_ps(T, near_det), _mm_cmplt_ps(T, far_det)));
    __m128 out = _mm_or_ps(_mm_cmpeq_ps(det, zero), _mm_andnot_ps(cancel, _mm_or_ps(out_pos, out_neg)));
    mask &= ~uint32_t(_mm_movemask_ps(out));
    if (!mask) return 0;
    const __m128 inv = _mm_div_ps(_mm_set1_ps(1.0f), det);
    __m128 t = _mm_mul_ps(T, inv);
    const __m128 bu = _mm_mul_ps(v, inv), bv = _mm_mul_ps(w, inv);
    if (const uint32_t cancelling = uint32_t(_mm_movemask_ps(cancel)) & mask) {
        _mm_store_ps(t_out, t);
        for (uint32_t m = cancelling; m; m &= m - 1) {
            const int i = __builtin_ctz(m);
            t_out[i] = plane_distance(r, tri.corner(0, i), tri.corner(1, i), tri.corner(2, i));
        }
        t = _mm_load_ps(t_out);
    }
    // !(t >= tnear && t <= tfar) and !(t <= FLT_MAX && |u| <= FLT_MAX && |v| <= FLT_MAX), NaN included.
    const __m128 big = _mm_set1_ps(FLT_MAX);
    const __m128 in = _mm_and_ps(_mm_and_ps(_mm_cmpge_ps(t, _mm_set1_ps(tnear)), _mm_cmple_ps(t, _mm_set1_ps(tfar))),
                                 _mm_and_ps(_mm_cmple_ps(t, big), _mm_and_ps(_mm_cmple_ps(_mm_and_ps(bu, abs_mask), big),
                                                                             _mm_cmple_ps(_mm_and_ps(bv, abs_mask), big))));
    mask &= uint32_t(_mm_movemask_ps(in));
    _mm_store_ps(t_out, t);
    _mm_store_ps(u_out, bu);
    _mm_store_ps(v_out, bv);
    return mask;
}

}  // namespace stbvh
