#pragma once
/// \file The leaf block of two-step (linearly moving) triangles: both time steps' vertices of four triangles
/// stored inline in SoA order, with their ids. The test interpolates them to the ray time in registers with the
/// geometry's formula (lerp of vec.h, fraction by segment_rule), so it computes bit for bit what brute force
/// computes from the geometry, without the entry -> geometry -> index -> vertex loads.

#include "stbvh/geometry/triangle4_intersector.h"

namespace stbvh {

/// Up to four triangles of geometries with two time steps over the whole shutter (segment fraction = ray time);
/// unused lanes have geom_id kInvalidId. A leaf's blocks are all full but the last, as for Triangle4Block.
struct alignas(16) Triangle4TwoStepBlock {
    Triangle4 step[2];  ///< vertices at time 0 and time 1
    uint32_t geom_id[4], prim_id[4];
};

}  // namespace stbvh
