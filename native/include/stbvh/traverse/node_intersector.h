#pragma once
/// \file One test of a ray against all N children of a node at the ray's time: boxes are interpolated
/// (lower + t * dlower) and slab-tested in one SIMD operation (AVX2 for N = 8, SSE for N = 4 and for N = 8 without AVX2, scalar
/// otherwise). Spatial-temporal nodes also mask children whose interval misses the ray time.

#include <cfloat>
#include <cstddef>
#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__AVX2__) || defined(__SSE4_1__)
#include <immintrin.h>
#endif

#include "stbvh/bvh/node.h"
#include "stbvh/math/ray.h"
#include "stbvh/util/inline.h"

namespace stbvh {

/// Far distances are scaled up by this (Ize 2013, "Robust BVH ray traversal": 1 + 2 gamma_3).
inline constexpr float kRobustFar = 1.0f + 8.0f * FLT_EPSILON;

/// The next float above x (x for +inf and NaN); next_down(x) = -next_up(-x). Inline bit steps (nextafterf is a call).
inline float next_up(float x) {
    if (!(x < INFINITY)) return x;
    if (x == 0.0f) return FLT_TRUE_MIN;
    uint32_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    bits += x > 0.0f ? 1u : uint32_t(-1);
    std::memcpy(&x, &bits, sizeof bits);
    return x;
}
inline float next_down(float x) { return -next_up(-x); }

/// Per-ray constants for node tests: reciprocal direction and near/far plane offsets into a node, and the
/// constants of the fused form (Embree's): a slab distance is fma(plane, rdir, -org * rdir), one instruction.
/// org * rdir is rounded once; to stay conservative the near form subtracts it rounded up and the far form
/// rounded down (one ulp each way), so the fused distances bound the exact (plane - org) * rdir as the
/// subtract-then-multiply form does, and the far side's robust factor is folded into its own rdir.
template <int N>
struct NodeRay {
    float org[3], rdir[3];
    float rdir_far[3];                   ///< rdir * kRobustFar
    float org_rdir_near[3];              ///< >= org * rdir (exactly)
    float org_rdir_far[3];               ///< <= org * rdir_far (exactly)
    int near_off[3], far_off[3];  ///< float offsets of the near/far lower-or-upper array of each axis
    float tnear, tfar, time;
    /// Some direction component is exactly 0 (rdir = +-inf): plane * inf - org * inf would be inf - inf, so
    /// such rays take the subtract-then-multiply form.
    bool exact_axis = false;

