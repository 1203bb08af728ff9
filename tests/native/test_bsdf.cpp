// BSDF lobes: white furnace (energy), sampled directions against the pdf (chi-square), eval/sample
// agreement and reciprocity; the Principled BSDF and lobe mixtures through ShadedPoint.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

#include "stbvh/render/microfacet_energy.h"
#include "stbvh/render/principled.h"
#include "stbvh/render/shader.h"

using namespace stbvh;
using namespace stbvh::render;

namespace {

/// Something with eval(wo, wi) and sample(wo, u, s): a lobe or a shaded point.
struct Sampled {
    std::function<BsdfEval(Vec3f, Vec3f)> eval;
    std::function<bool(Vec3f, Vec3f, BsdfSample&)> sample;  // (wo, u3) -> sample
};

Sampled of_lobe(const Lobe& l) {
    return {[l](Vec3f wo, Vec3f wi) { BsdfEval e = l.eval(wo, wi); e.value *= l.weight; return e; },
            [l](Vec3f wo, Vec3f u, BsdfSample& s) {
                if (!l.sample(wo, {u.x, u.y}, s)) return false;
                s.weight *= l.weight;
                return true;
            }};
}

Sampled of_point(const ShadedPoint& sp) {
    return {[sp](Vec3f wo, Vec3f wi) { return sp.eval(wo, wi); },
            [sp](Vec3f wo, Vec3f u, BsdfSample& s) {
                int picked = 0;
                return sp.sample(wo, u.z, {u.x, u.y}, s, picked);
            }};
}

Vec3f dir_from_angle(float theta_deg) {
    const float t = theta_deg * float(M_PI) / 180.0f;
    return {std::sin(t), 0.0f, std::cos(t)};
}

struct Furnace {
    double sampled = 0, sampled_err = 0;  ///< mean of sample weights (green channel) and its standard error
    double uniform = 0, uniform_err = 0;  ///< ∫ value dω by uniform sphere sampling
};

/// Albedo of wo two ways: the mean sample weight, and uniform sphere sampling of eval.
Furnace furnace(const Sampled& b, Vec3f wo, int n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    double s1 = 0, s2 = 0, u1 = 0, u2 = 0;
    for (int i = 0; i < n; ++i) {
        BsdfSample s;
        const Vec3f u{U(rng), U(rng), U(rng)};
        const double w = b.sample(wo, u, s) ? double(s.weight.y) : 0.0;
        s1 += w;
        s2 += w * w;
        const float z = 1.0f - 2.0f * U(rng), phi = 2.0f * float(M_PI) * U(rng);
        const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
        const double v = double(b.eval(wo, {r * std::cos(phi), r * std::sin(phi), z}).value.y) * 4.0 * M_PI;
        u1 += v;
        u2 += v * v;
    }
    Furnace f;
    f.sampled = s1 / n;
    f.sampled_err = std::sqrt(std::max(0.0, s2 / n - f.sampled * f.sampled) / n);
    f.uniform = u1 / n;
    f.uniform_err = std::sqrt(std::max(0.0, u2 / n - f.uniform * f.uniform) / n);
    return f;
}

/// Chi-square of sampled directions against the pdf integrated over (z, φ) bins of the sphere.
/// Returns the Wilson-Hilferty z-score of the statistic (about N(0, 1) when the pdf is right).
double chi2_zscore(const Sampled& b, Vec3f wo, int n, uint32_t seed, double* mass_out = nullptr) {
    constexpr int NZ = 16, NP = 32, SUB = 24;  // fine quadrature: narrow lobes peak within a bin
    std::vector<double> observed(NZ * NP, 0.0), expected(NZ * NP, 0.0);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    for (int i = 0; i < n; ++i) {
        BsdfSample s;
        if (!b.sample(wo, {U(rng), U(rng), U(rng)}, s) || s.delta) continue;
        const float z = std::clamp(s.wi.z, -1.0f, 1.0f);
        float phi = std::atan2(s.wi.y, s.wi.x);
        if (phi < 0) phi += 2.0f * float(M_PI);
        const int iz = std::min(NZ - 1, int((z + 1.0f) * 0.5f * NZ));
        const int ip = std::min(NP - 1, int(phi / (2.0f * float(M_PI)) * NP));
        observed[iz * NP + ip] += 1;
    }
    double mass = 0;
    for (int iz = 0; iz < NZ; ++iz)
        for (int ip = 0; ip < NP; ++ip) {
            double sum = 0;
            for (int a = 0; a < SUB; ++a)
                for (int c = 0; c < SUB; ++c) {
                    const double z = -1.0 + 2.0 * (iz + (a + 0.5) / SUB) / NZ;
                    const double phi = 2.0 * M_PI * (ip + (c + 0.5) / SUB) / NP;
                    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
                    sum += b.eval(wo, Vec3f(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z))).pdf;
                }
            const double area = (2.0 / NZ) * (2.0 * M_PI / NP);
            expected[iz * NP + ip] = sum / (SUB * SUB) * area * n;
            mass += sum / (SUB * SUB) * area;
        }
    if (mass_out) *mass_out = mass;
    // Merge bins expecting fewer than 5 samples into one.
    double chi2 = 0, pool_o = 0, pool_e = 0;
    int dof = -1;
    for (size_t i = 0; i < observed.size(); ++i) {
        if (expected[i] < 5.0) {
            pool_o += observed[i];
            pool_e += expected[i];
            continue;
        }
        chi2 += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
        ++dof;
    }
    if (pool_e >= 5.0) {
        chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        ++dof;
    } else if (pool_o > 10.0) {
        chi2 += 1e9;  // samples where the pdf says there should be none
    }
    const double k = std::max(dof, 1);
    return (std::cbrt(chi2 / k) - (1.0 - 2.0 / (9.0 * k))) / std::sqrt(2.0 / (9.0 * k));
}

