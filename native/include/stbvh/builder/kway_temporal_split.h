#pragma once
/// \file K-way temporal split with look-ahead (beyond the paper): cut the set's range into k = 2, 4 or 8
/// intervals at time steps of the primitive with the most segments, and cost each interval by what it would do
/// next (a leaf or its best object split, after re-bounding every primitive to the interval). Where primitives
/// sweep far (fast multi-turn rotation), no single split shrinks the bounds: an object split sees primitives
/// whose sweeps cover the whole ring, and one temporal split in the middle does not shrink them either. The
/// look-ahead sees that the sweeps of shorter intervals do shrink, and k intervals fill an N-wide node at once.

#include <cmath>

#include "stbvh/builder/object_split.h"
#include "stbvh/builder/temporal_split.h"

namespace stbvh {

/// Most intervals of one k-way split.
inline constexpr int kMaxKWay = 8;

/// A chosen k-way temporal split: intervals [times[i], times[i + 1]) for i < count.
struct KWaySplit {
    float cost = std::numeric_limits<float>::infinity();  ///< sum over intervals of their look-ahead cost
    int count = 0;
    float times[kMaxKWay + 1] = {};
    bool valid() const { return std::isfinite(cost) && count >= 2; }
};

/// Interval ends cutting `range` into k equal parts, each inner end rounded to a time step of `g` (steps that
/// round onto each other or onto the range ends are dropped). Returns the number of intervals (>= 1).
inline int kway_split_times(const MotionGeometry& g, TimeRange range, int k, float* times) {
    int count = 0;
    times[0] = range.lower;
    if (g.steps >= 2) {
        const float tb = g.time_range.lower, dt = g.time_range.size(), segs = float(g.segments());
        for (int j = 1; j < k; ++j) {
            const float local = (range.lower + range.size() * float(j) / float(k) - tb) / dt * segs;
            const float t = tb + std::round(local) / segs * dt;
            if (t > times[count] && t < range.upper) times[++count] = t;
        }
    }
    times[++count] = range.upper;
    return count;
}

/// Settings the look-ahead needs (from BuildConfig).
struct KWayCosts {
    float traversal_cost, intersection_cost;
    int block, max_bins;
    bool linear_once;  ///< count_linear_motion_once (make_prim_ref)
};

/// What a set would cost one level further down: min(leaf cost, C_T * SA'(X) T + C_I * its best object split
/// cost). `refs` holds the set's references over `range` (it is borrowed, not kept).
inline float next_level_cost(const Scene& scene, PrimRefVector& refs, TimeRange range, const KWayCosts& c) {
    if (refs.empty()) return 0.0f;
    BuildSet sub;
    sub.refs = std::shared_ptr<PrimRefVector>(&refs, [](PrimRefVector*) {});  // borrowed, never freed here
    sub.begin = 0, sub.end = refs.size();
    sub.range = range;
    sub.info = compute_set_info(scene, sub.data(), sub.size());
    const float wa = sub.weighted_area();
    float best = c.intersection_cost * sah_blocks(sub.info.segments, c.block) * wa;
    const ObjectSplit os = find_object_split(sub, c.max_bins, c.block);
    if (os.valid()) best = std::min(best, c.traversal_cost * wa + c.intersection_cost * os.cost * range.size());
    return best;
}

/// Look-ahead cost of cutting the set's range at `times` (count intervals): the next-level cost of each
/// interval with its primitives re-bounded to it. `scratch` holds one interval's references at a time.
inline float kway_lookahead_cost(const Scene& scene, const BuildSet& set, const float* times, int count, const KWayCosts& c,
                                 PrimRefVector& scratch) {
    float total = 0.0f;
    const PrimRef* refs = set.data();
    for (int i = 0; i < count; ++i) {
        const TimeRange r(times[i], times[i + 1]);
        scratch.clear();
        PrimRef p;
        for (size_t k = 0; k < set.size(); ++k)
            if (make_prim_ref(scene, refs[k].geom_id, refs[k].prim_id, r, p, c.linear_once)) scratch.push_back(p);
        total += next_level_cost(scene, scratch, r, c);
    }
    return total;
}

/// The same look-ahead for an object split, so the two compare fairly: the next-level cost of both sides.
inline float object_lookahead_cost(const Scene& scene, const BuildSet& set, const ObjectSplit& os, const KWayCosts& c,
                                   PrimRefVector& scratch) {
    float total = 0.0f;
    const PrimRef* refs = set.data();
    for (int side = 0; side < 2; ++side) {
        scratch.clear();
        for (size_t k = 0; k < set.size(); ++k)
            if ((os.bin_of(refs[k]) < os.pos) == (side == 0)) scratch.push_back(refs[k]);
        total += next_level_cost(scene, scratch, set.range, c);
    }
    return total;
}

/// Best k-way split for k in {2, 4, ..., max_k} (max_k <= kMaxKWay) by look-ahead cost; `scratch` is reused.
inline KWaySplit find_kway_temporal_split(const Scene& scene, const BuildSet& set, int max_k, const KWayCosts& c,
                                          PrimRefVector& scratch) {
    KWaySplit best;
    const MotionGeometry& g = scene.geometries[set.info.max_segments_geom];
    int last_count = 0;
    for (int k = 2; k <= std::min(max_k, kMaxKWay); k *= 2) {
        KWaySplit s;
        s.count = kway_split_times(g, set.range, k, s.times);
        if (s.count < 2 || s.count == last_count) continue;  // no new cut points at this k
        last_count = s.count;
        s.cost = kway_lookahead_cost(scene, set, s.times, s.count, c, scratch);
        if (s.cost < best.cost) best = s;
    }
    return best;
}

/// Perform a k-way split into `out[0 .. count)`: interval i < count - 1 gets a new reference array, the last
/// is re-bounded in place. A set may end up empty (dead time).
inline void perform_kway_temporal_split(const Scene& scene, BuildSet& set, const float* times, int count, MemoryCounter* counter,
                                        bool linear_once, BuildSet* out) {
    BuildSet rest = set;
    for (int i = 0; i + 1 < count; ++i) {
        BuildSet right;
        perform_temporal_split(scene, rest, times[i + 1], counter, linear_once, out[i], right);
        rest = std::move(right);
    }
    out[count - 1] = std::move(rest);
}

}  // namespace stbvh
