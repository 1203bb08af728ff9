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

    template <class Node>
    NodeRef copy_inner(NodeRef, const Node& node, HugeVector<Node>& dst, NodeRef (*make)(uint64_t)) {
        const size_t index = dst.size();
        dst.push_back(node);
        for (int i = 0; i < N; ++i) {
            const NodeRef c = copy(node.child[i]);
            dst[index].child[i] = c;  // dst may have grown: index again
        }
        return make(index);
    }

    NodeRef copy(NodeRef ref) {
        if (ref.is_leaf()) {
            const uint64_t first = out.prims.size();
            for (uint64_t i = 0; i < ref.leaf_count(); ++i) out.prims.push_back(in.prims[ref.leaf_first() + i]);
            return NodeRef::leaf(first, ref.leaf_count());
        }
        switch (ref.kind()) {
            case NodeRef::Spatial: return copy_inner(ref, in.spatial(ref), out.spatial_nodes, &NodeRef::spatial);
            case NodeRef::Temporal: return copy_inner(ref, in.temporal(ref), out.temporal_nodes, &NodeRef::temporal);
            case NodeRef::Static: return copy_inner(ref, in.static_node(ref), out.static_nodes, &NodeRef::static_node);
            default: break;
        }
        return ref;  // empty
    }
};
}  // namespace detail

/// The same tree with nodes and leaf primitives in depth-first order.
template <int N>
Bvh<N> depth_first_layout(const Bvh<N>& bvh) {
    detail::Relayout<N> r{bvh, {}};
    r.out.static_nodes.reserve(bvh.static_nodes.size());
    r.out.spatial_nodes.reserve(bvh.spatial_nodes.size());
    r.out.temporal_nodes.reserve(bvh.temporal_nodes.size());
    r.out.prims.reserve(bvh.prims.size());
    r.out.root_bounds = bvh.root_bounds;
    r.out.root_range = bvh.root_range;
    r.out.root = r.copy(bvh.root);
    return std::move(r.out);
}

}  // namespace stbvh