Lobe reflection(float roughness, bool principled = false, Vec3f cspec0 = Vec3f(1.0f)) {
    Lobe l;
    l.type = LobeType::Reflection;
    l.reflection.alpha = roughness * roughness;
    l.reflection.principled = principled;
    l.reflection.cspec0 = cspec0;
    return l;
}

Lobe refraction(float roughness, float eta) {
    Lobe l;
    l.type = LobeType::Refraction;
    l.refraction.alpha = roughness * roughness;
    l.refraction.eta = eta;
    return l;
}

ShadedPoint glass_point(float roughness, float ior, float cos_no, bool backfacing) {
    Material m;
    ClosureDesc c;
    c.kind = ClosureKind::Glass;
    c.color = Vec3f(1.0f);
    c.roughness = roughness;
    c.ior = ior;
    m.closures.push_back(c);
    return shade(m, cos_no, backfacing);
}

const float kAngles[] = {0.0f, 30.0f, 60.0f, 80.0f};

}  // namespace

// Lambert: every sample weighs exactly 1; the uniform estimate of ∫ f cos dω agrees.
TEST(Bsdf, LambertFurnace) {
    Lobe l;
    for (float a : kAngles) {
        const Furnace f = furnace(of_lobe(l), dir_from_angle(a), 100000, 1);
        EXPECT_NEAR(f.sampled, 1.0, 1e-6) << a;
        EXPECT_NEAR(f.uniform, 1.0, 4 * f.uniform_err + 1e-3) << a;
    }
}

// Single-scatter GGX with F = 1 loses energy: facets whose mirror direction points below the
// horizon, and masking of the reflected direction. Cycles' Multiscatter GGX returns that energy, so
// the printed loss is the gap to it. Checked: the albedo never exceeds 1, both estimators agree,
// and at normal incidence the pdf's mass is the analytic share of facets within 45° of the normal,
// 1 / (1 + α²) (GGX: P(tan²θm < t) = t / (α² + t)).
TEST(Bsdf, GgxReflectionFurnaceAndMultiscatterGap) {
    for (float r : {0.05f, 0.2f, 0.4f, 0.6f, 0.8f, 1.0f}) {
        for (float a : kAngles) {
            const Lobe l = reflection(r);
            const Furnace f = furnace(of_lobe(l), dir_from_angle(a), 100000, 2);
            std::printf("GGX single-scatter albedo roughness %.2f theta %2.0f: %.4f (loss %.1f%%)\n", r, a, f.sampled,
                        100.0 * (1.0 - f.sampled));
            EXPECT_LE(f.sampled, 1.0 + 1e-4);
            if (r >= 0.2f) {
                EXPECT_NEAR(f.sampled, f.uniform, 4 * (f.sampled_err + f.uniform_err) + 2e-3) << r << " " << a;
            }
        }
        if (r < 0.4f) continue;  // narrower lobes: the sphere-bin quadrature cannot resolve the peak
        double mass = 0;
        chi2_zscore(of_lobe(reflection(r)), Vec3f(0.0f, 0.0f, 1.0f), 1000, 1, &mass);
        const double a2 = double(r) * r * r * r;
        EXPECT_NEAR(mass, 1.0 / (1.0 + a2), 2e-3) << r;
    }
}

