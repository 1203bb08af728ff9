#pragma once
/// \file A ray with a shutter time, and the hit record intersectors fill.

#include <cstdint>
#include <limits>

#include "stbvh/math/vec.h"

namespace stbvh {

/// Kinds of rays, as bits of Ray::mask and MotionGeometry::visibility (Blender's per-object ray visibility).
enum RayKind : uint32_t {
    kCameraRay = 1u,    ///< primary rays from the camera
    kShadowRay = 2u,    ///< rays toward a light sample
    kIndirectRay = 4u,  ///< rays scattered by a surface (diffuse, glossy, transmission)
    kAllRays = 0xFFFFFFFFu,
};

/// A ray: origin, direction (not necessarily unit), valid distances [tnear, tfar], time in [0, 1], and the
/// kinds it counts as (a geometry is hit only if its visibility shares a bit with the mask).
struct Ray {
    Vec3f org, dir;
    float tnear = 0.0f;
    float tfar = std::numeric_limits<float>::infinity();
    float time = 0.0f;
    uint32_t mask = kAllRays;
};

/// Sentinel id for "no hit".
inline constexpr uint32_t kInvalidId = 0xFFFFFFFFu;

/// The closest hit so far: distance t, barycentrics (u, v) or curve parameter u, ids.
/// geom_id == kInvalidId means miss. `Ng` is the unnormalized geometric normal (in world space, also for
/// instances). For a hit on an instance, `inst_id` is the top-level geometry id of the instance and
/// geom_id / prim_id name the primitive inside its prototype; otherwise inst_id is kInvalidId.
struct Hit {
    float t = std::numeric_limits<float>::infinity();
    float u = 0.0f, v = 0.0f;
    uint32_t geom_id = kInvalidId;
    uint32_t prim_id = kInvalidId;
    uint32_t inst_id = kInvalidId;
    Vec3f Ng;
    bool valid() const { return geom_id != kInvalidId; }
};

}  // namespace stbvh
