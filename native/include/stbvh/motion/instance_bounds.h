#pragma once
/// \file Conservative linear bounds of a moving instance over any time range. A rotating box does not move
/// linearly, so the box is sampled densely enough that each sub-interval sweeps at most kMaxArcStep radians,
/// the paper's figure-4 shift makes the line cover every sample, and an arc-versus-chord margin covers the
/// motion between samples: a point p(t) = R(t) S(t) x + T(t) leaves the chord between two samples h apart by
/// at most h^2 / 8 * max|p''|, and |p''| <= (w^2 |S| + 2 w |S'|) |x| (w the angular speed; T and S are linear).

#include <algorithm>
#include <cfloat>

#include "stbvh/motion/instance.h"
#include "stbvh/motion/linear_bounds.h"

namespace stbvh {

/// Largest rotation between two box samples of a moving instance (radians).
inline constexpr float kMaxArcStep = 0.05f;

/// Frobenius norm of the difference of two scale/shear matrices.
inline float scale_difference(const DecomposedTransform& a, const DecomposedTransform& b) {
    float s = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) s += (a.scale[i][j] - b.scale[i][j]) * (a.scale[i][j] - b.scale[i][j]);
    return std::sqrt(s);
}

/// Largest distance of a corner of `b` from the origin (the pivot of rotation and scale).
inline float corner_radius(const BBox3f& b) {
    const Vec3f m = max(abs(b.lower), abs(b.upper));
    return length(m);
}

/// Linear bounds over `range` of instance `inst` owned by geometry `g`, valid at every time in the range
/// (outside its own time range the instance is frozen at its first or last sample, as vertex motion is).
inline LBBox3f instance_linear_bounds(const MotionGeometry& g, const Instance& inst, TimeRange range) {
    const BBox3f& pb = inst.prototype_bounds;
    const float fp = 64.0f * FLT_EPSILON;  // transform, inverse and re-composition in float, relative to magnitude
    auto widen = [&](LBBox3f lb, float margin) {
        for (BBox3f* b : {&lb.bounds0, &lb.bounds1}) {
            const float m = std::max(reduce_max(abs(b->lower)), reduce_max(abs(b->upper)));
            const Vec3f e(margin + fp * m);
            b->lower -= e, b->upper += e;
        }
        return round_outward(lb);
    };
    if (g.steps == 1) return widen(LBBox3f(transformed_box(inst.static_transform, pb)), 0.0f);

    const float r0 = range.lower, r1 = range.upper;
    const float tb = g.time_range.lower, dt = g.time_range.size() / float(g.segments());
    const float radius = corner_radius(pb);
    auto box_at = [&](float t) {
        const float s = g.local_time(t);
        const float i = std::min(std::floor(s), float(g.segments() - 1));
        return transformed_box(inst.transform_at({uint32_t(i), s - i}), pb);
    };
    // Sample times: both ends, and inside each motion segment overlapping the range a step of at most kMaxArcStep.
    std::vector<float> times{r0};
    float margin = 0.0f;
    for (uint32_t i = 0; i < g.segments() && r1 > r0; ++i) {
        const float a = std::max(r0, tb + float(i) * dt), b = std::min(r1, tb + float(i + 1) * dt);
        if (!(b > a)) continue;
        const DecomposedTransform &s0 = inst.samples[i], &s1 = inst.samples[i + 1];
        const float w = rotation_angle_between(s0.rotation, s1.rotation) / dt;  // radians per unit time
        const int k = std::max(1, int(std::ceil(w * (b - a) / kMaxArcStep)));
        const float h = (b - a) / float(k);
        const float accel = (w * w * std::max(s0.scale_norm(), s1.scale_norm()) + 2.0f * w * scale_difference(s0, s1) / dt) * radius;
        margin = std::max(margin, 2.0f * h * h / 8.0f * accel);  // 2x: nlerp's uneven speed and float slack
        for (int j = 0; j <= k; ++j) times.push_back(j == k ? b : a + float(j) * h);
    }
    times.push_back(r1);
    BBox3f b0 = box_at(r0), b1 = box_at(r1);
    if (r1 > r0) {
        Vec3f lo(0.0f), hi(0.0f);
        for (float t : times) {
            const BBox3f bk = box_at(t), bt = lerp(b0, b1, (t - r0) / (r1 - r0));
            lo = min(lo, bk.lower - bt.lower);
            hi = max(hi, bk.upper - bt.upper);
        }
        b0 = BBox3f(b0.lower + lo, b0.upper + hi);
        b1 = BBox3f(b1.lower + lo, b1.upper + hi);
    }
    return widen({b0, b1}, margin);
}

}  // namespace stbvh
