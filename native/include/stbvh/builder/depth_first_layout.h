#pragma once
/// \file Moves a finished build out of its concurrent (task-order) arrays into the final Bvh arrays in
/// depth-first order, a node's first child right after it. Parallel builds scatter neighbours across
/// memory and traversal is bound by node and leaf fetches. One array at a time is copied and its source
/// freed, so the extra memory is the largest single array, not a second tree.

#include <tbb/concurrent_vector.h>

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
template <int N>
class DepthFirstLayout {
   public:
    explicit DepthFirstLayout(BuildArrays<N>& in)
        : in_(in),
          new_static_(in.static_nodes.size()),
          new_spatial_(in.spatial_nodes.size()),
          new_temporal_(in.temporal_nodes.size()) {}

    /// Number the tree depth-first, rewriting child refs in place; returns the new root ref.
    NodeRef number(NodeRef ref) {
        switch (ref.kind()) {
            case NodeRef::Leaf: {
                const uint64_t first = next_prim_;
                moves_.push_back({ref.leaf_first(), first, ref.leaf_count()});
                next_prim_ += ref.leaf_count();
                return NodeRef::leaf(first, ref.leaf_count());
            }
            case NodeRef::LeafTriangles: {
                const uint64_t first = next_block_, blocks = (ref.leaf_count() + 3) / 4;
                block_moves_.push_back({ref.leaf_first(), first, blocks});
                next_block_ += blocks;
                return NodeRef::leaf_triangles(first, ref.leaf_count());
            }
            case NodeRef::LeafTwoStepTriangles: {
                const uint64_t first = next_two_step_, blocks = (ref.leaf_count() + 3) / 4;
                two_step_moves_.push_back({ref.leaf_first(), first, blocks});
                next_two_step_ += blocks;
                return NodeRef::leaf_two_step_triangles(first, ref.leaf_count());
            }
            case NodeRef::Static: return number_inner(ref, in_.static_nodes, new_static_, next_static_, &NodeRef::static_node);
            case NodeRef::Spatial: return number_inner(ref, in_.spatial_nodes, new_spatial_, next_spatial_, &NodeRef::spatial);
            case NodeRef::Temporal:
                return number_inner(ref, in_.temporal_nodes, new_temporal_, next_temporal_, &NodeRef::temporal);
            default: return ref;
        }
    }

    /// Copy every array into its new order, freeing each source right after; returns the largest array's bytes.
    size_t move_into(Bvh<N>& out) {
        size_t largest = 0;
        largest = std::max(largest, move_nodes(in_.static_nodes, new_static_, next_static_, out.static_nodes));
        largest = std::max(largest, move_nodes(in_.spatial_nodes, new_spatial_, next_spatial_, out.spatial_nodes));
        largest = std::max(largest, move_nodes(in_.temporal_nodes, new_temporal_, next_temporal_, out.temporal_nodes));
        out.prims.resize(next_prim_);
        for (const Move& m : moves_)
            for (uint64_t i = 0; i < m.count; ++i) out.prims[m.to + i] = in_.prims[m.from + i];
        largest = std::max(largest, out.prims.size() * sizeof(PrimEntry));
        tbb::concurrent_vector<PrimEntry>().swap(in_.prims);
        largest = std::max(largest, move_blocks(in_.triangle_blocks, block_moves_, next_block_, out.triangle_blocks));
        largest = std::max(largest, move_blocks(in_.two_step_blocks, two_step_moves_, next_two_step_, out.two_step_blocks));
        return largest;
    }

   private:
    struct Move {
        uint64_t from, to, count;
    };

    template <class Node>
    NodeRef number_inner(NodeRef ref, tbb::concurrent_vector<Node>& nodes, std::vector<uint32_t>& new_index,
                         size_t& next, NodeRef (*make)(uint64_t)) {
        const size_t index = next++;
        new_index[ref.index()] = uint32_t(index);
        Node& node = nodes[ref.index()];
        for (int i = 0; i < N; ++i) node.child[i] = number(node.child[i]);
        return make(index);
    }

    template <class Node>
    static size_t move_nodes(tbb::concurrent_vector<Node>& from, const std::vector<uint32_t>& new_index, size_t count,
                             HugeVector<Node>& to) {
        to.resize(count);
        for (size_t i = 0; i < from.size(); ++i) to[new_index[i]] = from[i];
        tbb::concurrent_vector<Node>().swap(from);
        return count * sizeof(Node);
    }

    /// Copy leaf blocks by their moves, free the source; returns the new array's bytes.
    template <class Block>
    static size_t move_blocks(tbb::concurrent_vector<Block>& from, const std::vector<Move>& moves, size_t count,
                              HugeVector<Block>& to) {
        to.resize(count);
        for (const Move& m : moves)
            for (uint64_t i = 0; i < m.count; ++i) to[m.to + i] = from[m.from + i];
        tbb::concurrent_vector<Block>().swap(from);
        return count * sizeof(Block);
    }

    BuildArrays<N>& in_;
    std::vector<uint32_t> new_static_, new_spatial_, new_temporal_;
    size_t next_static_ = 0, next_spatial_ = 0, next_temporal_ = 0;
    uint64_t next_prim_ = 0, next_block_ = 0, next_two_step_ = 0;
    std::vector<Move> moves_, block_moves_, two_step_moves_;
};
}  // namespace detail

/// Fill `out`'s arrays from `in` in depth-first order of the tree at `root`; returns the new root and sets
/// `extra_bytes` to the most memory held beyond one copy of the tree while doing so.
template <int N>
NodeRef depth_first_layout(BuildArrays<N>& in, NodeRef root, Bvh<N>& out, size_t& extra_bytes) {
    detail::DepthFirstLayout<N> layout(in);
    const NodeRef new_root = layout.number(root);
    extra_bytes = layout.move_into(out);
    return new_root;
}

}  // namespace stbvh
