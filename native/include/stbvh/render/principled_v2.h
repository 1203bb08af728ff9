#pragma once
/// \file Cycles 4's Principled BSDF (v2, Blender 4.x) as lobes, assembled as Cycles 4.5's SVM does
/// (`kernel/svm/closure.h`, CLOSURE_BSDF_PRINCIPLED_ID), top layer first, each reflective layer
/// taking its estimated albedo out of the weight left for the layers below
/// (`closure_layering_weight`):
/// 1. Alpha: a Transparent BSDF of weight 1 - alpha; the rest is scaled by alpha.
/// 2. Sheen: microfiber LTC sheen (bsdf_sheen.h), weight × tint.
/// 3. Coat: GGX with the real dielectric Fresnel of Coat IOR, always energy-preserving; then the
///    layers below are tinted by Coat Tint^(1 / cos θt) (Beer's law through a unit-thick coat).
/// 4. Emission, under sheen and coat.
/// 5. Metal (× metallic): GGX with F82-tint Fresnel (f0 = base colour, F82 tint = Specular Tint);
///    the rest is scaled by 1 - metallic.
/// 6. Transmission (× transmission weight): approximated, see add_principled_v2.
/// 7. Specular: GGX with the generalized-Schlick Fresnel, f0 = F0(IOR)·2·Specular IOR Level ·
///    Specular Tint on the real Fresnel curve of the adjusted IOR.
/// 8. Diffuse: Lambert of the base colour (Subsurface Weight: approximated by Lambert too).
/// Multiscatter GGX (the default distribution) makes the metal and specular lobes energy-preserving
/// (microfacet_energy.h); GGX leaves them single-scatter.

#include "stbvh/render/shader.h"

namespace stbvh::render {

/// Append the lobes and emission of a Principled v2 closure to `sp`. Transmission is approximated:
/// a reflection lobe with the specular Fresnel of the (1 / IOR when backfacing) interface and a
/// single-scatter refraction lobe tinted by sqrt(base colour), weighted by 1 - F(cos θo) at the
/// shading normal, instead of Cycles' energy-preserving glass closure.
void add_principled_v2(const ClosureParams& c, float cos_no, bool backfacing, ShadedPoint& sp);

/// True when a sheen or coat layer lies over the closure's emission (which then depends on the view).
bool principled_v2_layered(const ClosureParams& c);

}  // namespace stbvh::render
