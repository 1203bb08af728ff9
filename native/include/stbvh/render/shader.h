#pragma once
/// \file A material evaluated at a shading point: its lobes (at most kMaxLobes), emission and
/// albedo, and the mixture of the lobes that the integrator samples and evaluates (Cycles'
/// `shader_bsdf_sample_closure` / `_shader_bsdf_multi_eval`: a lobe is picked by its sample
/// weight, and value and pdf are summed over all non-delta lobes for MIS).

#include <cstddef>
#include <new>
#include <type_traits>

#include "stbvh/render/lobe.h"
#include "stbvh/render/material.h"
#include "stbvh/render/texture.h"
#include "stbvh/render/texture_program.h"

namespace stbvh::render {

/// Room for N lobes that a shading point leaves uninitialised until it adds them: a default-constructed Lobe array
/// of 16 cost about 100 ns of stores per shading point (every hit makes one). Only the first `count` are read.
template <int N>
struct LobeStorage {
    static_assert(std::is_trivially_copyable_v<Lobe> && std::is_trivially_destructible_v<Lobe>);
    alignas(Lobe) unsigned char raw[N * sizeof(Lobe)];
    /// Lobe i (constructed by emplace).
    Lobe& operator[](size_t i) { return *std::launder(reinterpret_cast<Lobe*>(raw) + i); }
    /// Lobe i (constructed by emplace).
    const Lobe& operator[](size_t i) const { return *std::launder(reinterpret_cast<const Lobe*>(raw) + i); }
    /// Construct lobe i as a copy of l.
    void emplace(size_t i, const Lobe& l) { ::new (static_cast<void*>(raw + i * sizeof(Lobe))) Lobe(l); }
};

/// Lobes of one shading point.
struct ShadedPoint {
    static constexpr int kMaxLobes = 16;
    LobeStorage<kMaxLobes> lobes;  ///< the first `count` are set
    int count = 0;
    Vec3f emission;  ///< emitted radiance towards the viewer
    Vec3f albedo;    ///< sum of the non-transparent closure weights (albedo AOV)
    float sample_weight_sum = 0.0f;
    /// Normal Map / Bump: the shading normal before the map, in the local frame of the mapped one.
    /// Diffuse lobes then take Cycles' bump shadowing term (Chiang et al. 2019, bsdf.h).
    bool bumped = false;
    Vec3f unbumped{0.0f, 0.0f, 1.0f};
    /// Which term: Cycles 3.x's (Chiang et al. 2019) or, when set, Cycles 4.5's microfacet-based one
    /// (Conty Estevez et al. 2019).
    bool microfacet_bump_shadowing = false;
    /// Cycles' caustics switches at a surface reached by a diffuse bounce (light_paths.h): add() drops
    /// the glossy reflection lobes / the refraction lobes, and layers under a dropped one are not dimmed.
    bool drop_reflection = false;
    bool drop_refraction = false;

    /// Whether every lobe is a diffuse reflection (Lambert, Principled diffuse, sheen) or transparent:
    /// the closures Cycles 4.x leaves the normal of untilted.
    bool all_diffuse() const;
    /// Append a lobe (ignored when its weight is below Cycles' cutoff 1e-5, when full, or dropped by
    /// drop_reflection / drop_refraction).
    void add(const Lobe& l);
    /// False when add() drops lobes of this type (the caustics switches).
    bool keeps(LobeType t) const {
        return !((t == LobeType::Reflection && drop_reflection) || (t == LobeType::Refraction && drop_refraction));
    }
    /// Value (f·|cos θi|, weighted) and mixture pdf of the non-delta lobes. `transmission` selects
    /// the lobes on wi's side (refraction below, the others above).
    BsdfEval eval(Vec3f wo, Vec3f wi) const;
    /// Pick a lobe by `u_pick` and sample it. On success s.weight is the full path weight
    /// (mixture value / mixture pdf, or for a delta lobe its weight / pick probability), s.pdf the
    /// mixture pdf (the lobe's for delta lobes) and `picked` the lobe index.
    bool sample(Vec3f wo, float u_pick, Sample2 u, BsdfSample& s, int& picked) const;
};

/// Cycles' bump_shadowing_term: the factor of diffuse lobes for light from wi (local frame of the
/// mapped normal) when the unmapped shading normal is n0 (same frame).
float bump_shadowing_term(Vec3f n0, Vec3f wi);
/// Cycles 4.5's bump_shadowing_term for diffuse closures ("A Microfacet-Based Shadowing Function to Solve
/// the Bump Terminator Problem", Conty Estevez et al.): 0 where wi and the mapped normal lie on opposite
/// sides of the unmapped one n0, else GGX G1 at |n0·wi| with α² = min(tan²(n0, N) / 8, 1). Same frame
/// as bump_shadowing_term (the mapped normal is +z).
float microfacet_bump_shadowing_term(Vec3f n0, Vec3f wi);

/// Evaluate a material at a shading point. `cos_no` = cosine between the shading normal and the
/// direction to the viewer; `backfacing` = the viewer is behind the geometric front side (glass
/// and principled transmission then use 1 / IOR). `drop_reflection` / `drop_refraction`: Cycles' caustics
/// switches (ShadedPoint::drop_*).
ShadedPoint shade(const Material& m, float cos_no, bool backfacing, bool drop_reflection = false,
                  bool drop_refraction = false);

/// The material with its per-shading-point parameters and factors computed at `ctx` (Normal inputs
/// are skipped; see material_normal), its programs dropped.
Material with_textures(const Material& m, const TextureSet& textures, const ShadingContext& ctx);

/// shade(with_textures(m, textures, ctx), ...) without copying the material: the lobes of `m` with its
/// texture inputs and factors computed at `ctx` (the same lobes, bit for bit).
ShadedPoint shade_textured(const Material& m, const TextureSet& textures, const ShadingContext& ctx, float cos_no,
                           bool backfacing, bool drop_reflection = false, bool drop_refraction = false);

/// The shading normal of a material at `ctx`: its first Normal input (Normal Map, Bump), else ctx.N.
/// One normal per material: the add-on reports closures whose Normal inputs differ.
Vec3f material_normal(const Material& m, const TextureSet& textures, const ShadingContext& ctx);

}  // namespace stbvh::render
