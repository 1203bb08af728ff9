#pragma once
/// \file Depth-first re-layout of a built tree: parallel builds allocate nodes and leaf lists in task order,
/// scattering neighbours across memory; traversal is bound by node and leaf fetches, so nodes and leaf
/// primitives are copied into depth-first order (a node's first child right after it).

#include "stbvh/bvh/bvh.h"

namespace stbvh {

namespace detail {
template <int N>
struct Relayout {
    const Bvh<N>& in;
    Bvh<N> out;

    NodeRef copy(NodeRef ref) {
        if (ref.is_leaf()) {
            const uint64_t first = out.prims.size();
            for (uint64_t i = 0; i < ref.leaf_count(); ++i) out.prims.push_back(in.prims[ref.leaf_first() + i]);
            return NodeRef::leaf(first, ref.leaf_count());
        }
        if (ref.kind() == NodeRef::Spatial) {
            const size_t index = out.spatial_nodes.size();
            out.spatial_nodes.push_back(in.spatial(ref));
            for (int i = 0; i < N; ++i) {
                const NodeRef c = copy(in.spatial(ref).child[i]);
                out.spatial_nodes[index].child[i] = c;
            }
            return NodeRef::spatial(index);
        }
        if (ref.kind() == NodeRef::Temporal) {
            const size_t index = out.temporal_nodes.size();
            out.temporal_nodes.push_back(in.temporal(ref));
            for (int i = 0; i < N; ++i) {
                const NodeRef c = copy(in.temporal(ref).child[i]);
                out.temporal_nodes[index].child[i] = c;
            }
            return NodeRef::temporal(index);
        }
        return ref;  // empty
    }
};
}  // namespace detail

/// The same tree with nodes and leaf primitives in depth-first order.
template <int N>
Bvh<N> depth_first_layout(const Bvh<N>& bvh) {
    detail::Relayout<N> r{bvh, {}};
    r.out.spatial_nodes.reserve(bvh.spatial_nodes.size());
    r.out.temporal_nodes.reserve(bvh.temporal_nodes.size());
    r.out.prims.reserve(bvh.prims.size());
    r.out.root_bounds = bvh.root_bounds;
    r.out.root_range = bvh.root_range;
    r.out.root = r.copy(bvh.root);
    return std::move(r.out);
}

}  // namespace stbvh
