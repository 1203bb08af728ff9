#pragma once
/// \file N-wide inner nodes in SoA layout, three kinds sharing one prefix (child refs, then the six bound
/// planes per child) so one node test serves all:
/// - static nodes: boxes only (every child is static over the node's time range);
/// - spatial nodes: bounds at global time 0 plus a delta, so a child's box at ray time t is
///   lower + t * dlower (one multiply-add per plane);
/// - spatial-temporal nodes: spatial nodes plus each child's half-open time interval [time_lower, time_upper).

#include <cfloat>

#include "stbvh/bvh/node_ref.h"
#include "stbvh/math/lbbox.h"

namespace stbvh {

/// Plane arrays in bounds order: lower_x, upper_x, lower_y, upper_y, lower_z, upper_z.
inline constexpr int kPlanes = 6;

/// Static node: child refs and per-child boxes.
template <int N>
struct alignas(32) StaticNode {
    NodeRef child[N];
    float bounds[kPlanes][N];  ///< bounds[2 * axis][i] = lower, bounds[2 * axis + 1][i] = upper

    /// All children empty.
    void clear() {
        for (int i = 0; i < N; ++i) {
            child[i] = NodeRef::empty();
            for (int a = 0; a < 3; ++a) bounds[2 * a][i] = FLT_MAX, bounds[2 * a + 1][i] = -FLT_MAX;
        }
    }
    /// Store child i with its box.
    void set(int i, NodeRef ref, const BBox3f& box) {
        child[i] = ref;
        for (int a = 0; a < 3; ++a) bounds[2 * a][i] = box.lower[a], bounds[2 * a + 1][i] = box.upper[a];
    }
    /// Box of child i (at any time).
    BBox3f bounds_at(int i, float) const {
        return {{bounds[0][i], bounds[2][i], bounds[4][i]}, {bounds[1][i], bounds[3][i], bounds[5][i]}};
    }
};

/// Spatial node: linear bounds per child (all children cover the parent's time range).
template <int N>
struct alignas(32) SpatialNode : StaticNode<N> {
    float deltas[kPlanes][N];  ///< per plane: value at t = 1 minus value at t = 0

    void clear() {
        StaticNode<N>::clear();
        for (int p = 0; p < kPlanes; ++p)
            for (int i = 0; i < N; ++i) deltas[p][i] = 0.0f;
    }
    /// Store child i with global linear bounds (bounds at t = 0 and t = 1).
    void set(int i, NodeRef ref, const LBBox3f& global) {
        StaticNode<N>::set(i, ref, global.bounds0);
        for (int a = 0; a < 3; ++a) {
            deltas[2 * a][i] = global.bounds1.lower[a] - global.bounds0.lower[a];
            deltas[2 * a + 1][i] = global.bounds1.upper[a] - global.bounds0.upper[a];
        }
    }
    /// Box of child i at time t, evaluated exactly as traversal does.
    BBox3f bounds_at(int i, float t) const {
        const auto& b = this->bounds;
        return {{b[0][i] + t * deltas[0][i], b[2][i] + t * deltas[2][i], b[4][i] + t * deltas[4][i]},
                {b[1][i] + t * deltas[1][i], b[3][i] + t * deltas[3][i], b[5][i] + t * deltas[5][i]}};
    }
};

/// Spatial-temporal node: a spatial node plus a time interval per child; a child is entered only when
/// time_lower <= t < time_upper. An upper end of 1 is stored widened so t = 1 is inside.
template <int N>
struct alignas(32) TemporalNode : SpatialNode<N> {
    float time_lower[N], time_upper[N];

    void clear() {
        SpatialNode<N>::clear();
        for (int i = 0; i < N; ++i) time_lower[i] = 1.0f, time_upper[i] = 0.0f;  // never entered
    }
    /// Store child i with its time range.
    void set(int i, NodeRef ref, const LBBox3f& global, TimeRange range) {
        SpatialNode<N>::set(i, ref, global);
        time_lower[i] = range.lower;
        time_upper[i] = range.upper >= 1.0f ? 1.0f + 2.0f * FLT_EPSILON : range.upper;
    }
    /// Time range of child i as built (the widened end of 1 read back as 1).
    TimeRange child_range(int i) const { return {time_lower[i], std::min(time_upper[i], 1.0f)}; }
};

/// One primitive of a leaf: which geometry, which primitive, and its vertex indices copied inline (as
/// Embree's Triangle4i does) so a leaf test goes straight to the vertices (curves use v[0], v[1]).
struct PrimEntry {
    uint32_t geom_id, prim_id;
    uint32_t v[3] = {0, 0, 0};
};

}  // namespace stbvh