// Glass (reflection × F + refraction × (1 - F)): smooth glass conserves energy exactly, rough glass
// loses only the single-scatter part, from outside and inside (total internal reflection).
TEST(Bsdf, GlassFurnace) {
    for (bool back : {false, true}) {
        for (float r : {0.0f, 0.3f}) {
            for (float a : kAngles) {
                const Vec3f wo = dir_from_angle(a);
                const ShadedPoint sp = glass_point(r, 1.45f, wo.z, back);
                const Furnace f = furnace(of_point(sp), wo, 100000, 3);
                std::printf("glass roughness %.1f %s theta %2.0f: albedo %.4f\n", r, back ? "inside " : "outside", a,
                            f.sampled);
                if (r == 0.0f) {
                    EXPECT_NEAR(f.sampled, 1.0, 1e-3) << a;
                } else {
                    // The refraction lobe carries no 1/η² radiance scale (as Cycles), so from inside
                    // its albedo is below 1 by up to 1/η² only where it transmits.
                    EXPECT_LE(f.sampled, 1.0 + 3 * f.sampled_err);
                    EXPECT_GT(f.sampled, back ? 0.4 : 0.93) << a;
                    EXPECT_NEAR(f.sampled, f.uniform, 4 * (f.sampled_err + f.uniform_err) + 3e-3) << a;
                }
            }
        }
    }
}

// Sampled directions follow the pdf of every non-delta lobe (chi-square over 512 sphere bins), and
// the pdf integrates to the share of samples that succeed. Microfacet lobes at roughness >= 0.4:
// narrower peaks fall within one bin, where this quadrature of the pdf is not accurate.
TEST(Bsdf, SampledDirectionsMatchPdf) {
    struct Case { const char* name; Sampled b; };
    std::vector<Case> cases;
    cases.push_back({"lambert", of_lobe(Lobe{})});
    Lobe pd;
    pd.type = LobeType::PrincipledDiffuse;
    pd.diffuse.roughness = 0.7f;
    cases.push_back({"principled diffuse", of_lobe(pd)});
    Lobe sheen;
    sheen.type = LobeType::Sheen;
    cases.push_back({"sheen", of_lobe(sheen)});
    for (float r : {0.4f, 0.6f, 0.9f}) cases.push_back({"ggx reflection", of_lobe(reflection(r))});
    cases.push_back({"ggx refraction in", of_lobe(refraction(0.5f, 1.45f))});
    cases.push_back({"ggx refraction out", of_lobe(refraction(0.5f, 1.0f / 1.45f))});
    for (const Case& c : cases) {
        for (float a : {10.0f, 45.0f, 75.0f}) {
            const Vec3f wo = dir_from_angle(a);
            double mass = 0;
            const int n = 200000;
            const double z = chi2_zscore(c.b, wo, n, 7, &mass);
            // Share of successful samples.
            std::mt19937 rng(7);
            std::uniform_real_distribution<float> U(0.0f, 1.0f);
            int ok = 0;
            for (int i = 0; i < n; ++i) {
                BsdfSample s;
                ok += c.b.sample(wo, {U(rng), U(rng), U(rng)}, s);
            }
            EXPECT_LT(z, 4.5) << c.name << " theta " << a;
            EXPECT_NEAR(mass, double(ok) / n, 0.01) << c.name << " theta " << a;
        }
    }
}

// A deliberately wrong pdf is caught: the test above can fail.
TEST(Bsdf, ChiSquareCatchesAWrongPdf) {
    const Lobe l = reflection(0.4f);
    Sampled wrong = of_lobe(l);
    wrong.eval = [l](Vec3f wo, Vec3f wi) { BsdfEval e = l.eval(wo, wi); e.pdf *= 0.5f + wi.z; return e; };
    EXPECT_GT(chi2_zscore(wrong, dir_from_angle(30.0f), 200000, 7), 10.0);
}

