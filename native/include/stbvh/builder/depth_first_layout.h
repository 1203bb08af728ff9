#pragma once
/// \file Moves a finished build out of its concurrent (task-order) arrays into the Bvh's one memory array in
/// depth-first order, each node followed by its leaf children's lists (bvh.h). Parallel builds scatter
/// neighbours across memory and traversal is bound by node and leaf fetches. The build arrays are freed once
/// copied, so the extra memory is one more copy of the tree for a moment. Only sequential_temporal builds (and
/// BuildConfig::write_in_final_order off, the tests' reference) take this path; the others write the tree in this
/// order as they build it (tree_pieces.h).

#include <tbb/blocked_range.h>
#include <tbb/concurrent_vector.h>
#include <tbb/parallel_for.h>

#include <cstring>
#include <vector>

#include "stbvh/bvh/bvh.h"

namespace stbvh {

/// The arrays a build fills, in allocation order.
template <int N>
struct BuildArrays {
    tbb::concurrent_vector<StaticNode<N>> static_nodes;
    tbb::concurrent_vector<SpatialNode<N>> spatial_nodes;
    tbb::concurrent_vector<TemporalNode<N>> temporal_nodes;
    tbb::concurrent_vector<PrimEntry> prims;
    tbb::concurrent_vector<Triangle4Block> triangle_blocks;
    tbb::concurrent_vector<Triangle4TwoStepBlock> two_step_blocks;

    size_t bytes() const {
        return static_nodes.size() * sizeof(StaticNode<N>) + spatial_nodes.size() * sizeof(SpatialNode<N>) +
               temporal_nodes.size() * sizeof(TemporalNode<N>) + prims.size() * sizeof(PrimEntry) +
               triangle_blocks.size() * sizeof(Triangle4Block) + two_step_blocks.size() * sizeof(Triangle4TwoStepBlock);
    }
};

namespace detail {
/// Two passes over the finished tree: `place` gives every node and leaf list its offset in the final memory
/// (depth first; after each node the lists of its leaf children, then its inner children's subtrees) and
/// rewrites the child refs in the build arrays; `copy` writes everything there.
template <int N>
class DepthFirstLayout {
   public:
    explicit DepthFirstLayout(BuildArrays<N>& in) : in_(in) {}

    /// Offsets for the subtree at `ref` (build indices), child refs rewritten in place; returns its new ref.
    NodeRef place(NodeRef ref) {
        if (ref.is_leaf()) return place_leaf(ref);
        if (!ref.is_inner()) return ref;
        const uint64_t unit = reserve(Bvh<N>::node_bytes(ref), sizeof(TreeLine));
        items_.push_back({ref, unit});
        NodeRef* child = node_children(ref);
        for (int i = 0; i < N; ++i)
            if (child[i].is_leaf()) child[i] = place_leaf(child[i]);
        for (int i = 0; i < N; ++i)
            if (child[i].is_inner()) child[i] = place(child[i]);
        switch (ref.kind()) {
            case NodeRef::Static: ++counts_.static_nodes; return NodeRef::static_node(unit);
            case NodeRef::Spatial: ++counts_.spatial_nodes; return NodeRef::spatial(unit);
            default: ++counts_.temporal_nodes; return NodeRef::temporal(unit);
        }
    }

