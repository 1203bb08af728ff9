// Cycles' Light Paths regularisation (light_paths.h): Filter Glossy's blur, the caustics switches and the
// light threshold, on their own and in the path tracer (closed furnaces with known answers).
#include <gtest/gtest.h>

#include <cmath>

#include "stbvh/render/light_paths.h"
#include "stbvh/render/renderer.h"

using namespace stbvh;
using namespace stbvh::render;

namespace {

/// Every triangle tested (Möller–Trumbore) on the vertices interpolated to the ray time.
class BruteTriangles final : public Accel {
   public:
    explicit BruteTriangles(std::shared_ptr<const Scene> s) : Accel(std::move(s)) {}
    bool intersect(const Ray& ray, Hit& hit) const override {
        bool any = false;
        float best = ray.tfar;
        for (uint32_t g = 0; g < scene_->geometries.size(); ++g) {
            const MotionGeometry& geom = scene_->geometries[g];
            if (!geom.alive(ray.time)) continue;
            const SegmentLookup seg = geom.segment_at(ray.time);
            for (uint32_t p = 0; p < geom.num_prims; ++p) {
                const Vec3f a = geom.position_at(seg, geom.vertex(p, 0)), b = geom.position_at(seg, geom.vertex(p, 1)),
                            c = geom.position_at(seg, geom.vertex(p, 2));
                const Vec3f e1 = b - a, e2 = c - a, pv = cross(ray.dir, e2);
                const float det = dot(e1, pv);
                if (std::fabs(det) < 1e-12f) continue;
                const float inv = 1.0f / det;
                const Vec3f tv = ray.org - a;
                const float u = dot(tv, pv) * inv;
                if (u < 0.0f || u > 1.0f) continue;
                const Vec3f qv = cross(tv, e1);
                const float v = dot(ray.dir, qv) * inv;
                if (v < 0.0f || u + v > 1.0f) continue;
                const float t = dot(e2, qv) * inv;
                if (t > ray.tnear && t < best) {
                    best = t;
                    any = true;
                    hit.t = t; hit.u = u; hit.v = v; hit.geom_id = g; hit.prim_id = p; hit.Ng = cross(e1, e2);
                }
            }
        }
        return any;
    }
    bool occluded(const Ray& ray) const override {
        Hit h;
        return intersect(ray, h);
    }
};

MotionGeometry quad(Vec3f c, Vec3f u, Vec3f v, uint32_t material) {
    MotionGeometry g;
    g.steps = 1; g.num_vertices = 4; g.num_prims = 2;
    g.positions = {c - u - v, c + u - v, c + u + v, c - u + v};
    g.indices = {0, 1, 2, 0, 2, 3};
    g.material_ids = {material, material};
    g.finalize();
    return g;
}

/// Closed cube [-1, 1]^3 seen from inside.
std::shared_ptr<Scene> closed_box() {
    auto s = std::make_shared<Scene>();
    for (int a = 0; a < 3; ++a)
        for (int sign : {-1, 1}) {
            Vec3f c(0.0f), u(0.0f), v(0.0f);
            c[a] = float(sign);
            u[(a + 1) % 3] = 1.0f;
            v[(a + 2) % 3] = 1.0f;
            s->geometries.push_back(quad(c, u, v, 0));
        }
    return s;
}

Camera inside_camera(int w, int h) {
    CameraParams p;
    p.width = w; p.height = h; p.clip_start = 0.01f;
    return Camera(p, {Affine{}});
}

double mean_rgb(const RenderImages& img) {
    double m = 0.0;
    for (size_t i = 0; i < img.combined.size(); i += 4) m += img.combined[i] + img.combined[i + 1] + img.combined[i + 2];
    return m / (3.0 * img.combined.size() / 4);
}


/// Lambert `d` + a sharp mirror Glossy `g` (optionally Cycles 3.x's Sharp distribution) + emission 1.
MaterialTable diffuse_mirror(float d, float g, bool sharp = false) {
    Material m;
    m.emission = Vec3f(1.0f);
    ClosureDesc diffuse;
    diffuse.kind = ClosureKind::Diffuse;
    diffuse.color = Vec3f(d);
    ClosureDesc glossy;
    glossy.kind = ClosureKind::Glossy;
    glossy.color = Vec3f(g);
    glossy.roughness = 0.0f;
    glossy.sharp = sharp;
    ClosureDesc emit;
    emit.kind = ClosureKind::Emission;
    emit.color = Vec3f(1.0f);
    m.closures = {diffuse, glossy, emit};
    MaterialTable t;
    t.materials.push_back(m);
    return t;
}

double furnace(const MaterialTable& mats, const IntegratorSettings& is, int samples = 256) {
    auto accel = std::make_shared<BruteTriangles>(closed_box());
    RenderSettings s;
    s.samples = samples;
    s.integrator = is;
    s.integrator.max_bounces = 64;   // 0.8^64: nothing left
    s.integrator.rr_min_bounce = 3;  // unbiased roulette keeps the long paths cheap
    Renderer r(accel, inside_camera(8, 8), mats, {}, s);
    r.render_all();
    return mean_rgb(r.resolve(false));
}

}  // namespace

