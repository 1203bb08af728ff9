#pragma once
/// \file A tagged 64-bit reference to a child: static, spatial or spatial-temporal node, leaf, or empty.

#include <cstdint>

namespace stbvh {

/// Reference to a node. Low 3 bits: kind. Inner nodes: bits 3.. offset of the node in the tree's memory (Bvh::memory,
/// in units of 16 bytes). Leaves: bits 3..24 primitive count, bits 25.. offset of the leaf's list in the same
/// memory: the primitive entries (`Leaf`: any geometry, indexed), the inline static-triangle blocks
/// (`LeafTriangles`: 4 triangles a block) or the inline two-step triangle blocks (`LeafTwoStepTriangles`: 4 linearly
/// moving triangles a block). While a tree is being built, both are offsets in the buffer of the part being written
/// (tree_pieces.h relocates them), or, in sequential_temporal builds, indices into the builder's array of the kind
/// (depth_first_layout.h turns them into offsets).
struct NodeRef {
    enum Kind : uint64_t { Spatial = 0, Temporal = 1, Static = 2, Leaf = 3, Empty = 4, LeafTriangles = 5, LeafTwoStepTriangles = 6 };
    static constexpr uint64_t kMaxLeafCount = (1u << 22) - 1;

    uint64_t bits = Empty;

    static NodeRef spatial(uint64_t index) { return {index << 3 | Spatial}; }
    static NodeRef temporal(uint64_t index) { return {index << 3 | Temporal}; }
    static NodeRef static_node(uint64_t index) { return {index << 3 | Static}; }
    static NodeRef leaf(uint64_t first, uint64_t count) { return {first << 25 | count << 3 | Leaf}; }
    /// A leaf of `count` static triangles stored inline in ceil(count / 4) blocks from offset `first`.
    static NodeRef leaf_triangles(uint64_t first, uint64_t count) { return {first << 25 | count << 3 | LeafTriangles}; }
    /// A leaf of `count` two-step triangles stored inline in ceil(count / 4) blocks from offset `first`.
    static NodeRef leaf_two_step_triangles(uint64_t first, uint64_t count) {
        return {first << 25 | count << 3 | LeafTwoStepTriangles};
    }
    static NodeRef empty() { return {Empty}; }

    Kind kind() const { return Kind(bits & 7); }
    bool is_leaf() const { return kind() == Leaf || kind() >= LeafTriangles; }
    bool is_empty() const { return kind() == Empty; }
    bool is_inner() const { return kind() <= Static; }
    /// Offset of an inner node in the tree's memory (16-byte units).
    uint64_t index() const { return bits >> 3; }
    /// Offset of a leaf's list (primitive entries or triangle blocks) in the tree's memory (16-byte units).
    uint64_t leaf_first() const { return bits >> 25; }
    /// Primitive count of a leaf.
    uint64_t leaf_count() const { return (bits >> 3) & kMaxLeafCount; }
};

}  // namespace stbvh
