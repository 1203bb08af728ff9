#pragma once
/// \file Build primitives (paper section 3.3): one per primitive and current time range.

#include <cstdint>
#include <vector>

#include "stbvh/math/lbbox.h"
#include "stbvh/motion/instance_bounds.h"
#include "stbvh/motion/linear_bounds.h"
#include "stbvh/motion/scene.h"
#include "stbvh/util/memory.h"

namespace stbvh {

/// A build primitive: local linear bounds over the build range it belongs to, the number of its
/// motion segments active in that range (the MBSAH count) and its total segment count.
struct PrimRef {
    LBBox3f lbounds;
    uint32_t geom_id = 0, prim_id = 0;
    uint32_t active_segments = 0, total_segments = 0;

    /// Centre of the bounds at the centre of the range (what object splits bin).
    Vec3f center() const { return lbounds.center_box().center(); }
    /// One coordinate of center(), bit for bit (the same products and sums on that axis alone).
    float center(int axis) const {
        const float* f = &lbounds.bounds0.lower.x;
        return (f[axis] * 0.5f + f[6 + axis] * 0.5f + (f[3 + axis] * 0.5f + f[9 + axis] * 0.5f)) * 0.5f;
    }
};

/// Primitive references of one build, with their bytes counted.
using PrimRefVector = std::vector<PrimRef, CountingAllocator<PrimRef>>;

/// Build reference of `prim` of geometry `geom_id` over `range`; false if it is not alive there. With
/// `linear_once` (BuildConfig::count_linear_motion_once), a primitive whose bounds move linearly over the range
/// counts as one active segment: cutting its time cannot shrink its bounds (prim_linear_bounds' `linear`).
inline bool make_prim_ref(const Scene& scene, uint32_t geom_id, uint32_t prim, TimeRange range, PrimRef& out, bool linear_once) {
    const MotionGeometry& g = scene.geometries[geom_id];
    const uint32_t active = active_segment_count(g, range);
    if (active == 0) return false;
    bool linear = false;
    out.lbounds = g.type == GeometryType::Instance ? instance_linear_bounds(g, scene.instances[g.instance_id], range)
                                                   : prim_linear_bounds(g, prim, range, linear_once && active > 1 ? &linear : nullptr);
    out.geom_id = geom_id;
    out.prim_id = prim;
    out.active_segments = linear ? 1u : active;
    out.total_segments = std::max(g.segments(), 1u);
    return true;
}

}  // namespace stbvh