TEST(LightPaths, FilterGlossyBlurRoughness) {
    EXPECT_EQ(filter_glossy_alpha(0.0f, 0.1f), 0.0f);                 // off
    EXPECT_EQ(filter_glossy_alpha(1.0f, std::numeric_limits<float>::max()), 0.0f);  // camera ray
    EXPECT_EQ(filter_glossy_alpha(1.0f, 1.0f), 0.0f);                 // pdf / filter_glossy >= 1: no blur
    EXPECT_FLOAT_EQ(filter_glossy_alpha(1.0f, 1.0f / float(M_PI)), 0.5f * std::sqrt(1.0f - 1.0f / float(M_PI)));
    EXPECT_FLOAT_EQ(filter_glossy_alpha(2.0f, 1.0f), 0.5f * std::sqrt(0.5f));  // Cycles: (1 / 2) x 1
    EXPECT_EQ(filter_glossy_alpha(1.0f, kSingularPdf * 0.04f), 0.0f);  // after a mirror bounce

    ShadedPoint sp;
    Lobe diffuse, mirror, rough, sharp, refr;
    mirror.type = rough.type = sharp.type = LobeType::Reflection;
    mirror.reflection.alpha = 0.0f;
    rough.reflection.alpha = 0.6f;
    sharp.reflection.alpha = 0.0f;
    sharp.sharp = true;
    refr.type = LobeType::Refraction;
    refr.refraction.alpha = 0.0f;
    for (const Lobe* l : {&diffuse, &mirror, &rough, &sharp, &refr}) sp.add(*l);
    ASSERT_EQ(sp.count, 5);
    EXPECT_TRUE(sp.lobes[1].delta());
    blur_lobes(sp, 0.3f);
    EXPECT_FLOAT_EQ(sp.lobes[1].reflection.alpha, 0.3f);
    EXPECT_FALSE(sp.lobes[1].delta());  // a blurred mirror is a rough lobe (evaluated, light sampled)
    EXPECT_FLOAT_EQ(sp.lobes[2].reflection.alpha, 0.6f);  // already rougher
    EXPECT_FLOAT_EQ(sp.lobes[3].reflection.alpha, 0.0f);  // 3.x Sharp: left alone
    EXPECT_FLOAT_EQ(sp.lobes[4].refraction.alpha, 0.3f);
}

TEST(LightPaths, CausticsSwitchesDropLobes) {
    Material m = diffuse_mirror(0.5f, 0.3f).materials[0];
    ClosureDesc glass;
    glass.kind = ClosureKind::Glass;
    glass.roughness = 0.2f;
    m.closures.push_back(glass);
    const ShadedPoint all = shade(m, 1.0f, false);
    const ShadedPoint no_refl = shade(m, 1.0f, false, true, false);
    const ShadedPoint no_refr = shade(m, 1.0f, false, false, true);
    auto count = [](const ShadedPoint& sp, LobeType t) {
        int n = 0;
        for (int i = 0; i < sp.count; ++i) n += sp.lobes[size_t(i)].type == t;
        return n;
    };
    EXPECT_EQ(count(all, LobeType::Reflection), 2);
    EXPECT_EQ(count(all, LobeType::Refraction), 1);
    EXPECT_EQ(count(no_refl, LobeType::Reflection), 0);
    EXPECT_EQ(count(no_refl, LobeType::Refraction), 1);
    EXPECT_EQ(count(no_refr, LobeType::Reflection), 2);
    EXPECT_EQ(count(no_refr, LobeType::Refraction), 0);
    EXPECT_EQ(count(no_refl, LobeType::Lambert), 1);
}