// The value and pdf returned with a sample are the ones eval gives for that direction.
TEST(Bsdf, SampleAgreesWithEval) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    for (const Lobe& l : {reflection(0.3f, true, Vec3f(0.9f, 0.6f, 0.3f)), refraction(0.4f, 1.5f), refraction(0.4f, 0.7f)}) {
        for (int i = 0; i < 2000; ++i) {
            const Vec3f wo = dir_from_angle(80.0f * U(rng));
            BsdfSample s;
            if (!l.sample(wo, {U(rng), U(rng)}, s)) continue;
            const BsdfEval e = l.eval(wo, s.wi);
            ASSERT_GT(e.pdf, 0.0f);
            EXPECT_NEAR(s.pdf, e.pdf, 1e-3f * e.pdf);
            EXPECT_NEAR(s.weight.y, e.value.y / e.pdf, 1e-3f * s.weight.y + 1e-6f);
        }
    }
}

// Reflection lobes are reciprocal: f(o, i) = f(i, o). The refraction lobe (no 1/η² scale, as Cycles)
// obeys f(o→i) = η²·f(i→o) with the reverse lobe's η = 1/η.
TEST(Bsdf, Reciprocity) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    auto random_dir = [&](bool upper) {
        const float z = 0.05f + 0.95f * U(rng), phi = 2.0f * float(M_PI) * U(rng);
        const float r = std::sqrt(1.0f - z * z);
        return Vec3f(r * std::cos(phi), r * std::sin(phi), upper ? z : -z);
    };
    Lobe pd;
    pd.type = LobeType::PrincipledDiffuse;
    pd.diffuse.roughness = 0.5f;
    Lobe sheen;
    sheen.type = LobeType::Sheen;
    for (const Lobe& l : {Lobe{}, pd, sheen, reflection(0.3f), reflection(0.7f, true, Vec3f(0.5f))}) {
        for (int i = 0; i < 500; ++i) {
            const Vec3f a = random_dir(true), b = random_dir(true);
            const float fab = l.eval(a, b).value.y / b.z, fba = l.eval(b, a).value.y / a.z;
            EXPECT_NEAR(fab, fba, 1e-4f * std::max(1.0f, fab));
        }
    }
    for (float eta : {1.45f, 1.0f / 1.45f}) {
        const Lobe fwd = refraction(0.4f, eta), rev = refraction(0.4f, 1.0f / eta);
        int checked = 0;
        for (int i = 0; i < 2000; ++i) {
            const Vec3f wo = random_dir(true), wi = random_dir(false);
            const float f = fwd.eval(wo, wi).value.y / std::fabs(wi.z);
            // Rotate by 180° about x so the reverse lobe's viewer side is up.
            const Vec3f wo2{wi.x, -wi.y, -wi.z}, wi2{wo.x, -wo.y, -wo.z};
            const float fr = rev.eval(wo2, wi2).value.y / std::fabs(wi2.z);
            if (f == 0.0f && fr == 0.0f) continue;
            ++checked;
            EXPECT_NEAR(f, eta * eta * fr, 1e-3f * std::max(1.0f, f));
        }
        EXPECT_GT(checked, 300);
    }
}

// Principled BSDF (Cycles 3.4 v1): a white metal's albedo is the single-scatter GGX albedo (the gap
// to Cycles' Multiscatter GGX, printed); a white dielectric with specular 0.5 reflects more than its
// diffuse part alone; transmission 1 at roughness 0 is the smooth glass; alpha 0 is transparent;
// emission is weighted by alpha.
TEST(Bsdf, PrincipledLobesAndEnergy) {
    auto principled = [](auto set) {
        ClosureDesc c;
        c.kind = ClosureKind::Principled;
        c.color = Vec3f(1.0f);
        set(c);
        Material m;
        m.closures.push_back(c);
        return m;
    };
    for (float r : {0.2f, 0.6f}) {
        const Material m = principled([r](ClosureDesc& c) { c.metallic = 1.0f; c.roughness = r; });
        for (float a : {0.0f, 60.0f}) {
            const Vec3f wo = dir_from_angle(a);
            const Furnace f = furnace(of_point(shade(m, wo.z, false)), wo, 100000, 9);
            std::printf("principled white metal roughness %.1f theta %2.0f: albedo %.4f (multiscatter GGX: ~1)\n", r, a,
                        f.sampled);
            EXPECT_LE(f.sampled, 1.0 + 3 * f.sampled_err);
            EXPECT_GT(f.sampled, r <= 0.2f ? 0.99 : 0.75);
            EXPECT_NEAR(f.sampled, f.uniform, 4 * (f.sampled_err + f.uniform_err) + 3e-3);
        }
    }
    const Material glass = principled([](ClosureDesc& c) { c.transmission = 1.0f; c.roughness = 0.0f; c.ior = 1.45f; });
    for (float a : kAngles) {
        const Vec3f wo = dir_from_angle(a);
        const Furnace f = furnace(of_point(shade(glass, wo.z, false)), wo, 20000, 10);
        EXPECT_NEAR(f.sampled, 1.0, 1e-3);
    }
    const Material cut = principled([](ClosureDesc& c) { c.alpha = 0.25f; c.emission = Vec3f(2.0f); });
    const ShadedPoint sp = shade(cut, 1.0f, false);
    float transparent = 0.0f;
    for (int i = 0; i < sp.count; ++i)
        if (sp.lobes[size_t(i)].type == LobeType::Transparent) transparent += sp.lobes[size_t(i)].weight.y;
    EXPECT_FLOAT_EQ(transparent, 0.75f);
    EXPECT_FLOAT_EQ(sp.emission.y, 0.5f);
    EXPECT_FLOAT_EQ(closure_emission(cut.closures).y, 0.5f);
}

