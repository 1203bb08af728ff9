#pragma once
/// \file The BVH container: every node and leaf list of a tree in one array, plus the root.
///
/// Layout (Embree's allocation order): depth first, each node followed directly by the leaf lists of its leaf
/// children, then its inner children's subtrees. A ray that tests a node fetches the leaves it hits from the
/// same pages, often from the lines the hardware prefetcher is already streaming in; with nodes and leaves in
/// separate arrays every leaf visit was a cold miss (RESULTS.md, issue 12 round 4). Nodes start on cache
/// lines; leaf lists (inline triangle blocks, primitive entries) on 16 bytes. References address it in units
/// of 16 bytes (NodeRef).

#include <cstring>
#include <vector>

#include "stbvh/bvh/node.h"
#include "stbvh/bvh/triangle4_block.h"
#include "stbvh/bvh/triangle4_two_step_block.h"
#include "stbvh/util/huge_page_allocator.h"

namespace stbvh {

/// One cache line of a tree's memory (the array's element, so that it starts on a line).
struct alignas(64) TreeLine {
    unsigned char bytes[64];
};

/// Bytes of one unit of NodeRef addresses.
inline constexpr size_t kTreeUnit = 16;

/// How many of each item a tree holds.
struct TreeCounts {
    size_t static_nodes = 0, spatial_nodes = 0, temporal_nodes = 0;
    size_t prims = 0;            ///< primitive entries (NodeRef::Leaf)
    size_t triangle_blocks = 0;  ///< static-triangle blocks (NodeRef::LeafTriangles)
    size_t two_step_blocks = 0;  ///< two-step triangle blocks (NodeRef::LeafTwoStepTriangles)
};

/// An N-wide STBVH (or linear-bounds BVH): static, spatial and spatial-temporal nodes, leaf primitive lists.
/// The root covers `root_range`; rays outside it miss without traversal.
template <int N>
struct Bvh {
    /// Nodes and leaf lists, addressed by NodeRef in units of kTreeUnit bytes (resize leaves new lines uninitialised).
    std::vector<TreeLine, UninitHugePageAllocator<TreeLine>> memory;
    TreeCounts counts;
    NodeRef root = NodeRef::empty();
    LBBox3f root_bounds;          ///< global linear bounds of the root
    TimeRange root_range{0, 1};   ///< union of the geometries' time ranges

    /// Bytes of nodes and leaf lists (with the padding that starts nodes on cache lines).
    size_t bytes() const { return memory.size() * sizeof(TreeLine) + sizeof(*this); }
    /// Start of the tree's memory (what LeafIntersector addresses leaves from).
    const unsigned char* base() const { return memory.empty() ? nullptr : memory.data()->bytes; }
    /// The item of type T at unit offset `unit`.
    template <class T>
    const T& at(uint64_t unit) const { return *reinterpret_cast<const T*>(base() + unit * kTreeUnit); }

    const StaticNode<N>& static_node(NodeRef r) const { return at<StaticNode<N>>(r.index()); }
    const SpatialNode<N>& spatial(NodeRef r) const { return at<SpatialNode<N>>(r.index()); }
    const TemporalNode<N>& temporal(NodeRef r) const { return at<TemporalNode<N>>(r.index()); }
    /// The shared prefix (child refs and t = 0 bounds) of an inner node of any kind.
    const StaticNode<N>& inner(NodeRef r) const {
        switch (r.kind()) {
            case NodeRef::Spatial: return spatial(r);
            case NodeRef::Temporal: return temporal(r);
            default: return static_node(r);
        }
    }
    /// Bytes of inner node `r` (its kind's size).
    static size_t node_bytes(NodeRef r) {
        switch (r.kind()) {
            case NodeRef::Spatial: return sizeof(SpatialNode<N>);
            case NodeRef::Temporal: return sizeof(TemporalNode<N>);
            default: return sizeof(StaticNode<N>);
        }
    }
    /// Bytes of the list of leaf `r` (any leaf kind).
    static size_t leaf_bytes(NodeRef r) {
        const size_t blocks = (r.leaf_count() + 3) / 4;
        switch (r.kind()) {
            case NodeRef::LeafTriangles: return blocks * sizeof(Triangle4Block);
            case NodeRef::LeafTwoStepTriangles: return blocks * sizeof(Triangle4TwoStepBlock);
            default: return r.leaf_count() * sizeof(PrimEntry);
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
    /// Geometry and primitive id of primitive k of leaf r (any leaf kind; vertex indices only for `Leaf`).
    PrimEntry leaf_entry(NodeRef r, uint64_t k) const {
        if (r.kind() == NodeRef::Leaf) return (&at<PrimEntry>(r.leaf_first()))[k];
        if (r.kind() == NodeRef::LeafTwoStepTriangles) {
            const Triangle4TwoStepBlock& b = (&at<Triangle4TwoStepBlock>(r.leaf_first()))[k / 4];
            return {b.geom_id[k % 4], b.prim_id[k % 4]};
        }
        const Triangle4Block& b = (&at<Triangle4Block>(r.leaf_first()))[k / 4];
        return {b.geom_id[k % 4], b.prim_id[k % 4]};
    }
    /// Time range of child i of inner node r whose own range is `range`.
    TimeRange child_range(NodeRef r, int i, TimeRange range) const {
        return r.kind() == NodeRef::Temporal ? temporal(r).child_range(i) : range;
    }
};

}  // namespace stbvh
