#pragma once
/// \file Parallel stable partition of a large reference slice, with both sides' set figures taken in the same pass
/// (the large-set counterpart of partition_with_info). The slice is cut into blocks of a fixed size: each block
/// counts its left references, the counts give every block its place on each side, each block then copies its
/// references there (into a scratch array) and accumulates its sides' figures, and the scratch is copied back. The
/// order (left references in their order, then right ones in theirs) and the figures (merged block by block in
/// order) do not depend on the thread count, so serial and parallel builds make the same tree.

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstring>
#include <vector>

#include "stbvh/builder/build_set.h"

namespace stbvh {

/// Partition [refs, refs + n) stably by `left` (those for which it holds first) using `scratch` (resized to n;
/// its bytes are counted by its allocator), set both sides' figures, and return the number of left references.
/// `block` is the fixed block size (the result does not depend on it either, only the work split).
template <class Left>
size_t parallel_partition_with_info(const Scene& scene, PrimRef* refs, size_t n, Left left, PrimRefVector& scratch,
                                    SetInfo& left_info, SetInfo& right_info, size_t block = 4096) {
    const size_t blocks = (n + block - 1) / block;
    std::vector<size_t> lefts(blocks + 1, 0);  // lefts[b + 1]: left references in block b, then their prefix sums
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        size_t c = 0;
        for (size_t i = b * block, e = std::min(n, i + block); i < e; ++i) c += left(refs[i]) ? 1 : 0;
        lefts[b + 1] = c;
    });
    for (size_t b = 0; b < blocks; ++b) lefts[b + 1] += lefts[b];
    const size_t nl = lefts[blocks];
    scratch.resize(n);
    PrimRef* out = scratch.data();
    std::vector<SetInfo> linfo(blocks), rinfo(blocks);
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        const size_t begin = b * block, end = std::min(n, begin + block);
        size_t l = lefts[b], r = nl + (begin - lefts[b]);  // right references before this block: begin - lefts[b]
        SetInfoAccumulator la, ra;
        for (size_t i = begin; i < end; ++i) {
            if (left(refs[i])) la.add(scene, out[l++] = refs[i]);
            else ra.add(scene, out[r++] = refs[i]);
        }
        linfo[b] = la.get(), rinfo[b] = ra.get();
    });
    SetInfo li, ri;
    for (size_t b = 0; b < blocks; ++b) li.merge(linfo[b]), ri.merge(rinfo[b]);
    left_info = li, right_info = ri;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, block), [&](const tbb::blocked_range<size_t>& r) {
        std::memcpy(static_cast<void*>(refs + r.begin()), out + r.begin(), (r.end() - r.begin()) * sizeof(PrimRef));
    });
    return nl;
}

}  // namespace stbvh
