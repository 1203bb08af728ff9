#pragma once
/// \file The BVH container: plain arrays of nodes and leaf primitives plus the root.

#include <vector>

#include "stbvh/bvh/node.h"

namespace stbvh {

/// An N-wide STBVH (or linear-bounds BVH): spatial nodes, spatial-temporal nodes, leaf primitive lists.
/// The root covers `root_range`; rays outside it miss without traversal.
template <int N>
struct Bvh {
    std::vector<SpatialNode<N>> spatial_nodes;
    std::vector<TemporalNode<N>> temporal_nodes;
    std::vector<PrimEntry> prims;
    NodeRef root = NodeRef::empty();
    LBBox3f root_bounds;          ///< global linear bounds of the root
    TimeRange root_range{0, 1};   ///< union of the geometries' time ranges

    /// Bytes of nodes and leaf lists.
    size_t bytes() const {
        return spatial_nodes.size() * sizeof(SpatialNode<N>) + temporal_nodes.size() * sizeof(TemporalNode<N>) +
               prims.size() * sizeof(PrimEntry) + sizeof(*this);
    }
    /// Node arrays by kind.
    const SpatialNode<N>& spatial(NodeRef r) const { return spatial_nodes[r.index()]; }
    const TemporalNode<N>& temporal(NodeRef r) const { return temporal_nodes[r.index()]; }
};

}  // namespace stbvh
