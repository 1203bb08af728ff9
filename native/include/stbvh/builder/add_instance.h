#pragma once
/// \file Adding an instance to a scene: checks, Cycles-style decomposition, cached static transforms.

#include <stdexcept>
#include <string>

#include "stbvh/bvh/accel.h"

namespace stbvh {

/// Append an instance of `prototype` moved by `samples` (M >= 1 instance-to-world transforms, equidistant over
/// `range`) to `scene`; returns its geometry id. Throws std::invalid_argument for a null prototype, a prototype
/// that itself holds instances (one level of instancing), no samples, a singular or non-finite sample, or a
/// bad time range.
inline uint32_t add_instance(Scene& scene, std::shared_ptr<const Accel> prototype,
                             const std::vector<AffineTransform>& samples, TimeRange range) {
    if (!prototype) throw std::invalid_argument("prototype is null");
    if (!prototype->scene().instances.empty())
        throw std::invalid_argument("prototype holds instances: only one level of instancing is supported");
    if (samples.empty()) throw std::invalid_argument("transforms: need at least one sample");
    if (!(range.lower >= 0.0f && range.upper <= 1.0f && range.lower < range.upper))
        throw std::invalid_argument("time_range must satisfy 0 <= t_begin < t_end <= 1");
    for (size_t i = 0; i < samples.size(); ++i)
        for (const auto& row : samples[i].m)
            for (float v : row)
                if (!std::isfinite(v)) throw std::invalid_argument("transforms must be finite: transforms[" + std::to_string(i) + "]");
    Instance inst;
    const long bad = decompose_motion(samples, inst.samples);
    if (bad >= 0) throw std::invalid_argument("transforms must be invertible: transforms[" + std::to_string(bad) + "] is singular");
    inst.prototype = std::move(prototype);
    inst.prototype_bounds = inst.prototype->bounds();
    inst.static_transform = compose(inst.samples[0]);
    inst.static_inverse = inst.static_transform.inverse();
    for (size_t i = 0; i + 1 < inst.samples.size(); ++i)
        inst.arcs.push_back(quat_arc(inst.samples[i].rotation, inst.samples[i + 1].rotation));
    MotionGeometry g;
    g.type = GeometryType::Instance;
    g.steps = uint32_t(samples.size());
    g.num_prims = inst.prototype_bounds.is_empty() ? 0 : 1;  // an empty prototype is never hit
    g.time_range = range;
    g.instance_id = uint32_t(scene.instances.size());
    g.finalize();
    scene.instances.push_back(std::move(inst));
    scene.geometries.push_back(std::move(g));
    return uint32_t(scene.geometries.size() - 1);
}

}  // namespace stbvh
