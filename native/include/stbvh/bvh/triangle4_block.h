#pragma once
/// \file The leaf block of static triangles (Embree's Triangle4 idea): the vertices of four triangles stored
/// inline in SoA order, as the 4-wide test loads them, with their ids. One load per block instead of
/// entry -> geometry -> index -> vertex. The vertices are copied exactly (not as edges), so the test computes
/// bit for bit what brute force computes from the geometry.

#include "stbvh/geometry/triangle4_intersector.h"
#include "stbvh/math/ray.h"

namespace stbvh {

/// Up to four static triangles; unused lanes have geom_id kInvalidId (and are filled from lane 0 on). A leaf's
/// blocks are all full but the last, so its lane counts follow from the leaf's primitive count.
struct alignas(16) Triangle4Block {
    Triangle4 tri;
    uint32_t geom_id[4], prim_id[4];
};

}  // namespace stbvh
