// Cycles 4.5 Principled BSDF v2 -> lobes (svm_node_closure_bsdf, CLOSURE_BSDF_PRINCIPLED_ID).
#include "stbvh/render/principled_v2.h"

#include <algorithm>
#include <cmath>

#include "stbvh/render/microfacet_energy.h"

namespace stbvh::render {

namespace {
constexpr float kCutoff = 1e-5f;  // CLOSURE_WEIGHT_CUTOFF
inline float saturate(float x) { return std::clamp(x, 0.0f, 1.0f); }
inline Vec3f saturate(Vec3f v) { return min(max(v, Vec3f(0.0f)), Vec3f(1.0f)); }
inline Vec3f mix_white(Vec3f f0, float s) { return f0 * (1.0f - s) + Vec3f(s); }
inline bool is_one(Vec3f v) { return v.x == 1.0f && v.y == 1.0f && v.z == 1.0f; }
inline Vec3f pow3(Vec3f v, float e) { return {std::pow(v.x, e), std::pow(v.y, e), std::pow(v.z, e)}; }

/// A Cycles 4 GGX reflection lobe: weight, Fresnel set by the caller, sample weight
/// |average(weight)| × average(albedo estimate), then Multiscatter's energy preservation.
Lobe reflection_v2(Vec3f weight, float alpha, FresnelV2 fresnel) {
    Lobe l;
    l.type = LobeType::Reflection;
    l.weight = weight;
    l.explicit_sample_weight = true;
    l.reflection.alpha = alpha;
    l.reflection.v2 = fresnel;
    return l;
}

void finish(Lobe& l, Vec3f albedo_estimate, bool preserve, float mu, Vec3f Fss) {
    l.sample_weight = std::fabs(average(l.weight)) * average(albedo_estimate);
    if (!preserve) return;
    const EnergyPreservation e = ggx_preserve_energy(l.reflection.alpha, mu, Fss);
    l.reflection.energy_scale = e.energy_scale;
    l.weight *= e.darkening;
    l.sample_weight *= average(e.darkening);
}
}  // namespace

bool principled_v2_layered(const ClosureParams& c) {
    return std::max(c.sheen, 0.0f) > kCutoff || std::max(c.clearcoat, 0.0f) > kCutoff;
}

void add_principled_v2(const ClosureParams& c, float cos_no, bool backfacing, ShadedPoint& sp) {
    const float mu = cos_no;
    const float metallic = saturate(c.metallic), subsurface = saturate(c.subsurface);
    const float specular_ior_level = std::max(c.specular, 0.0f), roughness = saturate(c.roughness);
    const Vec3f specular_tint = max(c.specular_tint_color, Vec3f(0.0f));
    const float sheen_weight = std::max(c.sheen, 0.0f), sheen_roughness = saturate(c.sheen_roughness);
    const Vec3f sheen_tint = max(c.sheen_tint_color, Vec3f(0.0f));
    const float coat_weight = std::max(c.clearcoat, 0.0f), coat_roughness = saturate(c.clearcoat_roughness);
    const float coat_ior = std::max(c.coat_ior, 1.0f);
    const Vec3f coat_tint = max(c.coat_tint, Vec3f(0.0f));
    const float transmission = saturate(c.transmission), ior = std::max(c.ior, 1e-5f);
    const Vec3f base = max(c.color, Vec3f(0.0f)), clamped_base = min(base, Vec3f(1.0f));
    const float alpha = roughness * roughness;
    const bool ms = c.multiscatter;

    Vec3f w = c.weight;
    const float opacity = saturate(c.alpha);
    if (opacity < 1.0f) {
        Lobe t;
        t.type = LobeType::Transparent;
        t.weight = w * (1.0f - opacity);
        sp.add(t);
        w *= opacity;
    }

    // Sheen.
    if (sheen_weight > kCutoff) {
        Lobe s;
        float albedo = 0.0f;
        if (SheenBsdf::setup(sheen_roughness, mu, s.sheen, albedo)) {
            s.type = LobeType::SheenV2;
            s.weight = w * sheen_tint * (sheen_weight * albedo);
            sp.add(s);
            w = closure_layering_weight(s.weight, w);
        }
    }

    // Coat.
    if (coat_weight > kCutoff) {
        Lobe l = reflection_v2(w * coat_weight, coat_roughness * coat_roughness, FresnelV2::Dielectric);
        l.reflection.ior = coat_ior;
        const float est = coat_ior > 1.0f
                              ? F0_from_ior(coat_ior) + (1.0f - F0_from_ior(coat_ior)) *
                                                            gen_schlick_ior_s(l.reflection.alpha, mu, coat_ior)
                              : fresnel_dielectric_cos(mu, coat_ior);
        finish(l, Vec3f(est), true, mu, Vec3f(fresnel_dielectric_Fss(coat_ior)));
        sp.add(l);
        if (sp.keeps(LobeType::Reflection)) w = closure_layering_weight(l.weight * est, w);  // dropped coat: no dimming
        if (!is_one(coat_tint)) {
            const float cos_nt = std::sqrt(std::max(0.0f, 1.0f - (1.0f - mu * mu) / (coat_ior * coat_ior)));
            const Vec3f t = pow3(coat_tint, 1.0f / cos_nt);
            w *= Vec3f(1.0f - coat_weight) + t * coat_weight;
        }
    }

    // Emission (under sheen and coat).
    sp.emission += w * max(c.emission, Vec3f(0.0f)) * c.strength;

    // Metal.
    if (metallic > kCutoff) {
        Lobe l = reflection_v2(w * metallic, alpha, FresnelV2::F82Tint);
        l.reflection.ior = 1.0f;
        l.reflection.f0 = clamped_base;
        const Vec3f f82 = min(specular_tint, Vec3f(1.0f));
        l.reflection.b = is_one(f82) ? Vec3f(0.0f) : fresnel_f82tint_B(clamped_base, f82);
        const Vec3f est = mix_white(clamped_base, gen_schlick_f82_s(alpha, mu));
        finish(l, est, ms, mu, fresnel_f82_Fss(clamped_base, l.reflection.b));
        sp.add(l);
        w *= 1.0f - metallic;
    }

    // Transmission (approximated; see the header).
    if (transmission > kCutoff) {
        const float eta = backfacing ? 1.0f / ior : ior;
        const Vec3f tw = w * transmission;
        Lobe r = reflection_v2(tw, alpha, FresnelV2::Schlick);
        r.reflection.ior = eta;
        r.reflection.f0 = saturate(Vec3f(F0_from_ior(ior)) * specular_tint);
        const Vec3f F = r.reflection.fresnel(mu);
        finish(r, F, false, mu, Vec3f(1.0f));
        sp.add(r);
        Lobe t;
        t.type = LobeType::Refraction;
        t.weight = tw * Vec3f(std::sqrt(clamped_base.x), std::sqrt(clamped_base.y), std::sqrt(clamped_base.z)) *
                   (1.0f - average(F));
        t.refraction.alpha = alpha;
        t.refraction.eta = eta;
        sp.add(t);
        w *= 1.0f - transmission;
    }

    // Specular, with the IOR adjusted by Specular IOR Level.
    float eta = ior;
    float f0 = F0_from_ior(eta);
    if (specular_ior_level != 0.5f) {
        f0 *= 2.0f * specular_ior_level;
        eta = ior_from_F0(f0);
        if (ior < 1.0f) eta = 1.0f / eta;
    }
    if (eta != 1.0f) {
        Lobe l = reflection_v2(w, alpha, FresnelV2::Schlick);
        l.reflection.ior = eta;
        l.reflection.f0 = saturate(Vec3f(f0) * specular_tint);
        const Vec3f est = mix_white(l.reflection.f0, gen_schlick_ior_s(alpha, mu, eta));
        const float F0r = F0_from_ior(eta);
        const float s = saturate(F0r < 1.0f ? (fresnel_dielectric_Fss(eta) - F0r) / (1.0f - F0r) : 0.0f);
        finish(l, est, ms, mu, mix_white(l.reflection.f0, s));
        sp.add(l);
        if (sp.keeps(LobeType::Reflection)) w = closure_layering_weight(l.weight * est, w);  // as the coat's
    }

    // Subsurface (approximated by Lambert of the base colour) and diffuse.
    if (subsurface > kCutoff) {
        Lobe d;
        d.weight = clamped_base * subsurface * w;
        sp.add(d);
    }
    Lobe d;
    d.weight = base * (1.0f - subsurface) * w;
    sp.add(d);
}

}  // namespace stbvh::render