    STBVH_INLINE explicit NodeRay(const Ray& r) : tnear(r.tnear), tfar(r.tfar), time(r.time) {
        for (int a = 0; a < 3; ++a) {
            float d = r.dir[a];
            // Tiny components are clamped (as Embree does); an exact 0 keeps rdir = +-inf: a slab the ray runs
            // inside gives -inf/+inf, and one whose face the origin lies on gives 0 * inf = NaN, which the min/max
            // below ignore (NaN never tightens [tn, tf]), so a ray along a box face still enters the box.
            if (d != 0.0f && std::fabs(d) < 1e-18f) d = std::copysign(1e-18f, d);
            exact_axis |= d == 0.0f;
            org[a] = r.org[a];
            rdir[a] = 1.0f / d;
            rdir_far[a] = rdir[a] * kRobustFar;
            org_rdir_near[a] = next_up(org[a] * rdir[a]);
            org_rdir_far[a] = next_down(org[a] * rdir_far[a]);
            const bool neg = rdir[a] < 0.0f;
            near_off[a] = (2 * a + (neg ? 1 : 0)) * N;
            far_off[a] = (2 * a + (neg ? 0 : 1)) * N;
        }
    }
};

/// Offset (in floats) of the deltas after the six bound arrays.
template <int N>
inline constexpr int kDeltaOffset = kPlanes * N;
// The deltas of a spatial node follow the bounds of its StaticNode base directly.
static_assert(offsetof(StaticNode<8>, bounds) + kDeltaOffset<8> * sizeof(float) == sizeof(StaticNode<8>));
static_assert(offsetof(StaticNode<4>, bounds) + kDeltaOffset<4> * sizeof(float) == sizeof(StaticNode<4>));
/// Scalar reference for any N: `base` points at the node's bound planes; with `Moving` the deltas follow them.
/// Returns the hit mask, writes entry distances.
template <int N, bool Moving>
inline uint32_t intersect_node_scalar(const float* base, const NodeRay<N>& r, float tfar, float* dist) {
    uint32_t mask = 0;
    for (int i = 0; i < N; ++i) {
        float tn = r.tnear, tf = tfar;
        for (int a = 0; a < 3; ++a) {
            float nb = base[r.near_off[a] + i], fb = base[r.far_off[a] + i];
            if constexpr (Moving) {
                nb += r.time * base[r.near_off[a] + kDeltaOffset<N> + i];
                fb += r.time * base[r.far_off[a] + kDeltaOffset<N> + i];
            }
            tn = std::max(tn, (nb - r.org[a]) * r.rdir[a]);  // std::max/min return the first operand for a NaN second
            tf = std::min(tf, (fb - r.org[a]) * r.rdir[a] * kRobustFar);
        }
        dist[i] = tn;
        if (tn <= tf) mask |= 1u << i;
    }
    return mask;
}

#if defined(__AVX2__) && defined(__FMA__)
/// The 8-wide test. `Fused` (NodeRay): per axis one FMA for the near and one for the far planes, with org * rdir
/// precomputed; otherwise subtract, then multiply (for rays with an axis-parallel direction component).
template <bool Moving, bool Fused>
inline uint32_t intersect_node_avx2(const float* base, const NodeRay<8>& r, float tfar, float* dist) {
    const __m256 t = _mm256_set1_ps(r.time);
    __m256 tn = _mm256_set1_ps(r.tnear), tf = _mm256_set1_ps(tfar);
    for (int a = 0; a < 3; ++a) {
        __m256 nb = _mm256_load_ps(base + r.near_off[a]), fb = _mm256_load_ps(base + r.far_off[a]);
        if constexpr (Moving) {
            nb = _mm256_fmadd_ps(t, _mm256_load_ps(base + r.near_off[a] + kDeltaOffset<8>), nb);
            fb = _mm256_fmadd_ps(t, _mm256_load_ps(base + r.far_off[a] + kDeltaOffset<8>), fb);
        }
        // Slab distance first: MAXPS/MINPS return the second operand when either is NaN (see NodeRay).
        if constexpr (Fused) {
            tn = _mm256_max_ps(_mm256_fmsub_ps(nb, _mm256_set1_ps(r.rdir[a]), _mm256_set1_ps(r.org_rdir_near[a])), tn);
            tf = _mm256_min_ps(_mm256_fmsub_ps(fb, _mm256_set1_ps(r.rdir_far[a]), _mm256_set1_ps(r.org_rdir_far[a])), tf);
        } else {
            const __m256 o = _mm256_set1_ps(r.org[a]), rd = _mm256_set1_ps(r.rdir[a]);
            tn = _mm256_max_ps(_mm256_mul_ps(_mm256_sub_ps(nb, o), rd), tn);
            tf = _mm256_min_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_sub_ps(fb, o), rd), _mm256_set1_ps(kRobustFar)), tf);
        }
    }
    _mm256_storeu_ps(dist, tn);
    return uint32_t(_mm256_movemask_ps(_mm256_cmp_ps(tn, tf, _CMP_LE_OQ)));
}
/// Either form, as the ray needs.
template <bool Moving>
inline uint32_t intersect_node_simd(const float* base, const NodeRay<8>& r, float tfar, float* dist) {
    return r.exact_axis ? intersect_node_avx2<Moving, false>(base, r, tfar, dist) : intersect_node_avx2<Moving, true>(base, r, tfar, dist);
}
inline uint32_t time_mask_simd(const TemporalNode<8>& node, float time) {
    const __m256 t = _mm256_set1_ps(time);
    const __m256 in = _mm256_and_ps(_mm256_cmp_ps(_mm256_load_ps(node.time_lower), t, _CMP_LE_OQ),
                                    _mm256_cmp_ps(t, _mm256_load_ps(node.time_upper), _CMP_LT_OQ));
    return uint32_t(_mm256_movemask_ps(in));
}
#endif

