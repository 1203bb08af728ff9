// Cycles 3.4 Principled BSDF v1 -> lobes (svm_node_closure_bsdf, CLOSURE_BSDF_PRINCIPLED_ID).
#include "stbvh/render/principled.h"

#include <algorithm>

namespace stbvh::render {

namespace {
inline float saturate(float x) { return std::clamp(x, 0.0f, 1.0f); }
constexpr float kCutoff = 1e-5f;
}  // namespace

void add_principled(const ClosureParams& c, float cos_no, bool backfacing, ShadedPoint& sp) {
    Vec3f w = c.weight;
    // Alpha: Mix(alpha, Transparent, Principled + Emission).
    const float alpha = saturate(c.alpha);
    if (alpha < 1.0f) {
        Lobe t;
        t.type = LobeType::Transparent;
        t.weight = w * (1.0f - alpha);
        sp.add(t);
        w *= alpha;
    }
    sp.emission += w * c.emission * c.strength;

    const Vec3f base = max(c.color, Vec3f(0.0f));
    const float metallic = saturate(c.metallic), transmission = saturate(c.transmission);
    const float specular = std::max(c.specular, 0.0f), roughness = saturate(c.roughness);
    const float diffuse_weight = (1.0f - metallic) * (1.0f - transmission);
    const float final_transmission = transmission * (1.0f - metallic);
    const float specular_weight = 1.0f - final_transmission;
    const float lum = rgb_luminance(base);
    const Vec3f tint = lum > 0.0f ? base / lum : Vec3f(1.0f);  // hue and saturation of the base colour

    if (diffuse_weight > kCutoff) {
        Lobe d;
        d.type = LobeType::PrincipledDiffuse;
        d.diffuse.roughness = roughness;
        const Vec3f col = c.subsurface > kCutoff ? lerp(base, max(c.subsurface_color, Vec3f(0.0f)), saturate(c.subsurface)) : base;
        d.weight = w * col * diffuse_weight;
        sp.add(d);
        if (c.sheen > kCutoff) {
            Lobe s;
            s.type = LobeType::Sheen;
            s.weight = w * (Vec3f(1.0f - c.sheen_tint) + tint * c.sheen_tint) * (c.sheen * diffuse_weight);
            sp.add(s);
        }
    }
    if (specular_weight > kCutoff && (specular > kCutoff || metallic > kCutoff)) {
        Lobe s;
        s.type = LobeType::Reflection;
        s.weight = w * specular_weight;
        s.reflection.alpha = roughness * roughness;
        s.reflection.principled = true;
        s.reflection.ior = 2.0f / (1.0f - std::sqrt(std::min(0.08f * specular, 0.999f))) - 1.0f;
        const Vec3f tmp = Vec3f(1.0f - c.specular_tint) + tint * c.specular_tint;
        s.reflection.cspec0 = tmp * (specular * 0.08f) * (1.0f - metallic) + base * metallic;
        s.sample_weight = average(s.weight) * average(s.reflection.fresnel(cos_no));
        sp.add(s);
    }
    if (final_transmission > kCutoff) {
        const Vec3f glass = w * final_transmission;
        const float ior = std::max(c.ior, 1e-5f);
        const float eta = backfacing ? 1.0f / ior : ior;
        const float F = fresnel_dielectric_cos(cos_no, eta);
        Lobe r;
        r.type = LobeType::Reflection;
        r.weight = glass * F;
        r.reflection.alpha = roughness * roughness;
        r.reflection.principled = true;
        r.reflection.ior = eta;
        r.reflection.cspec0 = base * c.specular_tint + Vec3f(1.0f - c.specular_tint);
        r.sample_weight = average(r.weight) * average(r.reflection.fresnel(cos_no));
        sp.add(r);
        Lobe t;
        t.type = LobeType::Refraction;
        t.weight = base * glass * (1.0f - F);
        const float tr = 1.0f - (1.0f - roughness) * (1.0f - saturate(c.transmission_roughness));
        t.refraction.alpha = tr * tr;
        t.refraction.eta = eta;
        sp.add(t);
    }
    if (c.clearcoat > kCutoff) {
        Lobe cc;
        cc.type = LobeType::Reflection;
        cc.weight = w * (0.25f * c.clearcoat);
        const float cr = saturate(c.clearcoat_roughness);
        cc.reflection.alpha = cr * cr;
        cc.reflection.principled = true;
        cc.reflection.ior = 1.5f;
        cc.reflection.cspec0 = Vec3f(0.04f);
        cc.sample_weight = average(cc.weight) * average(cc.reflection.fresnel(cos_no));
        sp.add(cc);
    }
}

}  // namespace stbvh::render
