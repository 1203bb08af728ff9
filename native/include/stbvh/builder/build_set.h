#pragma once
/// \file A set of build primitives over one time range, and the aggregate figures the MBSAH needs.

#include <algorithm>
#include <cstring>
#include <memory>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include "stbvh/builder/prim_ref.h"
#include "stbvh/builder/simd_lbbox.h"

namespace stbvh {

/// Aggregates of a set: merged linear bounds, centre bounds, segment counts, finest motion.
struct SetInfo {
    LBBox3f lbounds;               ///< merged local linear bounds over the set's range
    BBox3f centers;                ///< bounds of the primitives' centres at the centre time
    size_t segments = 0;           ///< active primitive segments |X|_s
    float min_segment_size = 2.0f; ///< smallest motion segment duration of any primitive
    uint32_t max_segments = 0;     ///< most total segments of any primitive
    uint32_t max_segments_geom = 0;///< geometry of that primitive (its steps align temporal splits)
    bool static_bounds = true;     ///< every primitive's bounds are bit for bit the same at both ends of the range
    bool static_triangles = true;  ///< every primitive is a triangle of a one-step geometry (spatial splits clip those)
    bool instances = false;        ///< some primitive is an instance (such a set makes leaves of one primitive)

    void merge(const SetInfo& o) {
        lbounds.extend(o.lbounds);
        centers.extend(o.centers);
        segments += o.segments;
        min_segment_size = std::min(min_segment_size, o.min_segment_size);
        if (o.max_segments > max_segments) max_segments = o.max_segments, max_segments_geom = o.max_segments_geom;
        static_bounds &= o.static_bounds;
        static_triangles &= o.static_triangles;
        instances |= o.instances;
    }
};

/// A slice [begin, end) of a shared primitive-reference array, valid over `range`.
struct BuildSet {
    std::shared_ptr<PrimRefVector> refs;
    size_t begin = 0, end = 0;
    TimeRange range;
    SetInfo info;
    size_t spare = 0;  ///< references spatial splits below this set may still add (its share of the duplication budget)

    size_t size() const { return end - begin; }
    PrimRef* data() const { return refs->data() + begin; }
    /// Time-weighted centre area SA'(X) * T(X) of the MBSAH.
    float weighted_area() const { return info.lbounds.center_box().half_area() * range.size(); }
};

/// SAH count of `segments` primitive segments intersected in blocks of `block` (ceil(segments / block)).
inline float sah_blocks(size_t segments, int block) { return float((segments + size_t(block) - 1) / size_t(block)); }

/// Duration of one motion segment of a primitive of `geom` (its whole range if static).
inline float segment_duration(const MotionGeometry& g) {
    return g.time_range.size() / float(std::max(g.segments(), 1u));
}

/// Accumulates SetInfo one reference at a time, with the bounds merged in SSE registers.
struct SetInfoAccumulator {
    SimdLBBox lb;
    __m128 center_lo = _mm_set1_ps(std::numeric_limits<float>::infinity());  ///< info.centers, in SSE lanes
    __m128 center_hi = _mm_set1_ps(-std::numeric_limits<float>::infinity());
    SetInfo info;
    bool empty = true;
    /// The geometry whose figures (segment duration, static triangles) were last merged: references come in runs of
    /// one geometry, and merging its figures again changes nothing (min and and are idempotent).
    uint32_t last_geom = 0xFFFFFFFFu;  // none yet
    SetInfoAccumulator() { lb.clear(); }
    /// Merge a reference. With `kStaticBounds` the caller knows its bounds are the same at both ends (it belongs to
    /// a static_bounds set): only its start bounds are merged, and get() copies them to the end.
    template <bool kStaticBounds = false>
    STBVH_INLINE void add(const Scene& scene, const PrimRef& p) {
        if constexpr (kStaticBounds) lb.extend_start(p);
        else lb.extend(p);
        empty = false;
        // BBox3f::extend's std::min(lower, c) and std::max(upper, c), lane by lane.
        const __m128 c = simd_center(p);
        center_lo = _mm_min_ps(c, center_lo), center_hi = _mm_max_ps(c, center_hi);
        info.segments += p.active_segments;
        if (p.geom_id != last_geom) {
            last_geom = p.geom_id;
            const MotionGeometry& g = scene.geometries[p.geom_id];
            info.min_segment_size = std::min(info.min_segment_size, segment_duration(g));
            info.static_triangles &= g.type == GeometryType::Triangles && g.steps == 1;
            info.instances |= g.type == GeometryType::Instance;
        }
        if (p.total_segments > info.max_segments) info.max_segments = p.total_segments, info.max_segments_geom = p.geom_id;
        if constexpr (!kStaticBounds)
            info.static_bounds &= std::memcmp(&p.lbounds.bounds0, &p.lbounds.bounds1, sizeof(BBox3f)) == 0;
    }
    SetInfo get() const {
        SetInfo out = info;
        if (!empty) {
            // Static bounds: the end bounds are the start bounds bit for bit, whichever add merged them.
            SimdLBBox b = lb;
            if (info.static_bounds) b.static_to_end();
            out.lbounds.extend(b.get());
            alignas(16) float lo[4], hi[4];
            _mm_store_ps(lo, center_lo), _mm_store_ps(hi, center_hi);
            out.centers.extend(BBox3f({lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}));
        }
        return out;
    }
};

/// Compute the aggregates of a set (in parallel above `grain` primitives).
inline SetInfo compute_set_info(const Scene& scene, const PrimRef* refs, size_t n, size_t grain = 8192) {
    auto body = [&](const tbb::blocked_range<size_t>& r, SetInfo info) {
        SetInfoAccumulator acc;
        for (size_t i = r.begin(); i != r.end(); ++i) acc.add(scene, refs[i]);
        info.merge(acc.get());
        return info;
    };
    if (n < grain) return body(tbb::blocked_range<size_t>(0, n), SetInfo{});
    return tbb::parallel_reduce(tbb::blocked_range<size_t>(0, n, grain), SetInfo{}, body,
                                [](SetInfo a, const SetInfo& b) { a.merge(b); return a; });
}

/// Partition [begin, end) by `left` (those for which it holds first) and compute both sides' aggregates in the same
/// pass (the predicate is evaluated once per reference). Returns the first reference of the right side.
/// `kStaticBounds`: the slice is (part of) a static_bounds set (SetInfoAccumulator::add).
template <bool kStaticBounds, class Left>
PrimRef* partition_with_info(const Scene& scene, PrimRef* begin, PrimRef* end, Left left, SetInfo& left_info, SetInfo& right_info) {
    SetInfoAccumulator l, r;
    while (true) {
        while (begin < end && left(*begin)) l.add<kStaticBounds>(scene, *begin++);
        while (begin < end && !left(*(end - 1))) r.add<kStaticBounds>(scene, *--end);
        if (begin >= end) break;
        // The pair that trades places is merged before the swap writes it: loads of the just-stored references
        // (at other offsets than the stores) would wait for the stores to retire.
        --end;
        l.add<kStaticBounds>(scene, *end);
        r.add<kStaticBounds>(scene, *begin);
        std::swap(*begin++, *end);
    }
    left_info = l.get(), right_info = r.get();
    return begin;
}

}  // namespace stbvh
