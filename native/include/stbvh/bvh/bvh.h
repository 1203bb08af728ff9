#pragma once
/// \file The BVH container: plain arrays of nodes (one per kind) and leaf primitives plus the root.

#include <vector>

#include "stbvh/bvh/node.h"
#include "stbvh/bvh/triangle4_block.h"
#include "stbvh/bvh/triangle4_two_step_block.h"
#include "stbvh/util/huge_page_allocator.h"

namespace stbvh {

/// An N-wide STBVH (or linear-bounds BVH): static, spatial and spatial-temporal nodes, leaf primitive lists.
/// The root covers `root_range`; rays outside it miss without traversal.
template <int N>
struct Bvh {
    HugeVector<StaticNode<N>> static_nodes;
    HugeVector<SpatialNode<N>> spatial_nodes;
    HugeVector<TemporalNode<N>> temporal_nodes;
    HugeVector<PrimEntry> prims;
    HugeVector<Triangle4Block> triangle_blocks;  ///< leaves of static triangles (NodeRef::LeafTriangles)
    HugeVector<Triangle4TwoStepBlock> two_step_blocks;  ///< leaves of two-step triangles (NodeRef::LeafTwoStepTriangles)
    NodeRef root = NodeRef::empty();
    LBBox3f root_bounds;          ///< global linear bounds of the root
    TimeRange root_range{0, 1};   ///< union of the geometries' time ranges

    /// Bytes of nodes and leaf lists.
    size_t bytes() const {
        return static_nodes.size() * sizeof(StaticNode<N>) + spatial_nodes.size() * sizeof(SpatialNode<N>) +
               temporal_nodes.size() * sizeof(TemporalNode<N>) + prims.size() * sizeof(PrimEntry) +
               triangle_blocks.size() * sizeof(Triangle4Block) + two_step_blocks.size() * sizeof(Triangle4TwoStepBlock) +
               sizeof(*this);
    }
    const StaticNode<N>& static_node(NodeRef r) const { return static_nodes[r.index()]; }
    const SpatialNode<N>& spatial(NodeRef r) const { return spatial_nodes[r.index()]; }
    const TemporalNode<N>& temporal(NodeRef r) const { return temporal_nodes[r.index()]; }
    /// The shared prefix (child refs and t = 0 bounds) of an inner node of any kind.
    const StaticNode<N>& inner(NodeRef r) const {
        switch (r.kind()) {
            case NodeRef::Spatial: return spatial(r);
            case NodeRef::Temporal: return temporal(r);
            default: return static_node(r);
        }
    }
    /// Box of child i of inner node r at time t, evaluated as traversal does.
    BBox3f child_bounds_at(NodeRef r, int i, float t) const {
        switch (r.kind()) {
            case NodeRef::Spatial: return spatial(r).bounds_at(i, t);
            case NodeRef::Temporal: return temporal(r).bounds_at(i, t);
            default: return static_node(r).bounds_at(i, t);
        }
    }
    /// Geometry and primitive id of primitive k of leaf r (either leaf kind; vertex indices only for `Leaf`).
    PrimEntry leaf_entry(NodeRef r, uint64_t k) const {
        if (r.kind() == NodeRef::Leaf) return prims[r.leaf_first() + k];
        if (r.kind() == NodeRef::LeafTwoStepTriangles) {
            const Triangle4TwoStepBlock& b = two_step_blocks[r.leaf_first() + k / 4];
            return {b.geom_id[k % 4], b.prim_id[k % 4]};
        }
        const Triangle4Block& b = triangle_blocks[r.leaf_first() + k / 4];
        return {b.geom_id[k % 4], b.prim_id[k % 4]};
    }
    /// Time range of child i of inner node r whose own range is `range`.
    TimeRange child_range(NodeRef r, int i, TimeRange range) const {
        return r.kind() == NodeRef::Temporal ? temporal(r).child_range(i) : range;
    }
};

}  // namespace stbvh
