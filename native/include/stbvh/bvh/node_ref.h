#pragma once
/// \file A tagged 64-bit reference to a child: spatial node, spatial-temporal node, leaf or empty.

#include <cstdint>

namespace stbvh {

/// Reference to a node. Low 2 bits: kind. Inner nodes: bits 2.. index into their node array.
/// Leaves: bits 2..23 primitive count, bits 24.. first index into the leaf primitive array.
struct NodeRef {
    enum Kind : uint64_t { Spatial = 0, Temporal = 1, Leaf = 2, Empty = 3 };
    static constexpr uint64_t kMaxLeafCount = (1u << 22) - 1;

    uint64_t bits = Empty;

    static NodeRef spatial(uint64_t index) { return {index << 2 | Spatial}; }
    static NodeRef temporal(uint64_t index) { return {index << 2 | Temporal}; }
    static NodeRef leaf(uint64_t first, uint64_t count) { return {first << 24 | count << 2 | Leaf}; }
    static NodeRef empty() { return {Empty}; }

    Kind kind() const { return Kind(bits & 3); }
    bool is_leaf() const { return kind() == Leaf; }
    bool is_empty() const { return kind() == Empty; }
    bool is_inner() const { return kind() <= Temporal; }
    /// Index into the spatial or temporal node array.
    uint64_t index() const { return bits >> 2; }
    /// First primitive of a leaf.
    uint64_t leaf_first() const { return bits >> 24; }
    /// Primitive count of a leaf.
    uint64_t leaf_count() const { return (bits >> 2) & kMaxLeafCount; }
};

}  // namespace stbvh
