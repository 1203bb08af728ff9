// Materials -> lobes at a shading point, and the lobe mixture the integrator samples.
#include "stbvh/render/shader.h"

#include <algorithm>
#include <cmath>

#include "stbvh/render/microfacet_energy.h"
#include "stbvh/render/principled.h"
#include "stbvh/render/principled_v2.h"

namespace stbvh::render {

namespace {
constexpr float kCutoff = 1e-5f;  // Cycles' CLOSURE_WEIGHT_CUTOFF
inline float saturate(float x) { return std::clamp(x, 0.0f, 1.0f); }

Lobe make_reflection(Vec3f weight, float roughness, bool sharp = false) {
    Lobe l;
    l.type = LobeType::Reflection;
    l.weight = weight;
    l.sharp = sharp;
    const float r = sharp ? 0.0f : saturate(roughness);
    l.reflection.alpha = r * r;
    return l;
}

Lobe make_refraction(Vec3f weight, float roughness, float eta, bool sharp = false) {
    Lobe l;
    l.type = LobeType::Refraction;
    l.weight = weight;
    l.sharp = sharp;
    const float r = sharp ? 0.0f : saturate(roughness);
    l.refraction.alpha = r * r;
    l.refraction.eta = eta;
    return l;
}
}  // namespace

Vec3f closure_emission(const std::vector<ClosureDesc>& closures) {
    Vec3f e(0.0f);
    for (const ClosureDesc& c : closures) {
        bool varies = !c.factors.empty();
        for (const TextureInput& in : c.inputs)
            varies |= in.param == ClosureParam::Emission || in.param == ClosureParam::Strength ||
                       in.param == ClosureParam::Alpha || (c.kind == ClosureKind::Emission && in.param == ClosureParam::Color);
        if (varies) continue;
        if (c.kind == ClosureKind::Emission) e += c.weight * max(c.color, Vec3f(0.0f)) * c.strength;
        if (c.kind == ClosureKind::Principled) e += c.weight * saturate(c.alpha) * max(c.emission, Vec3f(0.0f)) * c.strength;
        // Principled v2: emission under a sheen or coat layer depends on the view (BSDF sampling only).
        if (c.kind == ClosureKind::PrincipledV2 && !principled_v2_layered(c))
            e += c.weight * saturate(c.alpha) * max(c.emission, Vec3f(0.0f)) * c.strength;
    }
    return max(e, Vec3f(0.0f));
}

void ShadedPoint::add(const Lobe& l) {
    Lobe x = l;
    if (!x.explicit_sample_weight && (x.type != LobeType::Reflection || !x.reflection.principled))
        x.sample_weight = std::fabs(average(x.weight));
    if (!(x.sample_weight >= kCutoff) || count >= kMaxLobes || !keeps(x.type)) return;
    if (x.type != LobeType::Transparent) albedo += x.weight;
    lobes.emplace(size_t(count++), x);
    sample_weight_sum += x.sample_weight;
}

bool ShadedPoint::all_diffuse() const {
    for (int i = 0; i < count; ++i) {
        const BounceClass c = lobes[size_t(i)].bounce_class();
        if (c != BounceClass::Diffuse && c != BounceClass::Transparent) return false;
    }
    return true;
}

float bump_shadowing_term(Vec3f n0, Vec3f wi) {
    const float cos_ni = wi.z;
    if (cos_ni < 0.0f) n0 = -n0;
    const float den = cos_ni * n0.z;
    const float g = den != 0.0f ? dot(n0, wi) / den : 0.0f;
    if (g >= 1.0f) return 1.0f;
    if (g < 0.0f) return 0.0f;
    const float g2 = g * g;
    return -g2 * g + g2 + g;
}

float microfacet_bump_shadowing_term(Vec3f n0, Vec3f wi) {
    const float cos_ns_i = dot(n0, wi), cos_ns_n = n0.z, cos_n_i = wi.z;
    if (cos_ns_i * cos_ns_n * cos_n_i < 0.0f) return 0.0f;
    const float cos_i = std::fabs(cos_ns_i), cos_d = std::fabs(cos_ns_n);
    if (cos_d >= 1.0f || cos_i >= 1.0f) return 1.0f;
    if (cos_i < 1e-6f) return 0.0f;
    const float alpha2 = std::min(std::max(0.125f * (1.0f / (cos_d * cos_d) - 1.0f), 0.0f), 1.0f);
    const float x = alpha2 * (1.0f / (cos_i * cos_i) - 1.0f);  // α² tan²θi
    return 2.0f / (1.0f + std::sqrt(1.0f + x));                // 1 / (1 + Λ), Λ = (√(1 + x) − 1) / 2
}

BsdfEval ShadedPoint::eval(Vec3f wo, Vec3f wi) const {
    BsdfEval out;
    if (!(sample_weight_sum > 0.0f)) return out;
    const float shadowing = !bumped ? 1.0f
                            : microfacet_bump_shadowing ? microfacet_bump_shadowing_term(unbumped, wi)
                                                        : bump_shadowing_term(unbumped, wi);
    for (int i = 0; i < count; ++i) {
        const Lobe& l = lobes[size_t(i)];
        if (l.delta()) continue;
        const BsdfEval e = l.eval(wo, wi);
        out.value += l.weight * e.value * (l.bounce_class() == BounceClass::Diffuse ? shadowing : 1.0f);
        out.pdf += l.sample_weight * e.pdf;
    }
    out.pdf /= sample_weight_sum;
    return out;
}

bool ShadedPoint::sample(Vec3f wo, float u_pick, Sample2 u, BsdfSample& s, int& picked) const {
    if (count == 0 || !(sample_weight_sum > 0.0f)) return false;
    // Pick a lobe by sample weight.
    float target = u_pick * sample_weight_sum;
    picked = count - 1;
    for (int i = 0; i < count; ++i) {
        if (target < lobes[size_t(i)].sample_weight) { picked = i; break; }
        target -= lobes[size_t(i)].sample_weight;
    }
    const Lobe& l = lobes[size_t(picked)];
    if (!l.sample(wo, u, s)) return false;
    if (s.delta) {
        s.weight = l.weight * s.weight * (sample_weight_sum / l.sample_weight);
        return true;
    }
    const BsdfEval e = eval(wo, s.wi);
    if (!(e.pdf > 0.0f)) return false;
    s.weight = e.value / e.pdf;
    s.pdf = e.pdf;
    return true;
}

namespace {
/// A closure's parameters with its texture inputs and Mix factors computed at `ctx` (Normal inputs skipped).
void textured_params(const ClosureDesc& c, const TextureSet& textures, const ShadingContext& ctx, ClosureParams& out) {
    out = c;
    for (const WeightFactor& f : c.factors) {
        const float x = saturate(run_texture_program(f.program, ctx, textures).x);
        out.weight *= f.invert ? 1.0f - x : x;
    }
    for (const TextureInput& in : c.inputs) {
        if (in.param == ClosureParam::Normal) continue;
        const Vec3f v = run_texture_program(in.program, ctx, textures);
        switch (in.param) {
            case ClosureParam::Color: out.color = v; break;
            case ClosureParam::SubsurfaceColor: out.subsurface_color = v; break;
            case ClosureParam::Emission: out.emission = v; break;
            case ClosureParam::Roughness: out.roughness = v.x; break;
            case ClosureParam::Metallic: out.metallic = v.x; break;
            case ClosureParam::Specular: out.specular = v.x; break;
            case ClosureParam::Alpha: out.alpha = v.x; break;
            case ClosureParam::Transmission: out.transmission = v.x; break;
            case ClosureParam::Strength: out.strength = v.x; break;
            case ClosureParam::Normal: break;  // material_normal, before the shading frame is made
        }
    }
}
}  // namespace

Material with_textures(const Material& m, const TextureSet& textures, const ShadingContext& ctx) {
    Material out = m;
    for (size_t i = 0; i < out.closures.size(); ++i) {
        textured_params(m.closures[i], textures, ctx, out.closures[i]);
        out.closures[i].inputs.clear();
        out.closures[i].factors.clear();
    }
    return out;
}

Vec3f material_normal(const Material& m, const TextureSet& textures, const ShadingContext& ctx) {
    for (const ClosureDesc& c : m.closures)
        for (const TextureInput& in : c.inputs)
            if (in.param == ClosureParam::Normal) {
                const Vec3f v = run_texture_program(in.program, ctx, textures);
                const float l = length(v);
                if (l > 0.0f && std::isfinite(l)) return v / l;
            }
    return ctx.N;
}

namespace {
/// Add the lobes and emission of one closure to `sp`.
void add_closure(const ClosureParams& c, float cos_no, bool backfacing, ShadedPoint& sp) {
    const Vec3f col = max(c.color, Vec3f(0.0f));
    switch (c.kind) {
        case ClosureKind::Diffuse: {
            Lobe d;
            d.weight = c.weight * col;
            sp.add(d);
            break;
        }
        case ClosureKind::Glossy: {
            Lobe l = make_reflection(c.weight * col, c.roughness, c.sharp);
            if ((c.multiscatter || c.height_correlated) && !c.sharp) {
                // Cycles 4's Glossy: the Cycles 4 lobe (height-correlated masking) with F = 1 (GGX:
                // bsdf_microfacet_ggx_setup), and for Multiscatter GGX (bsdf_microfacet_setup_fresnel_constant)
                // microfacet_ggx_preserve_energy for the average Fresnel `col`.
                l.reflection.v2 = FresnelV2::Constant;
                if (c.multiscatter) {
                    const EnergyPreservation e = ggx_preserve_energy(l.reflection.alpha, cos_no, col);
                    l.reflection.energy_scale = e.energy_scale;
                    l.weight *= e.darkening;
                }
            }
            sp.add(l);
            break;
        }
        case ClosureKind::Glass: {
            const float ior = std::max(c.ior, 1e-5f);
            const float eta = backfacing ? 1.0f / ior : ior;
            const float F = fresnel_dielectric_cos(cos_no, eta);
            sp.add(make_reflection(c.weight * col * F, c.roughness, c.sharp));
            sp.add(make_refraction(c.weight * col * (1.0f - F), c.roughness, eta, c.sharp));
            break;
        }
        case ClosureKind::Refraction: {
            const float ior = std::max(c.ior, 1e-5f);
            sp.add(make_refraction(c.weight * col, c.roughness, backfacing ? 1.0f / ior : ior, c.sharp));
            break;
        }
        case ClosureKind::Transparent: {
            Lobe t;
            t.type = LobeType::Transparent;
            t.weight = c.weight * col;
            sp.add(t);
            break;
        }
        case ClosureKind::Emission: sp.emission += c.weight * col * c.strength; break;
        case ClosureKind::Principled: add_principled(c, cos_no, backfacing, sp); break;
        case ClosureKind::PrincipledV2: add_principled_v2(c, cos_no, backfacing, sp); break;
    }
}
}  // namespace

ShadedPoint shade(const Material& m, float cos_no, bool backfacing, bool drop_reflection, bool drop_refraction) {
    ShadedPoint sp;
    sp.drop_reflection = drop_reflection;
    sp.drop_refraction = drop_refraction;
    if (m.closures.empty()) {  // the two-colour form
        Lobe d;
        d.weight = m.base_color;
        if (reduce_max(m.base_color) > 0.0f) sp.add(d);
        sp.emission = m.emission;
        sp.albedo = m.base_color;
        return sp;
    }
    for (const ClosureDesc& c : m.closures) add_closure(c, cos_no, backfacing, sp);
    return sp;
}

ShadedPoint shade_textured(const Material& m, const TextureSet& textures, const ShadingContext& ctx, float cos_no,
                           bool backfacing, bool drop_reflection, bool drop_refraction) {
    if (m.closures.empty()) return shade(m, cos_no, backfacing, drop_reflection, drop_refraction);
    ShadedPoint sp;
    sp.drop_reflection = drop_reflection;
    sp.drop_refraction = drop_refraction;
    // Each closure's parameters are computed in turn into one scratch value: nothing is allocated per hit.
    ClosureParams p;
    for (const ClosureDesc& c : m.closures) {
        textured_params(c, textures, ctx, p);
        add_closure(p, cos_no, backfacing, sp);
    }
    return sp;
}

}  // namespace stbvh::render