    /// Copy every node and list to its place in `out.memory`, then free the build arrays; returns the bytes held
    /// beside one copy of the tree meanwhile (the build arrays: the whole tree).
    size_t copy_into(Bvh<N>& out) {
        out.memory.assign((units_ * kTreeUnit + sizeof(TreeLine) - 1) / sizeof(TreeLine), TreeLine{});
        out.counts = counts_;
        unsigned char* base = out.memory.data()->bytes;
        // Every item has its own place: copied in parallel (each block of items touches its own part of memory).
        tbb::parallel_for(tbb::blocked_range<size_t>(0, items_.size(), 1024), [&](const tbb::blocked_range<size_t>& range) {
            for (size_t k = range.begin(); k != range.end(); ++k) {
                const Item& it = items_[k];
                const NodeRef r = it.build_ref;
                void* to = base + it.unit * kTreeUnit;
                const uint64_t blocks = (r.leaf_count() + 3) / 4;
                switch (r.kind()) {
                    case NodeRef::Static: std::memcpy(to, &in_.static_nodes[r.index()], sizeof(StaticNode<N>)); break;
                    case NodeRef::Spatial: std::memcpy(to, &in_.spatial_nodes[r.index()], sizeof(SpatialNode<N>)); break;
                    case NodeRef::Temporal: std::memcpy(to, &in_.temporal_nodes[r.index()], sizeof(TemporalNode<N>)); break;
                    case NodeRef::Leaf: copy_run(in_.prims, r.leaf_first(), r.leaf_count(), to); break;
                    case NodeRef::LeafTriangles: copy_run(in_.triangle_blocks, r.leaf_first(), blocks, to); break;
                    default: copy_run(in_.two_step_blocks, r.leaf_first(), blocks, to); break;
                }
            }
        });
        const size_t held = in_.bytes();
        in_ = BuildArrays<N>();
        return held;
    }

   private:
    struct Item {
        NodeRef build_ref;  ///< the item in the build arrays
        uint64_t unit;      ///< its offset in the final memory
    };

    NodeRef place_leaf(NodeRef ref) {
        const uint64_t unit = reserve(Bvh<N>::leaf_bytes(ref), kTreeUnit);
        items_.push_back({ref, unit});
        const uint64_t blocks = (ref.leaf_count() + 3) / 4;
        switch (ref.kind()) {
            case NodeRef::Leaf: counts_.prims += ref.leaf_count(); return NodeRef::leaf(unit, ref.leaf_count());
            case NodeRef::LeafTriangles: counts_.triangle_blocks += blocks; return NodeRef::leaf_triangles(unit, ref.leaf_count());
            default: counts_.two_step_blocks += blocks; return NodeRef::leaf_two_step_triangles(unit, ref.leaf_count());
        }
    }

    /// Offset (units) of `bytes` more, starting on a multiple of `align` bytes.
    uint64_t reserve(size_t bytes, size_t align) {
        const uint64_t step = align / kTreeUnit;
        const uint64_t unit = (units_ + step - 1) / step * step;
        units_ = unit + (bytes + kTreeUnit - 1) / kTreeUnit;
        return unit;
    }

    NodeRef* node_children(NodeRef ref) {
        switch (ref.kind()) {
            case NodeRef::Static: return in_.static_nodes[ref.index()].child;
            case NodeRef::Spatial: return in_.spatial_nodes[ref.index()].child;
            default: return in_.temporal_nodes[ref.index()].child;
        }
    }

    template <class T>
    static void copy_run(const tbb::concurrent_vector<T>& from, uint64_t first, uint64_t count, void* to) {
        T* out = static_cast<T*>(to);
        for (uint64_t i = 0; i < count; ++i) out[i] = from[first + i];  // a concurrent_vector is not contiguous
    }

    BuildArrays<N>& in_;
    std::vector<Item> items_;
    TreeCounts counts_;
    uint64_t units_ = 0;
};
}  // namespace detail

/// Fill `out`'s memory from `in` in depth-first order of the tree at `root` (bvh.h: each node followed by its
/// leaf children's lists) and free `in`; returns the new root and sets `extra_bytes` to the most memory held
/// beyond one copy of the tree while doing so.
template <int N>
NodeRef depth_first_layout(BuildArrays<N>& in, NodeRef root, Bvh<N>& out, size_t& extra_bytes) {
    detail::DepthFirstLayout<N> layout(in);
    const NodeRef new_root = layout.place(root);
    extra_bytes = layout.copy_into(out);
    return new_root;
}

}  // namespace stbvh