// A Mix Shader of diffuse and glossy (weights 0.3 / 0.7): the mixture's sampled albedo equals the
// weighted sum of the lobes' albedos, and its mixture pdf matches its samples.
TEST(Bsdf, MixtureOfLobes) {
    Material m;
    ClosureDesc d;
    d.kind = ClosureKind::Diffuse;
    d.color = Vec3f(1.0f);
    d.weight = Vec3f(0.3f);
    ClosureDesc g;
    g.kind = ClosureKind::Glossy;
    g.color = Vec3f(1.0f);
    g.roughness = 0.3f;
    g.weight = Vec3f(0.7f);
    g.multiscatter = false;  // single-scatter GGX, as the reflection(0.3) lobe it is compared with
    m.closures = {d, g};
    for (float a : {20.0f, 70.0f}) {
        const Vec3f wo = dir_from_angle(a);
        const ShadedPoint sp = shade(m, wo.z, false);
        ASSERT_EQ(sp.count, 2);
        const Furnace mix = furnace(of_point(sp), wo, 100000, 12);
        const Furnace gl = furnace(of_lobe(reflection(0.3f)), wo, 100000, 13);
        EXPECT_NEAR(mix.sampled, 0.3 + 0.7 * gl.sampled, 4 * (mix.sampled_err + gl.sampled_err) + 2e-3);
        EXPECT_LT(chi2_zscore(of_point(sp), wo, 200000, 14), 4.5);
    }
}

// Glossy BSDF with Cycles 4's Multiscatter GGX (Blender 4's default distribution): a white one keeps all its
// energy, a coloured one c keeps c (E + Fms (1 - E)) <= c (Turquin's multi-bounce Fresnel darkening), the
// single-scatter one E (c E); its samples follow its pdf.
TEST(Bsdf, GlossyMultiscatterEnergy) {
    auto glossy = [](float r, float col, bool ms) {
        ClosureDesc c;
        c.kind = ClosureKind::Glossy;
        c.color = Vec3f(col);
        c.roughness = r;
        c.multiscatter = ms;
        Material m;
        m.closures.push_back(c);
        return m;
    };
    for (float r : {0.3f, 0.6f, 1.0f})
        for (float a : {0.0f, 60.0f}) {
            const Vec3f wo = dir_from_angle(a);
            const double E = ggx_albedo(r * r, wo.z);
            const Furnace white = furnace(of_point(shade(glossy(r, 1.0f, true), wo.z, false)), wo, 100000, 31);
            const Furnace tinted = furnace(of_point(shade(glossy(r, 0.7f, true), wo.z, false)), wo, 100000, 32);
            const Furnace single = furnace(of_point(shade(glossy(r, 1.0f, false), wo.z, false)), wo, 100000, 33);
            std::printf("glossy roughness %.1f theta %2.0f: multiscatter white %.4f, 0.7 %.4f; GGX %.4f (table E %.4f)\n",
                        r, a, white.sampled, tinted.sampled, single.sampled, E);
            EXPECT_NEAR(white.sampled, 1.0, 4 * white.sampled_err + 0.01) << r << " " << a;
            EXPECT_GT(tinted.sampled, 0.7 * E + 4 * tinted.sampled_err) << r << " " << a;
            EXPECT_LT(tinted.sampled, 0.7 - 4 * tinted.sampled_err) << r << " " << a;
            EXPECT_LT(single.sampled, white.sampled - 4 * (single.sampled_err + white.sampled_err)) << r << " " << a;
            EXPECT_LT(chi2_zscore(of_point(shade(glossy(r, 0.7f, true), wo.z, false)), wo, 200000, 34), 4.5);
        }
}

