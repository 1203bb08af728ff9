#pragma once
/// \file The build's first reference array: one reference per primitive alive in the build range, made in parallel.
/// Whether a primitive is alive depends on its geometry only, so every geometry's references have a known place
/// (geometry order, then primitive order) and the array is the same whatever the thread count.

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <vector>

#include "stbvh/builder/prim_ref.h"

namespace stbvh {

/// Fill `out` with the references of every primitive alive in `range` (geometry by geometry, primitives in order;
/// `linear_once`: see make_prim_ref) and return the union of the alive geometries' time ranges within `range`
/// (empty if none is alive).
inline TimeRange make_root_refs(const Scene& scene, TimeRange range, bool linear_once, PrimRefVector& out, size_t grain = 2048) {
    const size_t count = scene.geometries.size();
    std::vector<size_t> first(count + 1, 0);  // first reference of each geometry; alive ones only get a slot
    TimeRange alive(1.0f, 0.0f);
    for (size_t g = 0; g < count; ++g) {
        const MotionGeometry& geom = scene.geometries[g];
        const bool live = geom.num_prims > 0 && active_segment_count(geom, range) > 0;
        first[g + 1] = first[g] + (live ? geom.num_prims : 0);
        if (live) alive = merge(alive, intersect(geom.time_range, range));
    }
    out.resize(first[count]);
    PrimRef* refs = out.data();
    tbb::parallel_for(size_t(0), count, [&](size_t g) {
        const size_t n = first[g + 1] - first[g];
        if (n == 0) return;
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, grain), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t i = r.begin(); i != r.end(); ++i)
                make_prim_ref(scene, uint32_t(g), uint32_t(i), range, refs[first[g] + i], linear_once);
        });
    });
    return alive;
}

}  // namespace stbvh
