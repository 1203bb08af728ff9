#pragma once
/// \file Cycles 4.5's precomputed BSDF tables (Blender `intern/cycles/scene/shader.tables`, copied bit for bit
/// from the Cycles 4.5 of the bpy 4.5 wheel by native/tools/cycles_tables.py) and Cycles' linear table lookup
/// (`kernel/util/lookup_table.h`). Axes run over [0, 1], x fastest.

namespace stbvh::render::cycles_tables {

/// Directional albedo E(roughness, cos) of single-scatter GGX reflection, 32 x 32.
extern const float kTable_ggx_E[1024];
/// Its cosine-weighted average Eavg(roughness), 32.
extern const float kTable_ggx_Eavg[32];
/// Directional albedo of GGX glass (reflection + refraction, dielectric Fresnel), 16 x 16 x 16 over
/// (roughness, cos, z = sqrt(|ior - 1| / (ior + 1))), for IOR > 1 ...
extern const float kTable_ggx_glass_E[4096];
/// ... its average over cos, 16 x 16 over (roughness, z) ...
extern const float kTable_ggx_glass_Eavg[256];
/// ... and both for 1 / IOR (leaving the denser side).
extern const float kTable_ggx_glass_inv_E[4096];
extern const float kTable_ggx_glass_inv_Eavg[256];
/// Microfiber sheen LTC fit (Zeltner et al. 2022): transform a, b and albedo, 3 x 32 x 32 over (cos, roughness).
extern const float kTable_sheen_ltc[3072];
/// Generalized-Schlick albedo factor s of GGX reflection with the real dielectric Fresnel curve, 16 x 16 x 16
/// over (roughness, cos, z = sqrt(|ior - 1| / (ior + 1))): reflectance = mix(F0, F90, s).
extern const float kTable_ggx_gen_schlick_ior_s[4096];
/// The same for Schlick exponents, z = 1 / (0.2 exponent + 1) (F82 uses z = 0.5).
extern const float kTable_ggx_gen_schlick_s[4096];

/// Cycles' lookup_table_read: linear interpolation of `size` samples over x in [0, 1] (clamped).
float lookup(const float* table, float x, int size);
/// Cycles' lookup_table_read_2D (y outer).
float lookup(const float* table, float x, float y, int xsize, int ysize);
/// Cycles' lookup_table_read_3D (z outer).
float lookup(const float* table, float x, float y, float z, int xsize, int ysize, int zsize);

}  // namespace stbvh::render::cycles_tables