#if defined(__SSE4_1__)
/// SSE test for N = 4, and for N = 8 in two halves on CPUs without AVX2 (the baseline kernels).
template <int N, bool Moving>
inline uint32_t intersect_node_sse(const float* base, const NodeRay<N>& r, float tfar, float* dist) {
    const __m128 t = _mm_set1_ps(r.time);
    uint32_t mask = 0;
    for (int h = 0; h < N; h += 4) {
        __m128 tn = _mm_set1_ps(r.tnear), tf = _mm_set1_ps(tfar);
        for (int a = 0; a < 3; ++a) {
            __m128 nb = _mm_load_ps(base + r.near_off[a] + h), fb = _mm_load_ps(base + r.far_off[a] + h);
            if constexpr (Moving) {
                nb = _mm_add_ps(nb, _mm_mul_ps(t, _mm_load_ps(base + r.near_off[a] + kDeltaOffset<N> + h)));
                fb = _mm_add_ps(fb, _mm_mul_ps(t, _mm_load_ps(base + r.far_off[a] + kDeltaOffset<N> + h)));
            }
            const __m128 o = _mm_set1_ps(r.org[a]), rd = _mm_set1_ps(r.rdir[a]);
            tn = _mm_max_ps(_mm_mul_ps(_mm_sub_ps(nb, o), rd), tn);  // slab distance first: NaN ignored (see NodeRay)
            tf = _mm_min_ps(_mm_mul_ps(_mm_mul_ps(_mm_sub_ps(fb, o), rd), _mm_set1_ps(kRobustFar)), tf);
        }
        _mm_storeu_ps(dist + h, tn);
        mask |= uint32_t(_mm_movemask_ps(_mm_cmple_ps(tn, tf))) << h;
    }
    return mask;
}
inline uint32_t time_mask_simd(const TemporalNode<4>& node, float time) {
    const __m128 t = _mm_set1_ps(time);
    return uint32_t(_mm_movemask_ps(
        _mm_and_ps(_mm_cmple_ps(_mm_load_ps(node.time_lower), t), _mm_cmplt_ps(t, _mm_load_ps(node.time_upper)))));
}
#endif

/// Hit mask of all children of a node (SIMD where available); entry distances go to `dist`. `Moving`
/// selects linear bounds (spatial and spatial-temporal nodes) over plain boxes (static nodes).
template <int N, bool Moving>
inline uint32_t intersect_node(const StaticNode<N>& node, const NodeRay<N>& r, float tfar, float* dist) {
    const float* base = &node.bounds[0][0];
#if defined(__AVX2__) && defined(__FMA__)
    if constexpr (N == 8) return intersect_node_simd<Moving>(base, r, tfar, dist);
#endif
#if defined(__SSE4_1__)
    if constexpr (N % 4 == 0) return intersect_node_sse<N, Moving>(base, r, tfar, dist);
#endif
    return intersect_node_scalar<N, Moving>(base, r, tfar, dist);
}

/// Mask of the children of a spatial-temporal node whose interval [lower, upper) contains `time`.
template <int N>
inline uint32_t time_mask(const TemporalNode<N>& node, float time) {
#if defined(__AVX2__) && defined(__FMA__)
    if constexpr (N == 8) return time_mask_simd(node, time);
#endif
#if defined(__SSE4_1__)
    if constexpr (N == 4) return time_mask_simd(node, time);
#endif
    uint32_t m = 0;
    for (int i = 0; i < N; ++i) m |= uint32_t(node.time_lower[i] <= time && time < node.time_upper[i]) << i;
    return m;
}

}  // namespace stbvh
