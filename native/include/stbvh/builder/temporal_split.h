#pragma once
/// \file Temporal split (paper section 3.3): split the set's time range at its centre, aligned to a time
/// step of the primitive with the most segments; every primitive is re-bounded for each half.

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "stbvh/builder/build_set.h"
#include "stbvh/builder/rebound_copy.h"

namespace stbvh {

/// A chosen temporal split at `time`.
struct TemporalSplit {
    float cost = std::numeric_limits<float>::infinity();  ///< sum over halves of SA' * |X|_s * T
    float time = 0.0f;
    bool valid() const { return std::isfinite(cost); }
};

/// The centre of the set's range rounded to a time step of the geometry with the most segments; NaN if
/// that lands on (or outside) the range ends from both sides.
inline float aligned_split_time(const Scene& scene, const BuildSet& set) {
    const MotionGeometry& g = scene.geometries[set.info.max_segments_geom];
    const TimeRange r = set.range;
    if (g.steps < 2) return NAN;
    const float tb = g.time_range.lower, dt = g.time_range.size(), segs = float(g.segments());
    const float local = (r.center() - tb) / dt * segs;
    for (float k : {std::round(local), std::floor(local), std::ceil(local)}) {
        const float t = tb + k / segs * dt;
        if (t > r.lower && t < r.upper) return t;
    }
    return NAN;
}

/// Aggregates of one half while evaluating a temporal split.
struct HalfSums {
    LBBox3f lbounds;
    size_t segments = 0;
};

/// MBSAH cost of splitting the set's range at the aligned centre time (`linear_once`: see make_prim_ref).
inline TemporalSplit find_temporal_split(const Scene& scene, const BuildSet& set, int block, bool linear_once, size_t grain = 4096) {
    TemporalSplit split;
    const float t = aligned_split_time(scene, set);
    if (!std::isfinite(t)) return split;
    const TimeRange left(set.range.lower, t), right(t, set.range.upper);
    const PrimRef* refs = set.data();
    using Pair = std::pair<HalfSums, HalfSums>;
    auto body = [&](const tbb::blocked_range<size_t>& r, Pair acc) {
        PrimRef p;
        for (size_t i = r.begin(); i != r.end(); ++i) {
            if (make_prim_ref(scene, refs[i].geom_id, refs[i].prim_id, left, p, linear_once))
                acc.first.lbounds.extend(p.lbounds), acc.first.segments += p.active_segments;
            if (make_prim_ref(scene, refs[i].geom_id, refs[i].prim_id, right, p, linear_once))
                acc.second.lbounds.extend(p.lbounds), acc.second.segments += p.active_segments;
        }
        return acc;
    };
    const size_t n = set.size();
    Pair sums = n < grain ? body(tbb::blocked_range<size_t>(0, n), Pair{})
                          : tbb::parallel_reduce(tbb::blocked_range<size_t>(0, n, grain), Pair{}, body,
                                                 [](Pair a, const Pair& b) {
                                                     a.first.lbounds.extend(b.first.lbounds);
                                                     a.first.segments += b.first.segments;
                                                     a.second.lbounds.extend(b.second.lbounds);
                                                     a.second.segments += b.second.segments;
                                                     return a;
                                                 });
    auto side = [block](const HalfSums& h, TimeRange r) {
        return h.segments ? h.lbounds.center_box().half_area() * sah_blocks(h.segments, block) * r.size() : 0.0f;
    };
    split.time = t;
    split.cost = side(sums.first, left) + side(sums.second, right);
    return split;
}

/// Re-bound the slice of `set` to `set.range` in place and compute its figures: the references alive in the range
/// come first (set.end then ends after them), the others stay unchanged at the back of the slice. The slice thus
/// keeps every primitive (by geometry and primitive id), so another interval of the same slice can be re-bounded
/// from it later (BuildConfig::sequential_temporal). `linear_once`: see make_prim_ref.
inline void rebound_in_place(const Scene& scene, BuildSet& set, bool linear_once, size_t grain = 4096) {
    PrimRef* refs = set.data();
    const TimeRange range = set.range;
    PrimRef* alive = std::partition(refs, refs + set.size(), [&](const PrimRef& p) {
        return active_segment_count(scene.geometries[p.geom_id], range) > 0;
    });
    const size_t n = size_t(alive - refs);
    auto rebound = [&](size_t begin, size_t end) {
        for (size_t i = begin; i < end; ++i) make_prim_ref(scene, refs[i].geom_id, refs[i].prim_id, range, refs[i], linear_once);
    };
    set.end = set.begin + n;
    if (n < grain) {  // one pass: re-bound and take the figures
        SetInfoAccumulator acc;
        for (size_t i = 0; i < n; ++i) {
            make_prim_ref(scene, refs[i].geom_id, refs[i].prim_id, range, refs[i], linear_once);
            acc.add(scene, refs[i]);
        }
        set.info = acc.get();
        return;
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, grain), [&](const tbb::blocked_range<size_t>& r) { rebound(r.begin(), r.end()); });
    set.info = compute_set_info(scene, refs, n);
}

/// Perform a temporal split: the left half gets a new reference array, the right half is re-bounded in
/// place (rebound_in_place). Primitives not alive in a half are left out of it; a half may end up empty.
inline void perform_temporal_split(const Scene& scene, BuildSet& set, float time, MemoryCounter* counter, bool linear_once,
                                   BuildSet& left, BuildSet& right) {
    const TimeRange lr(set.range.lower, time), rr(time, set.range.upper);
    auto lrefs = std::make_shared<PrimRefVector>(CountingAllocator<PrimRef>(counter));
    left.info = rebound_copy(scene, set.data(), set.size(), lr, linear_once, *lrefs);
    left.refs = std::move(lrefs);
    left.begin = 0;
    left.end = left.refs->size();
    left.range = lr;
    right = set;
    right.range = rr;
    rebound_in_place(scene, right, linear_once);
}

}  // namespace stbvh