TEST(LightPaths, ReflectiveCausticsSwitchInAFurnace) {
    // Closed box, emission 1, Lambert 0.5 + mirror 0.3. Caustics on: L = 1 / (1 - 0.8) = 5. Reflective off:
    // after a diffuse bounce the mirror is gone, L_A = 1 / (1 - 0.5) = 2 there, and the camera's surface keeps
    // it: L = (1 + 0.5 L_A) / (1 - 0.3) = 2 / 0.7. Refractive off changes nothing (no refraction).
    IntegratorSettings is;
    EXPECT_NEAR(furnace(diffuse_mirror(0.5f, 0.3f), is), 5.0, 0.05);
    is.caustics_reflective = false;
    EXPECT_NEAR(furnace(diffuse_mirror(0.5f, 0.3f), is), 2.0 / 0.7, 0.03);
    is.caustics_reflective = true;
    is.caustics_refractive = false;
    EXPECT_NEAR(furnace(diffuse_mirror(0.5f, 0.3f), is), 5.0, 0.05);
}

TEST(LightPaths, FilterGlossyBlursMirrorsAfterDiffuseOnly) {
    // Blurred (single-scattering GGX) mirrors lose energy: the furnace goes below 5; a Sharp (3.x) mirror and
    // Filter Glossy 0 keep the exact 5; a mirror-only box never blurs (mirror bounces keep min_ray_pdf high).
    IntegratorSettings is;
    is.filter_glossy = 1.0f;
    EXPECT_LT(furnace(diffuse_mirror(0.5f, 0.3f), is), 4.9);
    EXPECT_NEAR(furnace(diffuse_mirror(0.5f, 0.3f, true), is), 5.0, 0.05);
    EXPECT_NEAR(furnace(diffuse_mirror(0.0f, 0.5f), is), 2.0, 0.02);  // 1 / (1 - 0.5), no diffuse bounce
    is.filter_glossy = 0.0f;
    EXPECT_NEAR(furnace(diffuse_mirror(0.5f, 0.3f), is), 5.0, 0.05);
}

TEST(LightPaths, LightThresholdIsUnbiasedAndSavesShadowRays) {
    // A point light over a white plane (E / pi = 0.62 per sample): a threshold of 1 keeps each light sample
    // with probability ~0.62 and divides by it.
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(quad({0, 0, 0}, {10, 0, 0}, {0, 10, 0}, 0));
    auto accel = std::make_shared<BruteTriangles>(scene);
    MaterialTable mats;
    mats.materials.push_back({Vec3f(1.0f), Vec3f(0.0f)});
    Light l;
    l.type = LightType::Point; l.strength = Vec3f(100.0f); l.radius = 0.25f; l.position = {0, 0, 2};
    CameraParams p;
    p.type = CameraType::Orthographic; p.width = 4; p.height = 4; p.ortho_scale = 0.04f;
    Affine cam;
    cam.m[2][3] = 5.0f;
    auto run = [&](float threshold, uint64_t& rays) {
        RenderSettings s;
        s.samples = 1024; s.filter = FilterType::Box; s.integrator.max_bounces = 0;
        s.integrator.light_threshold = threshold;
        Renderer r(accel, Camera(p, {cam}), mats, {l}, s);
        r.render_all();
        rays = r.rays_traced();
        return mean_rgb(r.resolve(false));
    };
    uint64_t rays_off = 0, rays_on = 0;
    const double E = 100.0 / (4 * M_PI * (4.0 + 0.0625)) / M_PI;
    EXPECT_NEAR(run(0.0f, rays_off), E, 0.01 * E);
    EXPECT_NEAR(run(1.0f, rays_on), E, 0.04 * E);  // the roulette's noise: sqrt(0.38 / 0.62 / 16384) ~ 0.6%
    // Every sample traces its camera ray and one BSDF ray (which escapes); the rest are shadow rays.
    const double shadow_off = double(rays_off) - 2.0 * 16 * 1024, shadow_on = double(rays_on) - 2.0 * 16 * 1024;
    EXPECT_NEAR(shadow_on / shadow_off, E, 0.05);  // ~E of the shadow rays are traced
}
