#pragma once
/// \file Test helpers: build a Bvh<N> directly and query it the way the accel does.

#include "stbvh/builder/mbsah_builder.h"
#include "stbvh/geometry/leaf_intersector.h"
#include "stbvh/traverse/traverse.h"

namespace stbvh::test {

/// Build a Bvh over [0, 1] with `config`.
template <int N>
Bvh<N> build_tree(const Scene& scene, const BuildConfig& config) {
    MemoryCounter counter;
    MbsahBuilder<N> builder(scene, config, counter);
    return builder.build({0.0f, 1.0f});
}

/// Closest hit through the tree, with the leaf intersector the accel uses.
template <int N>
bool tree_intersect(const Scene& scene, const Bvh<N>& bvh, const Ray& ray, Hit& hit) {
    LeafIntersector leaf(scene, bvh.base(), ray);
    hit = Hit{};
    traverse_closest(bvh, ray, [&](NodeRef ref, float) { return leaf.closest(ref, hit); });
    return hit.valid();
}

/// Every time-interval boundary stored in the tree's spatial-temporal nodes (temporal split times).
template <int N>
std::vector<float> temporal_split_times(const Bvh<N>& bvh) {
    std::vector<float> times;
    std::vector<NodeRef> todo{bvh.root};
    while (!todo.empty()) {
        const NodeRef ref = todo.back();
        todo.pop_back();
        if (!ref.is_inner()) continue;
        for (int i = 0; i < N; ++i) {
            const NodeRef c = bvh.inner(ref).child[i];
            if (c.is_empty()) continue;
            todo.push_back(c);
            if (ref.kind() != NodeRef::Temporal) continue;
            const auto& n = bvh.temporal(ref);
            times.push_back(n.time_lower[i]), times.push_back(std::min(n.time_upper[i], 1.0f));
        }
    }
    std::sort(times.begin(), times.end());
    times.erase(std::unique(times.begin(), times.end()), times.end());
    return times;
}

}  // namespace stbvh::test
