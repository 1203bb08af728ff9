#pragma once
/// \file One box holding a whole scene at every time: what an instance of the scene as a prototype is bounded by.

#include "stbvh/motion/instance_bounds.h"
#include "stbvh/motion/scene.h"

namespace stbvh {

/// Box containing every geometry of `scene` at every time (vertices of all steps, widened by curve radii;
/// instances by their conservative linear bounds over the shutter).
inline BBox3f scene_bounds(const Scene& scene) {
    BBox3f b;
    for (const MotionGeometry& g : scene.geometries) {
        if (g.type == GeometryType::Instance) {
            b.extend(instance_linear_bounds(g, scene.instances[g.instance_id], {0.0f, 1.0f}).union_box());
            continue;
        }
        for (size_t i = 0; i < g.positions.size(); ++i) {
            const float r = g.type == GeometryType::Curves ? g.radii[i] : 0.0f;
            b.extend(BBox3f(g.positions[i] - Vec3f(r), g.positions[i] + Vec3f(r)));
        }
    }
    return b;
}

}  // namespace stbvh
