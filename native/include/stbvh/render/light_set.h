#pragma once
/// \file The lights of a render and how next-event estimation picks one (Cycles 3.4, no light tree):
/// analytic lights (a world with an environment map counts as one; a constant world is not sampled)
/// uniformly, emissive triangles in proportion to area × emission, the two groups 50/50 when both exist.
/// Emissive triangles of instances are lights too: one entry per instance and prototype triangle, placed
/// with the instance's transform at the sample time (one level: prototypes holding instances are not searched).

#include <vector>

#include "stbvh/motion/scene.h"
#include "stbvh/render/light.h"
#include "stbvh/render/material.h"

namespace stbvh::render {

/// An emissive triangle: geometry and primitive id (in the prototype's scene for an instance's triangle),
/// and the instance's top-level geometry id (kInvalidId for a top-level triangle), as in a Hit.
struct EmissiveTriangle {
    uint32_t geom_id, prim_id;
    uint32_t inst_id = kInvalidId;
};

/// The world-space corners (a, b, c) and material of an emissive triangle at `time`; false if the triangle
/// (or its instance) does not exist then.
bool emissive_triangle_at(const Scene& scene, const EmissiveTriangle& et, float time, Vec3f& a, Vec3f& b, Vec3f& c,
                          uint32_t& material);

/// The analytic lights plus the emissive triangles of a scene, with picking probabilities.
class LightSet {
   public:
    /// Collect lights and every emissive triangle of `scene` (material emission > 0).
    LightSet(std::vector<Light> lights, const Scene& scene, const MaterialTable& materials);

    /// Analytic lights (finalized).
    const std::vector<Light>& lights() const { return lights_; }
    /// Emissive triangles.
    const std::vector<EmissiveTriangle>& emissive() const { return emissive_; }
    /// True if there is nothing to sample.
    bool empty() const { return sampled_.empty() && emissive_.empty(); }
    /// Probability of picking analytic light i (0 for a light that is not sampled).
    float light_pick_pdf(size_t i) const {
        return lights_[i].sampled_by_nee() ? p_analytic_ / float(sampled_.size()) : 0.0f;
    }
    /// Probability of picking the triangle (geom, prim) of top-level geometry `geom`, or of the prototype of
    /// instance `inst` (a Hit's ids; 0 if it is not emissive).
    float triangle_pick_pdf(uint32_t geom, uint32_t prim, uint32_t inst = kInvalidId) const {
        const uint32_t top = inst == kInvalidId ? geom : inst, local = inst == kInvalidId ? 0u : geom;
        if (top >= tri_pmf_.size() || local >= tri_pmf_[top].size() || tri_pmf_[top][local].empty()) return 0.0f;
        return (1.0f - p_analytic_) * tri_pmf_[top][local][prim];
    }

    /// A pick: an analytic light index, or an emissive triangle index (`is_triangle`), with its pmf.
    struct Pick {
        bool is_triangle = false;  ///< an emissive triangle (index into emissive()) rather than a light
        uint32_t index = 0;        ///< index into lights() or emissive()
        float pmf = 0.0f;          ///< probability of this pick
        float remapped_u = 0.0f;  ///< u rescaled to [0, 1) within the chosen entry (reusable)
    };
    /// Pick with a uniform number u.
    Pick pick(float u) const;

   private:
    std::vector<Light> lights_;
    std::vector<uint32_t> sampled_;             ///< indices into lights_ of the lights NEE samples
    std::vector<EmissiveTriangle> emissive_;
    std::vector<float> tri_cdf_;                ///< normalized CDF over emissive_ (size + 1)
    /// pmf within the triangle group: [top-level geometry][prototype geometry (0 for a mesh)][prim]
    std::vector<std::vector<std::vector<float>>> tri_pmf_;
    float p_analytic_ = 1.0f;
};

}  // namespace stbvh::render
