#pragma once
/// \file Leaf primitive test: looks a primitive up in the scene, interpolates it to the ray time with
/// the segment rule, and runs the triangle or curve intersector. BVH and brute force both call this,
/// so their hits are bit-identical.

#include <algorithm>
#include <cmath>

#include "stbvh/bvh/accel.h"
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

/// Closer-hit order: smaller t, then smaller (inst_id, geom_id, prim_id), so every traversal order picks the
/// same hit (a primitive outside any instance has inst_id = kInvalidId).
inline bool closer(float t, uint32_t geom_id, uint32_t prim_id, const Hit& hit, uint32_t inst_id = kInvalidId) {
    if (t != hit.t) return t < hit.t;
    if (inst_id != hit.inst_id) return inst_id < hit.inst_id;
    return geom_id != hit.geom_id ? geom_id < hit.geom_id : prim_id < hit.prim_id;
}

/// A ray in an instance's space at the ray's time (direction not normalized, so t is the same in both spaces),
/// and the inverse transform that maps normals back (inverse transpose).
struct InstanceRay {
    Ray ray;
    AffineTransform world_to_instance;
};

/// `ray` in the space that `world_to_instance` maps to.
inline InstanceRay instance_ray(const AffineTransform& world_to_instance, const Ray& ray) {
    InstanceRay ir;
    ir.world_to_instance = world_to_instance;
    ir.ray = ray;
    ir.ray.org = world_to_instance.point(ray.org);
    ir.ray.dir = world_to_instance.vector(ray.dir);
    return ir;
}

/// Transform `ray` into the space of instance geometry `g` at the ray time.
inline InstanceRay instance_ray(const Scene& scene, const MotionGeometry& g, const Ray& ray) {
    return instance_ray(instance_transforms_at(scene.instances[g.instance_id], g, ray.time).to_instance, ray);
}

/// False only if `ray` certainly misses box `b` within [ray.tnear, tfar]: a slab test on the box grown by a
/// margin (1e-4 of the box's and the origin's magnitudes) far above the test's rounding, so that no hit inside the
/// box is ever culled (NaNs never cull). Instances test their prototype's box in instance space with it before
/// the prototype's traversal: an oriented box, tighter than the world box that led the ray there.
inline bool may_hit_box(const Ray& ray, const BBox3f& b, float tfar) {
    const float mag = std::max({reduce_max(b.upper - b.lower), reduce_max(abs(b.lower)), reduce_max(abs(b.upper)),
                                reduce_max(abs(ray.org))});
    const float pad = 1e-4f * mag;
    float t0 = ray.tnear, t1 = tfar;
    for (int a = 0; a < 3; ++a) {
        const float lo = b.lower[a] - pad, hi = b.upper[a] + pad, o = ray.org[a], d = ray.dir[a];
        if (d == 0.0f) {
            if (o < lo || o > hi) return false;
            continue;
        }
        float n = (lo - o) / d, f = (hi - o) / d;
        if (n > f) std::swap(n, f);
        t0 = std::max(t0, n);  // a NaN n or f leaves t0, t1 as they were
        t1 = std::min(t1, f);
    }
    return !(t0 > t1 + 1e-4f * std::fabs(t1));
}

/// Closest hit of an instance: the prototype traversed with the ray in instance space; the hit keeps the
/// prototype's geom_id and prim_id, gets inst_id = the instance's geometry id and a world-space Ng.
inline bool intersect_instance(const Scene& scene, PrimEntry e, const Ray& ray, Hit& hit) {
    const MotionGeometry& g = scene.geometries[e.geom_id];
    if (!g.alive(ray.time)) return false;
    InstanceRay ir = instance_ray(scene, g, ray);
    ir.ray.tfar = std::min(ray.tfar, hit.t);
    if (!(ir.ray.tfar >= ir.ray.tnear) || !is_finite(ir.ray.dir)) return false;
    if (!may_hit_box(ir.ray, scene.instances[g.instance_id].prototype_bounds, ir.ray.tfar)) return false;
    Hit h;
    if (!scene.instances[g.instance_id].prototype->intersect(ir.ray, h)) return false;
    if (!closer(h.t, h.geom_id, h.prim_id, hit, e.geom_id)) return false;
    h.inst_id = e.geom_id;
    // World Ng as the baked triangle's cross product would be: det(M) * M^-T * Ng (a mirror flips the winding);
    // curve normals point outward either way.
    const bool tri = scene.instances[g.instance_id].prototype->scene().geometries[h.geom_id].type == GeometryType::Triangles;
    h.Ng = ir.world_to_instance.transposed_vector(h.Ng) * (tri ? 1.0f / ir.world_to_instance.determinant() : 1.0f);
    hit = h;
    return true;
}

/// Test one primitive; if it is hit closer than `hit`, update `hit` and return true.
inline bool intersect_prim(const Scene& scene, PrimEntry e, const LeafRay& lr, Hit& hit) {
    const MotionGeometry& g = scene.geometries[e.geom_id];
    const Ray& ray = lr.ray;
    if (!g.hittable(ray.time, ray.mask)) return false;
    if (g.type == GeometryType::Instance) return intersect_instance(scene, e, ray, hit);
    const SegmentLookup seg = g.segment_at(ray.time);
    const float tfar = std::min(ray.tfar, hit.t);
    if (g.type == GeometryType::Triangles) {
        const uint32_t* idx = &g.indices[size_t(e.prim_id) * 3];
        const Vec3f a = g.position_at(seg, idx[0]), b = g.position_at(seg, idx[1]), c = g.position_at(seg, idx[2]);
        TriangleHit th;
        if (!intersect_triangle(lr.wt, ray.tnear, tfar, a, b, c, th)) return false;
        if (!closer(th.t, e.geom_id, e.prim_id, hit)) return false;
        hit.t = th.t; hit.u = th.u; hit.v = th.v;
        hit.geom_id = e.geom_id; hit.prim_id = e.prim_id; hit.inst_id = kInvalidId;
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
    hit.geom_id = e.geom_id; hit.prim_id = e.prim_id; hit.inst_id = kInvalidId;
    hit.Ng = ch.Ng;
    return true;
}

/// True if the primitive is hit anywhere in [tnear, tfar].
inline bool occluded_prim(const Scene& scene, PrimEntry e, const LeafRay& lr) {
    const MotionGeometry& g = scene.geometries[e.geom_id];
    if (g.type == GeometryType::Instance) {
        if (!g.alive(lr.ray.time)) return false;
        const InstanceRay ir = instance_ray(scene, g, lr.ray);
        const Instance& inst = scene.instances[g.instance_id];
        return is_finite(ir.ray.dir) && may_hit_box(ir.ray, inst.prototype_bounds, ir.ray.tfar) &&
               inst.prototype->occluded(ir.ray);
    }
    Hit h;
    return intersect_prim(scene, e, lr, h);
}

}  // namespace stbvh
