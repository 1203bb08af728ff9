#pragma once
/// \file Cycles 4's microfacet energy terms (`kernel/closure/bsdf_microfacet.h`, `bsdf_util.h`), from
/// its precomputed tables (cycles_tables.h): Multiscatter GGX's energy preservation
/// (`microfacet_ggx_preserve_energy`), the albedo estimates that Principled v2's layering and lobe
/// picking use (`bsdf_microfacet_estimate_albedo`), and the Fresnel helpers they need. `alpha` is
/// roughness², `mu` the cosine of the viewer to the lobe's normal.

#include "stbvh/math/vec.h"

namespace stbvh::render {

/// Multiscatter GGX energy preservation of a reflection lobe: the value is multiplied by
/// `energy_scale` = 1 / E(roughness, mu), and the closure weight (and its sample weight) by
/// `darkening`, the multi-bounce Fresnel correction for the lobe's average Fresnel `Fss`
/// (Kulla and Conty 2017; 1 when Fss = 1).
struct EnergyPreservation {
    float energy_scale = 1.0f;
    Vec3f darkening{1.0f};
};
/// Cycles' microfacet_ggx_preserve_energy for a GGX reflection lobe.
EnergyPreservation ggx_preserve_energy(float alpha, float mu, Vec3f Fss);

/// Directional albedo E(roughness, mu) of single-scatter GGX (Cycles' table_ggx_E).
float ggx_albedo(float alpha, float mu);

/// Generalized-Schlick albedo factor s for the real dielectric Fresnel curve of `ior`
/// (table_ggx_gen_schlick_ior_s): the lobe's albedo is mix(f0, f90, s).
float gen_schlick_ior_s(float alpha, float mu, float ior);
/// The same for the F82 metal model (table_ggx_gen_schlick_s at exponent 5, z = 0.5).
float gen_schlick_f82_s(float alpha, float mu);

/// (ior - 1)² / (ior + 1)².
inline float F0_from_ior(float ior) {
    const float r = (ior - 1.0f) / (ior + 1.0f);
    return r * r;
}
/// The index with that normal reflectance (f0 clamped to [0, 0.99]).
float ior_from_F0(float f0);
/// Average single-scattering Fresnel ∫ 2 cos F(cos, eta) dcos (Kulla-Conty fit, Cycles' fresnel_dielectric_Fss).
float fresnel_dielectric_Fss(float eta);
/// F82-tint: the b term for tint `tint` (Cycles' fresnel_f82tint_B).
Vec3f fresnel_f82tint_B(Vec3f f0, Vec3f tint);
/// F82: its average single-scattering Fresnel (Cycles' fresnel_f82_Fss).
Vec3f fresnel_f82_Fss(Vec3f f0, Vec3f b);

/// Cycles' closure_layering_weight: the weight left for the layers under a layer whose albedo is
/// `layer_albedo`, out of `weight`: weight · saturate(1 - max_c(layer_albedo_c / weight_c)).
Vec3f closure_layering_weight(Vec3f layer_albedo, Vec3f weight);

}  // namespace stbvh::render
