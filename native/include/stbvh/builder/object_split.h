#pragma once
/// \file Binned object split: bin primitive centres (at the centre time) along each axis, sweep the MBSAH
/// over the bin boundaries. Counts are active segments; areas are those of the centre-time boxes.

#include <immintrin.h>

#include <array>
#include <cstddef>

#include "stbvh/builder/build_set.h"
#include "stbvh/builder/simd_lbbox.h"

namespace stbvh {

/// A chosen object split: primitives with bin index < `pos` on `axis` go left.
struct ObjectSplit {
    float cost = std::numeric_limits<float>::infinity();  ///< sum over sides of SA' * |X|_s (times T by caller)
    int axis = -1, pos = 0;
    float offset = 0.0f, scale = 0.0f;  ///< bin(c) = clamp(int((c - offset) * scale), 0, bins - 1)
    int bins = 0;
    BBox3f left_box, right_box;  ///< the halves' bounds at the centre time (the spatial split's overlap test)
    bool valid() const { return axis >= 0; }
    STBVH_INLINE int bin_of(const PrimRef& p) const {
        const int b = int((p.center(axis) - offset) * scale);
        return std::min(std::max(b, 0), bins - 1);
    }
};

/// Up to 32 bins per axis.
inline constexpr int kMaxBins = 32;

/// Per-axis bins: merged local linear bounds and segment counts. Only the first `bins` entries are used
/// (and cleared): small sets use few bins, and clearing all 32 would dominate their cost.
struct ObjectBins {
    SimdLBBox bounds[3][kMaxBins];
    size_t segments[3][kMaxBins];
    void clear(int bins) {
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < bins; ++b) bounds[a][b].clear(), segments[a][b] = 0;
    }
    void merge(const ObjectBins& o, int bins) {
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < bins; ++b) bounds[a][b].extend(o.bounds[a][b]), segments[a][b] += o.segments[a][b];
    }
};

/// Best binned object split of a set, or an invalid split when all centres coincide.
inline ObjectSplit find_object_split(const BuildSet& set, int max_bins, int block = 1, size_t grain = 8192) {
    const size_t n = set.size();
    const int bins = std::max(2, std::min(std::min(max_bins, kMaxBins), int(4 + 0.05f * float(n))));
    const BBox3f& cb = set.info.centers;
    const Vec3f extent = cb.size();
    std::array<float, 3> scale{};
    for (int a = 0; a < 3; ++a) scale[a] = extent[a] > 0.0f ? float(bins) * 0.99999f / extent[a] : 0.0f;

    const PrimRef* refs = set.data();
    // Static bounds (every static mesh): bin the start bounds only and copy them to the end afterwards, the
    // same bins at half the merging work.
    const bool start_only = set.info.static_bounds;
    // The bins of all three axes at once, as ObjectSplit::bin_of computes them one axis at a time.
    const __m128 lower = _mm_setr_ps(cb.lower.x, cb.lower.y, cb.lower.z, 0.0f);
    const __m128 scales = _mm_setr_ps(scale[0], scale[1], scale[2], 0.0f);
    const __m128i last_bin = _mm_set1_epi32(bins - 1);
    auto accumulate = [&](ObjectBins& acc, size_t begin, size_t end) {
        for (size_t i = begin; i != end; ++i) {
            const __m128 c = simd_center(refs[i]);
            const __m128i bin = _mm_cvttps_epi32(_mm_mul_ps(_mm_sub_ps(c, lower), scales));
            alignas(16) int b[4];
            _mm_store_si128(reinterpret_cast<__m128i*>(b), _mm_min_epi32(_mm_max_epi32(bin, _mm_setzero_si128()), last_bin));
            for (int a = 0; a < 3; ++a) {
                if (start_only) acc.bounds[a][b[a]].extend_start(refs[i]);
                else acc.bounds[a][b[a]].extend(refs[i]);
                acc.segments[a][b[a]] += refs[i].active_segments;
            }
        }
    };
    ObjectBins all;
    all.clear(bins);
    if (n < grain) {
        accumulate(all, 0, n);
    } else {
        all = tbb::parallel_reduce(
            tbb::blocked_range<size_t>(0, n, grain), all,
            [&](const tbb::blocked_range<size_t>& r, ObjectBins acc) { accumulate(acc, r.begin(), r.end()); return acc; },
            [&](ObjectBins a, const ObjectBins& b) { a.merge(b, bins); return a; });
    }
    if (start_only)
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < bins; ++b) all.bounds[a][b].static_to_end();

    ObjectSplit best;
    for (int a = 0; a < 3; ++a) {
        if (scale[a] == 0.0f) continue;
        // Right-to-left sweep of areas and counts, then the left-to-right cost sweep. Entries 1 to bins - 1 are
        // written before they are read; no zero fill (a `rep stos` that cost a fifth of the sweep).
        std::array<float, kMaxBins> right_cost;
        std::array<size_t, kMaxBins> right_count;
        std::array<SimdLBBox, kMaxBins> right_bounds;
        SimdLBBox acc;
        acc.clear();
        size_t cnt = 0;
        for (int b = bins - 1; b > 0; --b) {
            acc.extend(all.bounds[a][b]);
            cnt += all.segments[a][b];
            right_cost[b] = acc.center_half_area() * sah_blocks(cnt, block);
            right_count[b] = cnt;
            right_bounds[b] = acc;
        }
        acc.clear();
        cnt = 0;
        for (int b = 1; b < bins; ++b) {
            acc.extend(all.bounds[a][b - 1]);
            cnt += all.segments[a][b - 1];
            if (cnt == 0 || right_count[b] == 0) continue;
            const float cost = acc.center_half_area() * sah_blocks(cnt, block) + right_cost[b];
            if (cost < best.cost)
                best = {cost, a, b, cb.lower[a], scale[a], bins, acc.get().center_box(), right_bounds[b].get().center_box()};
        }
    }
    return best;
}

}  // namespace stbvh
