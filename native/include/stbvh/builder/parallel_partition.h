#pragma once
/// \file Parallel in-place partition of a large reference slice, with both sides' set figures taken in the same
/// pass (the large-set counterpart of partition_with_info, no scratch array). The slice is cut into blocks of a
/// fixed size, each partitioned in place by partition_with_info in parallel (its left references, then its right
/// ones, and both sides' figures). With nl left references in all, the right references that lie before nl and
/// the left ones at or after nl are equally many; the k-th of the first kind is swapped with the k-th of the second,
/// in parallel. The order and the figures (merged block by block in order) depend only on the block size, not on
/// the thread count, so serial and parallel builds make the same tree.

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <utility>
#include <vector>

#include "stbvh/builder/build_set.h"

namespace stbvh {

namespace detail {
/// Ranges [first, first + count) of misplaced references, with the misplaced count before each range.
struct Misplaced {
    std::vector<size_t> first, before;
    void add(size_t begin, size_t end) {
        if (end <= begin) return;
        before.push_back(total), first.push_back(begin), total += end - begin;
    }
    /// Position of the k-th misplaced reference (k < total).
    size_t at(size_t k, size_t& range) const {
        while (range + 1 < first.size() && before[range + 1] <= k) ++range;
        return first[range] + (k - before[range]);
    }
    /// Index of the range holding the k-th misplaced reference.
    size_t range_of(size_t k) const { return size_t(std::upper_bound(before.begin(), before.end(), k) - before.begin()) - 1; }
    size_t total = 0;
};
}  // namespace detail

/// Partition [refs, refs + n) in place by `left` (those for which it holds first), set both sides' figures, and
/// return the number of left references. `block` is the fixed block size the result depends on; `kStaticBounds`
/// as for partition_with_info.
template <bool kStaticBounds, class Left>
size_t parallel_partition_with_info(const Scene& scene, PrimRef* refs, size_t n, Left left, SetInfo& left_info, SetInfo& right_info,
                                    size_t block = 4096) {
    const size_t blocks = (n + block - 1) / block;
    std::vector<size_t> lefts(blocks);
    std::vector<SetInfo> linfo(blocks), rinfo(blocks);
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        PrimRef* begin = refs + b * block;
        PrimRef* end = refs + std::min(n, (b + 1) * block);
        lefts[b] = size_t(partition_with_info<kStaticBounds>(scene, begin, end, left, linfo[b], rinfo[b]) - begin);
    });
    size_t nl = 0;
    SetInfo li, ri;
    for (size_t b = 0; b < blocks; ++b) nl += lefts[b], li.merge(linfo[b]), ri.merge(rinfo[b]);
    left_info = li, right_info = ri;
    // Right references before nl and left ones from nl on, block by block (each block is lefts, then rights).
    detail::Misplaced wrong_right, wrong_left;
    for (size_t b = 0; b < blocks; ++b) {
        const size_t s = b * block, m = s + lefts[b], e = std::min(n, s + block);
        wrong_right.add(m, std::min(e, nl));
        wrong_left.add(std::max(s, nl), m);
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, wrong_right.total, block), [&](const tbb::blocked_range<size_t>& r) {
        size_t ra = wrong_right.range_of(r.begin()), rb = wrong_left.range_of(r.begin());
        for (size_t k = r.begin(); k != r.end(); ++k) std::swap(refs[wrong_right.at(k, ra)], refs[wrong_left.at(k, rb)]);
    });
    return nl;
}

}  // namespace stbvh
