// Light picking for next-event estimation: sampled analytic lights uniformly, emissive triangles by power.
#include "stbvh/render/light_set.h"

#include "stbvh/bvh/accel.h"

#include <algorithm>

namespace stbvh::render {

LightSet::LightSet(std::vector<Light> lights, const Scene& scene, const MaterialTable& materials)
    : lights_(std::move(lights)) {
    for (uint32_t i = 0; i < lights_.size(); ++i) {
        lights_[i].finalize();
        if (lights_[i].sampled_by_nee()) sampled_.push_back(i);
    }
    // Emissive triangles: weight = area (at the geometry's middle step; an instance's at its middle
    // transform sample) × mean emission.
    std::vector<float> weights;
    tri_pmf_.resize(scene.geometries.size());
    auto collect = [&](const MotionGeometry& geom, uint32_t top, uint32_t local, uint32_t inst, const AffineTransform& to_world) {
        if (geom.type != GeometryType::Triangles) return;
        const uint32_t k = geom.steps / 2;
        for (uint32_t p = 0; p < geom.num_prims; ++p) {
            const uint32_t mid = geom.material_ids.empty() ? 0u : geom.material_ids[p];
            const Material& m = materials.get(mid);
            if (!m.emissive()) continue;
            const Vec3f a = to_world.point(geom.position(k, geom.vertex(p, 0)));
            const Vec3f b = to_world.point(geom.position(k, geom.vertex(p, 1)));
            const Vec3f c = to_world.point(geom.position(k, geom.vertex(p, 2)));
            const float area = 0.5f * length(cross(b - a, c - a));
            const float w = area * (m.emission.x + m.emission.y + m.emission.z);
            if (!(w > 0.0f) || !std::isfinite(w)) continue;
            std::vector<std::vector<float>>& slots = tri_pmf_[top];
            if (slots.size() <= local) slots.resize(local + 1);
            if (slots[local].empty()) slots[local].assign(geom.num_prims, 0.0f);
            emissive_.push_back({inst == kInvalidId ? top : local, p, inst});
            weights.push_back(w);
        }
    };
    for (uint32_t g = 0; g < scene.geometries.size(); ++g) {
        const MotionGeometry& geom = scene.geometries[g];
        if (geom.type != GeometryType::Instance) {
            collect(geom, g, 0, kInvalidId, AffineTransform{});
            continue;
        }
        const Instance& inst = scene.instances[geom.instance_id];
        const AffineTransform mid = inst.transform_at(geom.segment_at(0.5f * (geom.time_range.lower + geom.time_range.upper)));
        const Scene& proto = inst.prototype->scene();
        for (uint32_t pg = 0; pg < proto.geometries.size(); ++pg) collect(proto.geometries[pg], g, pg, g, mid);
    }
    if (!emissive_.empty()) {
        double total = 0.0;
        for (float w : weights) total += w;
        tri_cdf_.resize(emissive_.size() + 1);
        double acc = 0.0;
        tri_cdf_[0] = 0.0f;
        for (size_t i = 0; i < emissive_.size(); ++i) {
            acc += weights[i];
            tri_cdf_[i + 1] = float(acc / total);
            const EmissiveTriangle& e = emissive_[i];
            const uint32_t top = e.inst_id == kInvalidId ? e.geom_id : e.inst_id;
            const uint32_t local = e.inst_id == kInvalidId ? 0u : e.geom_id;
            tri_pmf_[top][local][e.prim_id] = float(weights[i] / total);
        }
        tri_cdf_.back() = 1.0f;
    }
    if (sampled_.empty()) p_analytic_ = 0.0f;
    else if (emissive_.empty()) p_analytic_ = 1.0f;
    else p_analytic_ = 0.5f;
}

LightSet::Pick LightSet::pick(float u) const {
    Pick p;
    if (empty()) return p;
    if (u < p_analytic_) {
        const float s = u / p_analytic_ * float(sampled_.size());
        const uint32_t k = std::min(uint32_t(s), uint32_t(sampled_.size() - 1));
        p.index = sampled_[k];
        p.remapped_u = std::min(s - float(k), 0.99999994f);
        p.pmf = light_pick_pdf(p.index);
        return p;
    }
    const float v = std::min((u - p_analytic_) / (1.0f - p_analytic_), 0.99999994f);
    auto it = std::upper_bound(tri_cdf_.begin(), tri_cdf_.end(), v);
    size_t i = size_t(std::max<ptrdiff_t>(1, it - tri_cdf_.begin())) - 1;
    i = std::min(i, emissive_.size() - 1);
    // Skip zero-width entries (cannot be chosen).
    p.is_triangle = true;
    p.index = uint32_t(i);
    const float w = tri_cdf_[i + 1] - tri_cdf_[i];
    p.remapped_u = w > 0.0f ? std::clamp((v - tri_cdf_[i]) / w, 0.0f, 0.99999994f) : 0.0f;
    p.pmf = triangle_pick_pdf(emissive_[i].geom_id, emissive_[i].prim_id, emissive_[i].inst_id);
    return p;
}

bool emissive_triangle_at(const Scene& scene, const EmissiveTriangle& et, float time, Vec3f& a, Vec3f& b, Vec3f& c,
                          uint32_t& material) {
    const Scene* owner = &scene;
    AffineTransform to_world;
    if (et.inst_id != kInvalidId) {
        const MotionGeometry& ig = scene.geometries[et.inst_id];
        if (!ig.alive(time)) return false;
        const Instance& inst = scene.instances[ig.instance_id];
        to_world = inst.transform_at(ig.segment_at(time));
        owner = &inst.prototype->scene();
    }
    const MotionGeometry& g = owner->geometries[et.geom_id];
    if (!g.alive(time)) return false;
    const SegmentLookup seg = g.segment_at(time);
    a = g.position_at(seg, g.vertex(et.prim_id, 0));
    b = g.position_at(seg, g.vertex(et.prim_id, 1));
    c = g.position_at(seg, g.vertex(et.prim_id, 2));
    if (et.inst_id != kInvalidId) a = to_world.point(a), b = to_world.point(b), c = to_world.point(c);
    material = g.material_ids.empty() ? 0u : g.material_ids[et.prim_id];
    return true;
}

}  // namespace stbvh::render
