#pragma once
/// \file A new reference array of the references of a slice alive in a time range, re-bounded to it, in the slice's
/// order (the left half of a temporal split). Large slices are done in parallel over blocks of a fixed size: each
/// block counts its alive references, the counts give each block its place, and each block re-bounds into place
/// and takes its figures, merged block by block in order, so the result does not depend on the thread count.

#include <tbb/parallel_for.h>

#include <vector>

#include "stbvh/builder/build_set.h"

namespace stbvh {

/// Append to `out` (empty) the references of [refs, refs + n) alive in `range`, re-bounded to it (`linear_once`: see
/// make_prim_ref), and return their figures.
inline SetInfo rebound_copy(const Scene& scene, const PrimRef* refs, size_t n, TimeRange range, bool linear_once, PrimRefVector& out,
                            size_t block = 4096) {
    auto alive = [&](const PrimRef& p) { return active_segment_count(scene.geometries[p.geom_id], range) > 0; };
    if (n < block) {
        out.reserve(n);
        PrimRef p;
        SetInfoAccumulator acc;
        for (size_t i = 0; i < n; ++i)
            if (make_prim_ref(scene, refs[i].geom_id, refs[i].prim_id, range, p, linear_once)) out.push_back(p), acc.add(scene, p);
        return acc.get();
    }
    const size_t blocks = (n + block - 1) / block;
    std::vector<size_t> first(blocks + 1, 0);  // first[b + 1]: alive references in block b, then prefix sums
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        size_t c = 0;
        for (size_t i = b * block, e = std::min(n, i + block); i < e; ++i) c += alive(refs[i]) ? 1 : 0;
        first[b + 1] = c;
    });
    for (size_t b = 0; b < blocks; ++b) first[b + 1] += first[b];
    out.resize(first[blocks]);
    std::vector<SetInfo> infos(blocks);
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        SetInfoAccumulator acc;
        PrimRef* o = out.data() + first[b];
        for (size_t i = b * block, e = std::min(n, i + block); i < e; ++i)
            if (make_prim_ref(scene, refs[i].geom_id, refs[i].prim_id, range, *o, linear_once)) acc.add(scene, *o++);
        infos[b] = acc.get();
    });
    SetInfo info;
    for (const SetInfo& s : infos) info.merge(s);
    return info;
}

}  // namespace stbvh
