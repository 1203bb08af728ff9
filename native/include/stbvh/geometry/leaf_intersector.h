#pragma once
/// \file Leaf test of every leaf kind. Primitive entries (any geometry): triangles are interpolated to the ray
/// time and tested four at a time (triangle4_intersector.h), curves one at a time. Static-triangle blocks: the
/// inline vertices are tested as they are, one block at a time. Two-step blocks: both steps' inline vertices are
/// interpolated to the ray time in registers with the geometry's formula, then tested. Same hits as testing each
/// primitive with intersect_prim, bit for bit (brute force does that).

#include "stbvh/bvh/bvh.h"
#include "stbvh/bvh/triangle4_block.h"
#include "stbvh/bvh/triangle4_two_step_block.h"
#include "stbvh/geometry/prim_intersector.h"
#include "stbvh/geometry/triangle4_intersector.h"

namespace stbvh {

/// Intersects the primitives of leaves for one ray.
class LeafIntersector {
   public:
    /// `tree` is the start of the tree's memory (Bvh::base()): leaf references address their lists from it.
    LeafIntersector(const Scene& scene, const unsigned char* tree, const Ray& ray) : scene_(scene), tree_(tree), lr_(ray) {}

    /// Closest hit in leaf `ref` (any kind) merged into `hit`; returns the new closest distance.
    STBVH_INLINE float closest(NodeRef ref, Hit& hit) {
        if (ref.kind() == NodeRef::Leaf) return closest(ref.leaf_first(), ref.leaf_count(), hit);
        if (lr_.ray.mask == 0) return std::min(lr_.ray.tfar, hit.t);  // inline triangles are visible to every ray kind
        // Every block but the last is full: the lane count comes from the reference, not from the block.
        const int64_t count = int64_t(ref.leaf_count());
        if (ref.kind() == NodeRef::LeafTriangles) {
            const Triangle4Block* b = list<Triangle4Block>(ref.leaf_first());
            for (int64_t left = count; left > 0; left -= 4, ++b)
                flush(b->tri, b->geom_id, b->prim_id, int(std::min<int64_t>(left, 4)), hit);
        } else {
            const Triangle4TwoStepBlock* b = list<Triangle4TwoStepBlock>(ref.leaf_first());
            for (int64_t left = count; left > 0; left -= 4, ++b)
                flush(interpolate(*b), b->geom_id, b->prim_id, int(std::min<int64_t>(left, 4)), hit);
        }
        return std::min(lr_.ray.tfar, hit.t);
    }

    /// True if anything in leaf `ref` (any kind) is hit.
    bool any(NodeRef ref) {
        if (ref.kind() == NodeRef::Leaf) return any(ref.leaf_first(), ref.leaf_count());
        if (lr_.ray.mask == 0) return false;
        Hit hit;
        const int64_t count = int64_t(ref.leaf_count());
        if (ref.kind() == NodeRef::LeafTriangles) {
            const Triangle4Block* b = list<Triangle4Block>(ref.leaf_first());
            for (int64_t left = count; left > 0 && !hit.valid(); left -= 4, ++b)
                flush(b->tri, b->geom_id, b->prim_id, int(std::min<int64_t>(left, 4)), hit);
        } else {
            const Triangle4TwoStepBlock* b = list<Triangle4TwoStepBlock>(ref.leaf_first());
            for (int64_t left = count; left > 0 && !hit.valid(); left -= 4, ++b)
                flush(interpolate(*b), b->geom_id, b->prim_id, int(std::min<int64_t>(left, 4)), hit);
        }
        return hit.valid();
    }

    /// Closest hit among the `count` primitive entries at offset `first` merged into `hit`; returns the new closest distance.
    STBVH_INLINE float closest(uint64_t first, uint64_t count, Hit& hit) {
        const PrimEntry* prims = list<PrimEntry>(first);
        prefetch_vertices(prims, count);
        int n = 0;
        for (uint64_t i = 0; i < count; ++i) {
            if (!gather(prims[i], n, hit)) continue;
            if (++n == 4) flush(n, hit), n = 0;
        }
        if (n) flush(n, hit);
        return std::min(lr_.ray.tfar, hit.t);
    }

    /// True if any of the `count` primitive entries at offset `first` is hit.
    bool any(uint64_t first, uint64_t count) {
        const PrimEntry* prims = list<PrimEntry>(first);
        prefetch_vertices(prims, count);
        Hit hit;
        int n = 0;
        for (uint64_t i = 0; i < count; ++i) {
            const PrimEntry e = prims[i];
            if (scene_.geometries[e.geom_id].type == GeometryType::Instance) {
                if (occluded_prim(scene_, e, lr_)) return true;
                continue;
            }
            if (!gather(e, n, hit)) {
                if (hit.valid()) return true;  // a curve was hit
                continue;
            }
            if (++n == 4) {
                flush(n, hit), n = 0;
                if (hit.valid()) return true;
            }
        }
        if (n) flush(n, hit);
        return hit.valid();
    }

