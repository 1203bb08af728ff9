#pragma once
/// \file Geometry with piecewise-linear motion: `steps` equidistant positions per vertex over the
/// geometry's own time range. Triangles and line-segment curves share this storage.

#include <cmath>
#include <cstdint>
#include <vector>

#include "stbvh/math/bbox.h"
#include "stbvh/math/interval.h"
#include "stbvh/util/huge_page_allocator.h"
#include "stbvh/util/inline.h"

namespace stbvh {

/// Which primitive a geometry holds.
/// Instance: the geometry is one instance of a prototype (one primitive; transform samples as steps, see motion/instance.h).
enum class GeometryType : uint8_t { Triangles = 0, Curves = 1, Instance = 2 };

/// Where time t falls in a geometry's motion: segment index and fraction within it.
struct SegmentLookup {
    uint32_t index = 0;  ///< segment i: between time steps i and i + 1
    float fraction = 0;  ///< f in [0, 1] (times outside the range extrapolate, but are never alive)
};

/// The segment rule of DESIGN.md for a motion of `segments` segments starting at `lower`, `scale` = segments /
/// (t_end - t_begin): s = (t - t_begin) * scale, i = clamp(floor(s), 0, segments - 1), f = s - i. The one
/// function BVH, brute force and the inline two-step leaf blocks use.
STBVH_INLINE SegmentLookup segment_rule(float t, float lower, float scale, uint32_t segments) {
    const float s = (t - lower) * scale;
    const float fl = std::floor(s);
    const float maxi = float(segments - 1);
    const float i = fl < 0.0f ? 0.0f : (fl > maxi ? maxi : fl);
    return {uint32_t(i), s - i};
}

/// A triangle mesh or curve set with `steps >= 1` positions per vertex, equidistant over
/// `time_range` (the geometry lives in time_range: half-open, an end of 1 includes t = 1).
/// Vertex data is stored once and shared by every acceleration structure built over it.
struct MotionGeometry {
    GeometryType type = GeometryType::Triangles;
    uint32_t steps = 1;                ///< time steps (1 = static)
    uint32_t num_vertices = 0;         ///< vertices per step
    uint32_t num_prims = 0;            ///< triangles or curve segments
    TimeRange time_range{0.0f, 1.0f};  ///< where the geometry lives
    HugeVector<Vec3f> positions;       ///< [steps * num_vertices], step-major (huge pages when large)
    std::vector<float> radii;          ///< curves only: [steps * num_vertices]
    std::vector<uint32_t> indices;     ///< 3 per triangle, 2 per curve segment
    std::vector<uint32_t> material_ids;///< per primitive material index (empty = all 0); the BVH ignores it
    std::vector<Vec3f> corner_normals; ///< triangles: shading normals [normal_steps][prims][3] (optional); the BVH ignores them
    uint32_t normal_steps = 0;         ///< 0 (none), 1 or `steps`
    std::vector<float> corner_uvs;     ///< triangles: texture coordinates [prims][3][2] (optional; what a prototype's instances are textured with)
    std::vector<float> corner_attributes; ///< triangles: [prims][3][attribute_channels] floats texture programs read (optional;
                                          ///< a prototype's own: tangents in its object space)
    uint32_t attribute_channels = 0;   ///< floats per corner in `corner_attributes`
    uint32_t instance_id = 0xFFFFFFFFu;///< instances: index into Scene::instances (steps = its transform samples)
    float time_scale = 0.0f;           ///< segments / (t_end - t_begin), cached by `finalize`
    uint32_t visibility = 0xFFFFFFFFu; ///< the ray kinds that see it (RayKind bits of Ray::mask)