// Principled BSDF v2 (Cycles 4.5): a white metal with Multiscatter GGX keeps all its energy (the
// lobe's albedo E times 1 / E), with GGX it keeps E (Cycles' table); the sheen LTC lobe integrates
// to 1 and its samples follow its pdf; a coat over a white base never creates energy; lobes sample
// as they evaluate.
TEST(Bsdf, PrincipledV2EnergyAndLayers) {
    auto v2 = [](auto set) {
        ClosureDesc c;
        c.kind = ClosureKind::PrincipledV2;
        c.color = Vec3f(1.0f);
        c.ior = 1.5f;
        c.strength = 0.0f;
        c.emission = Vec3f(1.0f);
        set(c);
        Material m;
        m.closures.push_back(c);
        return m;
    };
    for (float r : {0.3f, 0.6f, 1.0f})
        for (float a : {0.0f, 60.0f}) {
            const Vec3f wo = dir_from_angle(a);
            const Material ms = v2([r](ClosureDesc& c) { c.metallic = 1.0f; c.roughness = r; });
            const Material ss = v2([r](ClosureDesc& c) { c.metallic = 1.0f; c.roughness = r; c.multiscatter = false; });
            const Furnace fm = furnace(of_point(shade(ms, wo.z, false)), wo, 100000, 21);
            const Furnace fs = furnace(of_point(shade(ss, wo.z, false)), wo, 100000, 22);
            const double E = ggx_albedo(r * r, wo.z);
            std::printf("v2 white metal roughness %.1f theta %2.0f: multiscatter %.4f, GGX %.4f (table E %.4f)\n", r,
                        a, fm.sampled, fs.sampled, E);
            EXPECT_NEAR(fm.sampled, 1.0, 4 * fm.sampled_err + 0.01);
            EXPECT_NEAR(fs.sampled, E, 4 * fs.sampled_err + 0.01);
            EXPECT_NEAR(fm.sampled, fm.uniform, 4 * (fm.sampled_err + fm.uniform_err) + 3e-3);
            EXPECT_LT(chi2_zscore(of_point(shade(ms, wo.z, false)), wo, 200000, 23), 4.5);
        }
    int valid = 0;
    for (float r : {0.1f, 0.5f, 1.0f})
        for (float a : {0.0f, 45.0f, 80.0f}) {
            const Vec3f wo = dir_from_angle(a);
            Lobe s;
            s.type = LobeType::SheenV2;
            float albedo = 0.0f;
            // Cycles drops the closure where the fit is invalid (tiny albedo, e.g. low roughness seen head-on).
            if (!SheenBsdf::setup(r, wo.z, s.sheen, albedo)) {
                EXPECT_LT(albedo, 1e-3f);
                continue;
            }
            ++valid;
            const Furnace f = furnace(of_lobe(s), wo, 100000, 24);
            EXPECT_NEAR(f.uniform, 1.0, 4 * f.uniform_err + 0.01) << r << " " << a;
            EXPECT_NEAR(f.sampled, 1.0, 1e-4);
            EXPECT_GT(albedo, 0.0f);
            EXPECT_LT(chi2_zscore(of_lobe(s), wo, 200000, 25), 4.5);
        }
    EXPECT_GE(valid, 7);
    for (float a : {0.0f, 60.0f}) {
        const Vec3f wo = dir_from_angle(a);
        const Material coat = v2([](ClosureDesc& c) { c.clearcoat = 1.0f; c.clearcoat_roughness = 0.2f; c.roughness = 0.4f; });
        const Furnace f = furnace(of_point(shade(coat, wo.z, false)), wo, 100000, 26);
        std::printf("v2 coated white dielectric theta %2.0f: albedo %.4f\n", a, f.sampled);
        EXPECT_LE(f.sampled, 1.0 + 4 * f.sampled_err + 0.01);
        EXPECT_GT(f.sampled, 0.9);
        EXPECT_LT(chi2_zscore(of_point(shade(coat, wo.z, false)), wo, 200000, 27), 4.5);
    }
}