   private:
    /// The leaf list of type T at unit offset `first` of the tree's memory.
    template <class T>
    STBVH_INLINE const T* list(uint64_t first) const { return reinterpret_cast<const T*>(tree_ + first * kTreeUnit); }

    /// The block's triangles at the ray time: lerp(step 0, step 1, f) lane by lane (vec.h's a * (1 - f) + b * f),
    /// with f from segment_rule over [0, 1] and one segment, as MotionGeometry::position_at computes it.
    STBVH_INLINE const Triangle4& interpolate(const Triangle4TwoStepBlock& b) {
        const float f = segment_rule(lr_.ray.time, 0.0f, 1.0f, 1).fraction;
        const __m128 wf = _mm_set1_ps(f), w0 = _mm_set1_ps(1.0f - f);
        for (int c = 0; c < 3; ++c)
            for (int k = 0; k < 3; ++k)
                _mm_store_ps(block_.v[c][k], _mm_add_ps(_mm_mul_ps(_mm_load_ps(b.step[0].v[c][k]), w0),
                                                        _mm_mul_ps(_mm_load_ps(b.step[1].v[c][k]), wf)));
        return block_;
    }

    /// Start the vertex loads of every triangle of the leaf at once (both steps of its segment).
    STBVH_INLINE void prefetch_vertices(const PrimEntry* prims, uint64_t count) {
        for (uint64_t i = 0; i < count; ++i) {
            const PrimEntry& e = prims[i];
            const MotionGeometry& g = scene_.geometries[e.geom_id];
            if (g.type != GeometryType::Triangles) continue;
            if (e.geom_id != cached_geom_) cached_geom_ = e.geom_id, seg_ = g.segment_at(lr_.ray.time);
            for (int c = 0; c < 3; ++c) {
                __builtin_prefetch(&g.position(g.steps > 1 ? seg_.index : 0, e.v[c]));
                if (g.steps > 1) __builtin_prefetch(&g.position(seg_.index + 1, e.v[c]));
            }
        }
    }

    /// Put a live triangle into lane `lane` (true); curves and instances are tested right away against `hit`.
    STBVH_INLINE bool gather(PrimEntry e, int lane, Hit& hit) {
        const MotionGeometry& g = scene_.geometries[e.geom_id];
        if (!g.hittable(lr_.ray.time, lr_.ray.mask)) return false;
        if (g.type != GeometryType::Triangles) {
            intersect_prim(scene_, e, lr_, hit);
            return false;
        }
        if (e.geom_id != cached_geom_) cached_geom_ = e.geom_id, seg_ = g.segment_at(lr_.ray.time);
        block_.set(lane, g.position_at(seg_, e.v[0]), g.position_at(seg_, e.v[1]), g.position_at(seg_, e.v[2]));
        geom_ids_[lane] = e.geom_id, prim_ids_[lane] = e.prim_id;
        return true;
    }

    STBVH_INLINE void flush(int n, Hit& hit) { flush(block_, geom_ids_, prim_ids_, n, hit); }

    /// Test the first `n` lanes of `tri` (ids per lane) and merge the closest into `hit`.
    STBVH_INLINE void flush(const Triangle4& tri, const uint32_t* geom_ids, const uint32_t* prim_ids, int n, Hit& hit) {
        alignas(16) float t[4], u[4], v[4];
        const float tfar = std::min(lr_.ray.tfar, hit.t);
        for (uint32_t m = intersect_triangle4(lr_.wt, lr_.ray.tnear, tfar, tri, n, t, u, v); m; m &= m - 1) {
            const int i = __builtin_ctz(m);
            if (!closer(t[i], geom_ids[i], prim_ids[i], hit)) continue;
            hit.t = t[i], hit.u = u[i], hit.v = v[i];
            hit.geom_id = geom_ids[i], hit.prim_id = prim_ids[i], hit.inst_id = kInvalidId;
            const Vec3f a = tri.corner(0, i), b = tri.corner(1, i), c = tri.corner(2, i);
            hit.Ng = cross(b - a, c - a);
        }
    }

   private:
    const Scene& scene_;
    const unsigned char* tree_;
    LeafRay lr_;
    Triangle4 block_;
    uint32_t geom_ids_[4], prim_ids_[4];
    uint32_t cached_geom_ = kInvalidId;
    SegmentLookup seg_;
};

}  // namespace stbvh
