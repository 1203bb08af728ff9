#pragma once
/// \file Leaf primitive test: looks a primitive up in the scene, interpolates it to the ray time with
/// the segment rule, and runs the triangle or curve intersector. BVH and brute force both call this,
/// so their hits are bit-identical.

#include "stbvh/bvh/node.h"
#include "stbvh/geometry/curve_intersector.h"
#include "stbvh/geometry/triangle_intersector.h"
#include "stbvh/motion/scene.h"

namespace stbvh {

/// A ray prepared for leaf tests (watertight shear constants computed once).
struct LeafRay {
    const Ray& ray;
    WatertightRay wt;
    explicit LeafRay(const Ray& r) : ray(r), wt(r) {}
};

/// Closer-hit order: smaller t, then smaller (geom_id, prim_id), so every traversal order picks the same hit.
inline bool closer(float t, uint32_t geom_id, uint32_t prim_id, const Hit& hit) {
    if (t != hit.t) return t < hit.t;
    return geom_id != hit.geom_id ? geom_id < hit.geom_id : prim_id < hit.prim_id;
}

/// Test one primitive; if it is hit closer than `hit`, update `hit` and return true.
inline bool intersect_prim(const Scene& scene, PrimEntry e, const LeafRay& lr, Hit& hit) {
    const MotionGeometry& g = scene.geometries[e.geom_id];
    const Ray& ray = lr.ray;
    if (!g.hittable(ray.time, ray.mask)) return false;
    const SegmentLookup seg = g.segment_at(ray.time);
    const float tfar = std::min(ray.tfar, hit.t);
    if (g.type == GeometryType::Triangles) {
        const uint32_t* idx = &g.indices[size_t(e.prim_id) * 3];
        const Vec3f a = g.position_at(seg, idx[0]), b = g.position_at(seg, idx[1]), c = g.position_at(seg, idx[2]);
        TriangleHit th;
        if (!intersect_triangle(lr.wt, ray.tnear, tfar, a, b, c, th)) return false;
        if (!closer(th.t, e.geom_id, e.prim_id, hit)) return false;
        hit.t = th.t; hit.u = th.u; hit.v = th.v;
        hit.geom_id = e.geom_id; hit.prim_id = e.prim_id;
        hit.Ng = cross(b - a, c - a);
        return true;
    }
    const uint32_t* idx = &g.indices[size_t(e.prim_id) * 2];
    CurveHit ch;
    if (!intersect_round_cone(ray.org, ray.dir, ray.tnear, tfar, g.position_at(seg, idx[0]), g.radius_at(seg, idx[0]),
                              g.position_at(seg, idx[1]), g.radius_at(seg, idx[1]), ch))
        return false;
    if (!closer(ch.t, e.geom_id, e.prim_id, hit)) return false;
    hit.t = ch.t; hit.u = ch.u; hit.v = 0.0f;
    hit.geom_id = e.geom_id; hit.prim_id = e.prim_id;
    hit.Ng = ch.Ng;
    return true;
}

/// True if the primitive is hit anywhere in [tnear, tfar].
inline bool occluded_prim(const Scene& scene, PrimEntry e, const LeafRay& lr) {
    Hit h;
    return intersect_prim(scene, e, lr, h);
}

}  // namespace stbvh