    /// Segments of the motion (steps - 1; 0 for static geometry).
    uint32_t segments() const { return steps - 1; }
    /// Vertices per primitive (3 or 2).
    uint32_t verts_per_prim() const {
        return type == GeometryType::Triangles ? 3u : (type == GeometryType::Curves ? 2u : 0u);
    }
    /// Compute cached values; call after filling the arrays.
    void finalize() {
        time_scale = steps > 1 ? float(segments()) / (time_range.upper - time_range.lower) : 0.0f;
    }
    /// True if the geometry exists at time t.
    STBVH_INLINE bool alive(float t) const { return time_range.contains_time(t); }
    /// True if a ray with `mask` at time `t` can hit it: alive then, and visible to that kind of ray.
    STBVH_INLINE bool hittable(float t, uint32_t mask) const { return (visibility & mask) != 0 && alive(t); }

    /// Where time t falls in the motion (segment_rule over this geometry's range).
    STBVH_INLINE SegmentLookup segment_at(float t) const {
        if (steps == 1) return {};
        return segment_rule(t, time_range.lower, time_scale, segments());
    }
    /// Position of vertex v at time step k.
    STBVH_INLINE const Vec3f& position(uint32_t k, uint32_t v) const { return positions[size_t(k) * num_vertices + v]; }
    /// Radius of vertex v at time step k (curves).
    float radius(uint32_t k, uint32_t v) const { return radii[size_t(k) * num_vertices + v]; }
    /// Position of vertex v interpolated to a segment lookup.
    STBVH_INLINE Vec3f position_at(const SegmentLookup& s, uint32_t v) const {
        if (steps == 1) return positions[v];
        return lerp(position(s.index, v), position(s.index + 1, v), s.fraction);
    }
    /// Radius of vertex v interpolated to a segment lookup.
    float radius_at(const SegmentLookup& s, uint32_t v) const {
        if (steps == 1) return radii[v];
        return lerp(radius(s.index, v), radius(s.index + 1, v), s.fraction);
    }
    /// Vertex index `corner` of primitive `prim`.
    uint32_t vertex(uint32_t prim, uint32_t corner) const { return indices[size_t(prim) * verts_per_prim() + corner]; }

    /// Bounds of a primitive at a time step.
    STBVH_INLINE BBox3f prim_bounds_at_step(uint32_t prim, uint32_t k) const {
        BBox3f b;
        if (type == GeometryType::Triangles) {
            for (uint32_t c = 0; c < 3; ++c) b.extend(position(k, vertex(prim, c)));
        } else {
            for (uint32_t c = 0; c < 2; ++c) {
                const uint32_t v = vertex(prim, c);
                const float r = radius(k, v);
                b.extend(BBox3f(position(k, v) - Vec3f(r), position(k, v) + Vec3f(r)));
            }
        }
        return b;
    }
    /// Bounds of a primitive at fractional step s in [0, segments] (interpolated vertices).
    STBVH_INLINE BBox3f prim_bounds_at_local(uint32_t prim, float s) const {
        if (steps == 1) return prim_bounds_at_step(prim, 0);
        const float maxi = float(segments() - 1);
        float i = std::floor(s);
        i = i < 0.0f ? 0.0f : (i > maxi ? maxi : i);
        const float f = s - i;
        if (f == 0.0f) return prim_bounds_at_step(prim, uint32_t(i));
        if (f == 1.0f) return prim_bounds_at_step(prim, uint32_t(i) + 1);
        SegmentLookup seg{uint32_t(i), f};
        BBox3f b;
        for (uint32_t c = 0; c < verts_per_prim(); ++c) {
            const uint32_t v = vertex(prim, c);
            const Vec3f p = position_at(seg, v);
            const float r = type == GeometryType::Curves ? radius_at(seg, v) : 0.0f;
            b.extend(BBox3f(p - Vec3f(r), p + Vec3f(r)));
        }
        return b;
    }
    /// Local (fractional-step) time of a global time, clamped to [0, segments].
    float local_time(float t) const {
        const float s = (t - time_range.lower) * time_scale;
        return std::min(std::max(s, 0.0f), float(segments()));
    }
};

}  // namespace stbvh
