#pragma once
/// \file A scene: the list of motion geometries every acceleration structure is built over.

#include <memory>
#include <vector>

#include "stbvh/motion/instance.h"
#include "stbvh/motion/motion_geometry.h"

namespace stbvh {

/// The geometries of a scene; a geometry's id is its index. Shared (read-only) by every
/// acceleration structure built from it, so vertex data is stored once. Geometries of type Instance
/// point into `instances` (one level: a prototype's own scene holds no instances).
struct Scene {
    std::vector<MotionGeometry> geometries;
    std::vector<Instance> instances;

    /// Total primitives over all geometries.
    size_t num_prims() const {
        size_t n = 0;
        for (const auto& g : geometries) n += g.num_prims;
        return n;
    }
    /// Largest segment count of any geometry (at least 1).
    uint32_t max_segments() const {
        uint32_t m = 1;
        for (const auto& g : geometries) m = std::max(m, g.segments());
        return m;
    }
    /// Bytes of vertex and index data (reported apart from the acceleration structure).
    size_t geometry_bytes() const {
        size_t b = 0;
        for (const auto& g : geometries)
            b += g.positions.size() * sizeof(Vec3f) + g.radii.size() * sizeof(float) +
                 g.indices.size() * sizeof(uint32_t);
        return b + instance_bytes();
    }
    /// Bytes of the instances' own data (transform samples, cached transforms, bounds), prototypes excluded.
    size_t instance_bytes() const {
        size_t b = instances.size() * (sizeof(Instance) + sizeof(MotionGeometry));  // + its top-level geometry record
        for (const auto& i : instances) b += i.samples.size() * sizeof(DecomposedTransform);
        return b;
    }
};

}  // namespace stbvh
