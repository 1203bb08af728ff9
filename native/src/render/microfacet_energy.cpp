// Cycles 4's microfacet energy terms (bsdf_microfacet.h, bsdf_util.h) from its tables.
#include "stbvh/render/microfacet_energy.h"

#include <algorithm>
#include <cmath>

#include "stbvh/render/cycles_tables.h"

namespace stbvh::render {

namespace ct = cycles_tables;

namespace {
/// Cycles' table roughness: sqrt(sqrt(alpha_x alpha_y)) = sqrt(alpha) for isotropic lobes.
inline float table_rough(float alpha) { return std::sqrt(std::max(alpha, 0.0f)); }
}  // namespace

float ggx_albedo(float alpha, float mu) { return ct::lookup(ct::kTable_ggx_E, table_rough(alpha), mu, 32, 32); }

EnergyPreservation ggx_preserve_energy(float alpha, float mu, Vec3f Fss) {
    const float rough = table_rough(alpha);
    const float E = ct::lookup(ct::kTable_ggx_E, rough, mu, 32, 32);
    const float E_avg = ct::lookup(ct::kTable_ggx_Eavg, rough, 32);
    const float missing = (1.0f - E) / E;
    EnergyPreservation out;
    out.energy_scale = 1.0f + missing;
    if (!(Fss.x == 1.0f && Fss.y == 1.0f && Fss.z == 1.0f)) {
        const Vec3f Fms = Fss * E_avg / (Vec3f(1.0f) - Fss * (1.0f - E_avg));
        out.darkening = (Vec3f(1.0f) + Fms * missing) / out.energy_scale;
    }
    return out;
}

float gen_schlick_ior_s(float alpha, float mu, float ior) {
    const float z = std::sqrt(std::fabs((ior - 1.0f) / (ior + 1.0f)));
    return ct::lookup(ct::kTable_ggx_gen_schlick_ior_s, table_rough(alpha), mu, z, 16, 16, 16);
}

float gen_schlick_f82_s(float alpha, float mu) {
    return ct::lookup(ct::kTable_ggx_gen_schlick_s, table_rough(alpha), mu, 0.5f, 16, 16, 16);
}

float ior_from_F0(float f0) {
    const float s = std::sqrt(std::clamp(f0, 0.0f, 0.99f));
    return (1.0f + s) / (1.0f - s);
}

float fresnel_dielectric_Fss(float eta) {
    if (eta < 1.0f) return 0.997118f + eta * (0.1014f - eta * (0.965241f + eta * 0.130607f));
    return (eta - 1.0f) / (4.08567f + 1.00071f * eta);
}

Vec3f fresnel_f82tint_B(Vec3f f0, Vec3f tint) {
    const float f = 6.0f / 7.0f;
    const float f5 = (f * f) * (f * f) * f;
    const Vec3f schlick = f0 * (1.0f - f5) + Vec3f(f5);
    return schlick * (7.0f / (f5 * f)) * (Vec3f(1.0f) - tint);
}

Vec3f fresnel_f82_Fss(Vec3f f0, Vec3f b) {
    const float t = 1.0f / 21.0f;
    return f0 * (1.0f - t) + Vec3f(t) - b * (1.0f / 126.0f);
}

Vec3f closure_layering_weight(Vec3f layer_albedo, Vec3f weight) {
    auto ratio = [](float a, float w) { return w != 0.0f ? a / w : 0.0f; };
    const float m = std::max({ratio(layer_albedo.x, weight.x), ratio(layer_albedo.y, weight.y),
                              ratio(layer_albedo.z, weight.z)});
    return weight * std::clamp(1.0f - m, 0.0f, 1.0f);
}

}  // namespace stbvh::render
