#pragma once
/// \file Cycles 4's microfiber sheen (Principled v2 Sheen, the Sheen BSDF's Microfiber model;
/// `kernel/closure/bsdf_sheen.h`): Zeltner, Burley and Chiang, "Practical Multiple-Scattering Sheen
/// Using Linearly Transformed Cosines" (2022). A cosine lobe transformed by the 3×3 matrix
/// [[a, 0, b], [0, a, 0], [0, 0, 1]] in a frame whose x axis points along the viewer's tangential
/// direction; a, b and the lobe's albedo come from Cycles' fitted table (cycles_tables.h) at
/// (cos θo, roughness). The albedo is folded into the closure weight at setup, so the lobe itself
/// integrates to 1 and its samples have weight 1. Counted as a diffuse bounce, as in Cycles.

#include <cmath>

#include "stbvh/render/bsdf_common.h"

namespace stbvh::render {

/// Microfiber sheen lobe (LTC).
struct SheenBsdf {
    float a = 1.0f;  ///< LTC transformA
    float b = 0.0f;  ///< LTC transformB

    /// Cycles' bsdf_sheen_setup: the LTC of `roughness` (clamped to [1e-3, 1]) seen at `cos_no`; its
    /// albedo goes to `albedo`. False when the fit is invalid there (Cycles then drops the closure).
    static bool setup(float roughness, float cos_no, SheenBsdf& out, float& albedo);

    BsdfEval eval(Vec3f wo, Vec3f wi) const {
        if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return {};
        const Vec3f l = to_ltc(wo, wi);
        const float len2 = sqr(a * l.x + b * l.z) + sqr(a * l.y) + sqr(l.z);
        const float v = kBsdfInvPi * std::fmax(l.z, 0.0f) * sqr(a / len2);
        return {Vec3f(v), v};
    }
    bool sample(Vec3f wo, Sample2 u, BsdfSample& s) const {
        if (!(wo.z > 0.0f)) return false;
        float dx, dy;
        concentric_disk(u, dx, dy);
        const float dz = std::sqrt(std::max(0.0f, 1.0f - dx * dx - dy * dy));
        const Vec3f l = normalize(Vec3f(dx - dz * b, dy, dz * a));
        Vec3f t, bt;
        frame(wo, t, bt);
        s.wi = t * l.x + bt * l.y + Vec3f(0.0f, 0.0f, l.z);
        if (!(s.wi.z > 0.0f)) return false;
        const BsdfEval e = eval(wo, s.wi);
        if (!(e.pdf > 0.0f)) return false;
        s.pdf = e.pdf;
        s.weight = Vec3f(1.0f);
        s.delta = s.transmission = false;
        return true;
    }

private:
    static float sqr(float x) { return x * x; }
    /// Cycles' make_orthonormals_safe_tangent(N, wi): x along the viewer's tangential direction.
    static void frame(Vec3f wo, Vec3f& t, Vec3f& bt) {
        const float r2 = wo.x * wo.x + wo.y * wo.y;
        if (r2 > 1e-12f) {
            const float inv = 1.0f / std::sqrt(r2);
            bt = Vec3f(-wo.y * inv, wo.x * inv, 0.0f);
            if (bt.x * bt.x + bt.y * bt.y >= 0.99f) {
                t = Vec3f(wo.x * inv, wo.y * inv, 0.0f);
                return;
            }
        }
        t = Vec3f(1.0f, 0.0f, 0.0f);
        bt = Vec3f(0.0f, 1.0f, 0.0f);
    }
    static Vec3f to_ltc(Vec3f wo, Vec3f wi) {
        Vec3f t, bt;
        frame(wo, t, bt);
        return {dot(wi, t), dot(wi, bt), wi.z};
    }
};

}  // namespace stbvh::render
