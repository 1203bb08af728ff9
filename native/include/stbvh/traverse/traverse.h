#pragma once
/// \file Closest-hit and any-hit traversal of an N-wide STBVH, templated on the leaf intersector so the
/// tree never knows what a primitive is. Children are visited near to far.

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>

#include "stbvh/bvh/bvh.h"
#include "stbvh/traverse/node_intersector.h"
#include "stbvh/util/inline.h"

namespace stbvh {

/// Stack capacity: each level pushes at most N - 1 entries (the builder stops at depth 120; a leaf forced there
/// with more than 2^22 primitives becomes up to three more levels of nodes over leaves).
template <int N>
inline constexpr int kStackSize = 124 * (N - 1) + 1;

/// A stack entry; plain data so the stack array is never initialized (it is 16 bytes x kStackSize).
struct StackEntry {
    uint64_t bits;
    float dist;
};

/// Ask for all cache lines of a hit child (node or leaf list) ahead of its test, the child descended into too
/// (without that, incoherent rays were 2-5% slower; camera rays 1% faster). A first-line-only prefetch of static
/// nodes and static blocks cost mixed230k surface rays 5% (RESULTS.md, issue 21). `base` is Bvh::base().
template <int N>
STBVH_INLINE void prefetch_stacked(const unsigned char* base, NodeRef ref) {
    const NodeRef::Kind kind = ref.kind();
    const unsigned char* p = base + (ref.is_inner() ? ref.index() : ref.leaf_first()) * kTreeUnit;
    __builtin_prefetch(p, 0, 3);
    if (kind == NodeRef::Empty) return;
    const size_t bytes = kind == NodeRef::Spatial ? sizeof(SpatialNode<N>) : kind == NodeRef::Temporal ? sizeof(TemporalNode<N>)
                         : kind == NodeRef::Static ? sizeof(StaticNode<N>) : Bvh<N>::leaf_bytes(ref);
    const uintptr_t end = uintptr_t(p) + bytes;
    for (uintptr_t line = (uintptr_t(p) & ~uintptr_t(63)) + 64; line < end; line += 64)  // leaf lists start on 16 bytes
        __builtin_prefetch(reinterpret_cast<const void*>(line), 0, 3);
}

/// Hit mask of inner node `ref` of any kind, with one switch on its kind: finds the node in the tree's memory
/// `base` (Bvh::base()), tests it and points `children` at its child refs; `dist` receives entry distances.
template <int N>
STBVH_INLINE uint32_t intersect_inner(const unsigned char* base, NodeRef ref, const NodeRay<N>& nr, float tfar, float* dist,
                                      const NodeRef*& children) {
    const unsigned char* p = base + ref.index() * kTreeUnit;
    switch (ref.kind()) {
        case NodeRef::Static: {
            const StaticNode<N>& node = *reinterpret_cast<const StaticNode<N>*>(p);
            children = node.child;
            return intersect_node<N, false>(node, nr, tfar, dist);
        }
        case NodeRef::Spatial: {
            const SpatialNode<N>& node = *reinterpret_cast<const SpatialNode<N>*>(p);
            children = node.child;
            return intersect_node<N, true>(node, nr, tfar, dist);
        }
        default: {
            const TemporalNode<N>& node = *reinterpret_cast<const TemporalNode<N>*>(p);
            children = node.child;
            const uint32_t tm = time_mask(node, nr.time);
            return tm ? intersect_node<N, true>(node, nr, tfar, dist) & tm : 0u;
        }
    }
}

/// Ulps of the largest corner depth by which a triangle's computed distance may fall short of its exact one.
inline constexpr float kTieSlackUlps = 8.0f;

/// Absolute slack added to the closest distance when boxes are pruned against it. The watertight test's t is
/// accurate to a few ulps of the depths of the triangle's corners, not of t: a hit near a corner that is close to
/// the origin, on a triangle whose other corners are far (tests/fuzz/regressions/scene_rays/tiny_triangles_tie: t
/// = 4.9e-4, corners 130 away), comes out up to ~1e-8 short. A neighbour sharing that edge gets the same t, but its
/// box's exact entry lies beyond it; pruned there, the BVH would keep whichever of the two it met first, while
/// brute force keeps the smaller id (prim_intersector.h `closer`). With this slack every box within the error of
/// the hit is still visited, so ties meet the same id tie-break as in brute force. It is kTieSlackUlps ulps of the
/// largest distance from the origin to the tree's root bounds, in units of the ray direction's largest component;
/// 0 for an empty or non-finite tree.
template <int N>
STBVH_INLINE float tie_margin(const Bvh<N>& bvh, const Ray& ray) {
    // |x - org| is convex in x, so its largest value over the corners of both root boxes is at the lower or upper
    // end of their union: the same value as taking every corner.
    const BBox3f& b0 = bvh.root_bounds.bounds0;
    const BBox3f& b1 = bvh.root_bounds.bounds1;
    float m = 0.0f;
    for (int a = 0; a < 3; ++a)
        m = std::max({m, std::fabs(std::min(b0.lower[a], b1.lower[a]) - ray.org[a]),
                      std::fabs(std::max(b0.upper[a], b1.upper[a]) - ray.org[a])});
    const float d = std::max({std::fabs(ray.dir.x), std::fabs(ray.dir.y), std::fabs(ray.dir.z)});
    const float margin = kTieSlackUlps * FLT_EPSILON * m / d;
    return margin < INFINITY ? margin : 0.0f;  // also 0 for NaN
}

/// Does nothing with the inner nodes a traversal tests (benchmarks pass a counter instead).
struct NoNodeVisit {
    void operator()(NodeRef) const {}
};

/// Closest hit. `leaf(ref, tfar)` tests the primitives of leaf `ref` (any leaf kind) and returns the
/// current closest distance (ray.tfar if none), which prunes the rest of the traversal. `visit(ref)` sees every
/// inner node tested.
template <int N, class LeafFn, class NodeVisit = NoNodeVisit>
inline void traverse_closest(const Bvh<N>& bvh, const Ray& ray, LeafFn&& leaf, NodeVisit&& visit = NodeVisit{}) {
    if (bvh.root.is_empty() || !bvh.root_range.contains_time(ray.time)) return;
    const NodeRay<N> nr(ray);
    const float margin = tie_margin(bvh, ray);
    const unsigned char* const base = bvh.base();
    float tfar = ray.tfar;
    // Boxes are tested against tfar rounded up: a hit at exactly tfar (tnear == tfar, or a tie with the closest
    // hit so far) may lie on a box face whose computed entry distance rounds above it; and the closest hit's t may
    // itself be short by its triangle's error (tie_margin). tfar = inf stays inf. Updated after every leaf.
    float box_far = tfar * kRobustFar + margin;
    StackEntry stack[kStackSize<N>];
    int sp = 0;
    stack[sp++] = {bvh.root.bits, ray.tnear};
    alignas(32) float dist[N];
    while (sp > 0) {
        const StackEntry e = stack[--sp];
        if (e.dist > box_far) continue;
        NodeRef ref{e.bits};
        while (ref.is_inner()) {
            const NodeRef* children;
            visit(ref);
            uint32_t mask = intersect_inner(base, ref, nr, box_far, dist, children);
            if (!mask) { ref = NodeRef::empty(); break; }
            const int first = __builtin_ctz(mask);
            mask &= mask - 1;
            // One hit: go down at once (its lines are loaded by the next test anyway; no prefetch).
            if (!mask) { ref = children[first]; prefetch_stacked<N>(base, ref); continue; }
            const int second = __builtin_ctz(mask);
            mask &= mask - 1;
            const StackEntry a{children[first].bits, dist[first]}, b{children[second].bits, dist[second]};
            if (!mask) {  // two hits, the common case: push the farther (ties: the lower slot is nearer), go down the nearer
                const bool swap = b.dist < a.dist;
                const StackEntry& near = swap ? b : a;
                const StackEntry& far = swap ? a : b;
                stack[sp++] = far;
                prefetch_stacked<N>(base, NodeRef{far.bits});
                ref = NodeRef{near.bits};
                prefetch_stacked<N>(base, ref);
                continue;
            }
            // Three or more: push all, sort the pushed entries farthest first (insertion sort; among equal distances
            // the lower slot ends nearer the top), pop the nearest.
            const int bottom = sp;
            stack[sp++] = a;
            prefetch_stacked<N>(base, NodeRef{a.bits});
            auto insert = [&](const StackEntry h) {
                int j = sp++;
                while (j > bottom && stack[j - 1].dist <= h.dist) { stack[j] = stack[j - 1]; --j; }
                stack[j] = h;
                prefetch_stacked<N>(base, NodeRef{h.bits});
            };
            insert(b);
            while (mask) {
                const int i = __builtin_ctz(mask);
                mask &= mask - 1;
                insert({children[i].bits, dist[i]});
            }
            ref = NodeRef{stack[--sp].bits};
        }
        if (ref.is_leaf()) {
            tfar = leaf(ref, tfar);
            box_far = tfar * kRobustFar + margin;
        }
    }
}

/// Any hit: `leaf(ref)` returns true as soon as a primitive is hit; traversal stops then.
template <int N, class LeafFn>
inline bool traverse_any(const Bvh<N>& bvh, const Ray& ray, LeafFn&& leaf) {
    if (bvh.root.is_empty() || !bvh.root_range.contains_time(ray.time)) return false;
    const NodeRay<N> nr(ray);
    const unsigned char* const base = bvh.base();
    uint64_t stack[kStackSize<N>];
    int sp = 0;
    stack[sp++] = bvh.root.bits;
    alignas(32) float dist[N];
    while (sp > 0) {
        const NodeRef ref{stack[--sp]};
        if (ref.is_inner()) {
            const NodeRef* children;
            uint32_t mask = intersect_inner(base, ref, nr, ray.tfar * kRobustFar, dist, children);  // see traverse_closest
            while (mask) {
                const int i = __builtin_ctz(mask);
                mask &= mask - 1;
                stack[sp++] = children[i].bits;
            }
        } else if (ref.is_leaf()) {
            if (leaf(ref)) return true;
        }
    }
    return false;
}

}  // namespace stbvh
