#pragma once
/// \file N-wide inner nodes in SoA layout. Child bounds are stored at global time 0 plus a delta, so
/// a child's box at ray time t is lower + t * dlower (one multiply-add per plane). Spatial-temporal
/// nodes add each child's half-open time interval [time_lower, time_upper).

#include <cfloat>

#include "stbvh/bvh/node_ref.h"
#include "stbvh/math/lbbox.h"

namespace stbvh {

/// Spatial node: linear bounds per child (all children cover the parent's time range).
template <int N>
struct alignas(32) SpatialNode {
    float lower_x[N], upper_x[N], lower_y[N], upper_y[N], lower_z[N], upper_z[N];
    float dlower_x[N], dupper_x[N], dlower_y[N], dupper_y[N], dlower_z[N], dupper_z[N];
    NodeRef child[N];

    /// All children empty.
    void clear() {
        for (int i = 0; i < N; ++i) {
            lower_x[i] = lower_y[i] = lower_z[i] = FLT_MAX;
            upper_x[i] = upper_y[i] = upper_z[i] = -FLT_MAX;
            dlower_x[i] = dupper_x[i] = dlower_y[i] = dupper_y[i] = dlower_z[i] = dupper_z[i] = 0.0f;
            child[i] = NodeRef::empty();
        }
    }
    /// Store child i with global linear bounds (bounds at t = 0 and t = 1).
    void set(int i, NodeRef ref, const LBBox3f& global) {
        child[i] = ref;
        const BBox3f& a = global.bounds0;
        const BBox3f& b = global.bounds1;
        lower_x[i] = a.lower.x; lower_y[i] = a.lower.y; lower_z[i] = a.lower.z;
        upper_x[i] = a.upper.x; upper_y[i] = a.upper.y; upper_z[i] = a.upper.z;
        dlower_x[i] = b.lower.x - a.lower.x; dlower_y[i] = b.lower.y - a.lower.y; dlower_z[i] = b.lower.z - a.lower.z;
        dupper_x[i] = b.upper.x - a.upper.x; dupper_y[i] = b.upper.y - a.upper.y; dupper_z[i] = b.upper.z - a.upper.z;
    }
    /// Box of child i at time t, evaluated exactly as traversal does.
    BBox3f bounds_at(int i, float t) const {
        return {{lower_x[i] + t * dlower_x[i], lower_y[i] + t * dlower_y[i], lower_z[i] + t * dlower_z[i]},
                {upper_x[i] + t * dupper_x[i], upper_y[i] + t * dupper_y[i], upper_z[i] + t * dupper_z[i]}};
    }
    /// Number of non-empty children.
    int num_children() const {
        int n = 0;
        for (int i = 0; i < N; ++i) n += !child[i].is_empty();
        return n;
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
};

/// One primitive of a leaf: which geometry, which primitive, and its vertex indices copied inline (as
/// Embree's Triangle4i does) so a leaf test goes straight to the vertices (curves use v[0], v[1]).
struct PrimEntry {
    uint32_t geom_id, prim_id;
    uint32_t v[3] = {0, 0, 0};
};

}  // namespace stbvh
