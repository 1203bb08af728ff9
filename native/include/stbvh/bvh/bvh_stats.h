#pragma once
/// \file Figures of a built tree: node counts by kind and the MBSAH cost with C_T = C_I = 1.

#include "stbvh/bvh/bvh.h"
#include "stbvh/motion/linear_bounds.h"
#include "stbvh/motion/scene.h"

namespace stbvh {

/// Node counts and the un-normalized MBSAH cost sum of one tree.
struct TreeFigures {
    size_t spatial = 0, temporal = 0, static_nodes = 0, leaves = 0, leaf_refs = 0;
    double cost = 0.0;  ///< sum of SA'*T over inner nodes + SA'*T*segments over leaves
};

namespace detail {
template <int N>
void accumulate(const Scene& scene, const Bvh<N>& bvh, NodeRef ref, const BBox3f& box, TimeRange range,
                TreeFigures& f) {
    const double wa = double(box.half_area()) * double(range.size());
    if (ref.is_leaf()) {
        ++f.leaves;
        f.leaf_refs += ref.leaf_count();
        size_t segs = 0;
        for (uint64_t i = 0; i < ref.leaf_count(); ++i) {
            const PrimEntry e = bvh.leaf_entry(ref, i);
            segs += active_segment_count(scene.geometries[e.geom_id], range);
        }
        f.cost += wa * double(segs);
        return;
    }
    if (!ref.is_inner()) return;
    f.cost += wa;
    switch (ref.kind()) {
        case NodeRef::Temporal: ++f.temporal; break;
        case NodeRef::Static: ++f.static_nodes; break;
        default: ++f.spatial;
    }
    const StaticNode<N>& node = bvh.inner(ref);
    for (int i = 0; i < N; ++i) {
        if (node.child[i].is_empty()) continue;
        const TimeRange r = bvh.child_range(ref, i, range);
        accumulate(scene, bvh, node.child[i], bvh.child_bounds_at(ref, i, r.center()), r, f);
    }
}
}  // namespace detail

/// Walk the tree and collect its figures. The root box is the root's bounds at its centre time.
template <int N>
TreeFigures tree_figures(const Scene& scene, const Bvh<N>& bvh, TimeRange build_range) {
    TreeFigures f;
    if (bvh.root.is_empty()) return f;
    const BBox3f root_box = bvh.root_bounds.interpolate(build_range.center());
    detail::accumulate(scene, bvh, bvh.root, root_box, build_range, f);
    return f;
}

}  // namespace stbvh
