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
    AffineTransform static_transform;           ///< samples[0] composed (used when M == 1)
    AffineTransform static_inverse;             ///< its inverse
    BBox3f prototype_bounds;                    ///< prototype-space box containing the prototype at all times

    /// Instance-to-world transform at a segment lookup of the owning geometry.
    AffineTransform transform_at(const SegmentLookup& s) const {
        if (samples.size() == 1) return static_transform;
        return compose(interpolate(samples[s.index], samples[s.index + 1], s.fraction));
    }
};

/// Bounding box of `b` under an affine transform (its eight corners transformed).
inline BBox3f transformed_box(const AffineTransform& a, const BBox3f& b) {
    BBox3f r;
    for (int c = 0; c < 8; ++c)
        r.extend(a.point({c & 1 ? b.upper.x : b.lower.x, c & 2 ? b.upper.y : b.lower.y, c & 4 ? b.upper.z : b.lower.z}));
    return r;
}

}  // namespace stbvh
