#pragma once
/// \file Instances of the two-level STBVH: a prototype (any scene with its own acceleration structure, built
/// once and shared) placed by a transform motion track of M >= 1 samples over the instance's time range.
/// In the top-level scene an instance is a geometry of type Instance with one primitive and `steps` = M, so
/// the same MBSAH builder, segment lookup, temporal-split alignment and traversal serve both levels.

#include <memory>
#include <vector>

#include "stbvh/math/bbox.h"
#include "stbvh/motion/motion_geometry.h"
#include "stbvh/motion/transform_motion.h"

namespace stbvh {

class Accel;

/// A prototype placed by transform motion. Times are global shutter times: the prototype is traversed at the
/// ray's own time, the transform is interpolated at that time over the owning geometry's time range.
struct Instance {
    std::shared_ptr<const Accel> prototype;     ///< built once, shared by every instance of it
    std::vector<DecomposedTransform> samples;   ///< M samples, equidistant over the geometry's time range
    /// quat_arc of each segment's rotations (M - 1; set with the samples by add_instance, or empty: computed per call)
    std::vector<QuatArc> arcs;
    AffineTransform static_transform;           ///< samples[0] composed (used when M == 1)
    AffineTransform static_inverse;             ///< its inverse
    BBox3f prototype_bounds;                    ///< prototype-space box containing the prototype at all times

    /// Instance-to-world transform at a segment lookup of the owning geometry.
    AffineTransform transform_at(const SegmentLookup& s) const {
        if (samples.size() == 1) return static_transform;
        const DecomposedTransform &a = samples[s.index], &b = samples[s.index + 1];
        if (s.index < arcs.size()) return compose(interpolate(a, b, arcs[s.index], s.fraction));
        return compose(interpolate(a, b, s.fraction));
    }
};

/// An instance's transform at one time and its inverse, exactly as transform_at(...) and .inverse() give them.
struct InstanceTransforms {
    AffineTransform to_world;     ///< instance to world
    AffineTransform to_instance;  ///< world to instance
};

/// The transforms of instance `inst` (owned by geometry `g`) at time `t`: the one place rays and surfaces get them.
/// (A per-thread memo keyed by instance and time was tried: every ray of a path shares its time, but the lookups
/// cost what the hits saved on the parade, RESULTS.md.)
inline InstanceTransforms instance_transforms_at(const Instance& inst, const MotionGeometry& g, float t) {
    if (g.steps == 1) return {inst.static_transform, inst.static_inverse};
    InstanceTransforms tr;
    tr.to_world = inst.transform_at(g.segment_at(t));
    tr.to_instance = tr.to_world.inverse();
    return tr;
}

/// Bounding box of `b` under an affine transform (its eight corners transformed).
inline BBox3f transformed_box(const AffineTransform& a, const BBox3f& b) {
    BBox3f r;
    for (int c = 0; c < 8; ++c)
        r.extend(a.point({c & 1 ? b.upper.x : b.lower.x, c & 2 ? b.upper.y : b.lower.y, c & 4 ? b.upper.z : b.lower.z}));
    return r;
}

}  // namespace stbvh
