// Unit tests of the renderer's parts: sampler, transforms, camera, filter and shutter tables, lights.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "stbvh/render/camera.h"
#include "stbvh/render/film_filter.h"
#include "stbvh/render/light.h"
#include "stbvh/render/sampler.h"
#include "stbvh/render/shutter.h"

using namespace stbvh;
using namespace stbvh::render;

TEST(RenderSampler, PrefixesAreStratified) {
    // Every power-of-two prefix of a (0,2)-sequence puts one point in each elementary interval.
    for (uint32_t pix = 0; pix < 4; ++pix) {
        PixelSampler s(PixelSampler::pixel_hash(pix, 7, 3));
        for (uint32_t dim : {0u, 1u, 5u}) {
            std::set<int> cells;
            for (uint32_t i = 0; i < 16; ++i) {
                Sample2 p = s.get2(i, dim);
                ASSERT_GE(p.x, 0.0f); ASSERT_LT(p.x, 1.0f);
                ASSERT_GE(p.y, 0.0f); ASSERT_LT(p.y, 1.0f);
                cells.insert(int(p.x * 4) * 4 + int(p.y * 4));
            }
            EXPECT_EQ(cells.size(), 16u) << "pixel " << pix << " dim " << dim;
            std::set<int> strips;  // 1 x 16 elementary intervals
            for (uint32_t i = 0; i < 16; ++i) strips.insert(int(s.get2(i, dim).x * 16));
            EXPECT_EQ(strips.size(), 16u);
        }
    }
}

// The fast forms of the bit reversal and of the second Sobol' dimension against their bit-by-bit definitions.
TEST(RenderSampler, TablesMatchTheBitwiseDefinitions) {
    uint32_t x = 0x12345678u;
    for (int k = 0; k < 200000; ++k) {
        x = hash_u32(x + uint32_t(k));
        uint32_t reversed = 0;
        for (int b = 0; b < 32; ++b) reversed |= ((x >> b) & 1u) << (31 - b);
        ASSERT_EQ(reverse_bits(x), reversed) << x;
        ASSERT_EQ(sobol_dim1(x), sobol_dim1_bitwise(x)) << x;
    }
    for (uint32_t v : {0u, 1u, 0x80000000u, 0xffffffffu}) EXPECT_EQ(sobol_dim1(v), sobol_dim1_bitwise(v)) << v;
}

TEST(RenderSampler, DeterministicAndDecorrelated) {
    PixelSampler a(PixelSampler::pixel_hash(3, 4, 1)), b(PixelSampler::pixel_hash(3, 4, 1)),
        c(PixelSampler::pixel_hash(3, 4, 2));
    double mean = 0.0;
    int same_ac = 0;
    for (uint32_t i = 0; i < 256; ++i) {
        EXPECT_EQ(a.get2(i, 2).x, b.get2(i, 2).x);
        EXPECT_EQ(a.get2(i, 2).y, b.get2(i, 2).y);
        same_ac += a.get2(i, 2).x == c.get2(i, 2).x;
        mean += a.get2(i, 3).x;
    }
    EXPECT_LT(same_ac, 4);
    EXPECT_NEAR(mean / 256.0, 0.5, 0.01);
}

static Affine rot_z(float angle, Vec3f t = {}) {
    Affine a;
    const float c = std::cos(angle), s = std::sin(angle);
    a.m[0][0] = c; a.m[0][1] = -s; a.m[1][0] = s; a.m[1][1] = c;
    a.m[0][3] = t.x; a.m[1][3] = t.y; a.m[2][3] = t.z;
    return a;
}

TEST(RenderTransform, DecomposeRoundTrip) {
    Affine a = rot_z(0.7f, {1, 2, 3});
    for (int r = 0; r < 3; ++r) a.m[r][1] *= 2.0f;  // scale y by 2
    const Affine b = DecomposedTransform::from(a).compose();
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) EXPECT_NEAR(a.m[r][c], b.m[r][c], 1e-5f) << r << "," << c;
}

TEST(RenderTransform, SlerpKeepsLengthAndFollowsArc) {
    // Rotating 170 degrees between two steps: the midpoint is a rotation by 85 (not a shrunken lerp).
    const DecomposedTransform a = DecomposedTransform::from(rot_z(0.0f));
    const DecomposedTransform b = DecomposedTransform::from(rot_z(float(M_PI) * 170.0f / 180.0f));
    const Affine m = interpolate(a, b, 0.5f).compose();
    const Vec3f x = m.vector({1, 0, 0});
    EXPECT_NEAR(length(x), 1.0f, 1e-5f);
    EXPECT_NEAR(std::atan2(x.y, x.x), float(M_PI) * 85.0f / 180.0f, 1e-4f);
}

static Affine identity() { return Affine{}; }

TEST(RenderCamera, PerspectiveFrameMatchesBlender) {
    CameraParams p;
    p.width = 64; p.height = 48; p.lens_mm = 50; p.sensor_width = 36;
    Camera cam(p, {identity()});
    // Centre ray looks down -Z.
    Ray r = cam.generate_ray(32.0f, 24.0f, 0.5f);
    EXPECT_NEAR(r.dir.z, -1.0f, 1e-6f);
    // Right edge at x = 0.5 * 36/50 on the z = -1 plane (horizontal fit), top edge at 0.5*48/64*36/50.
    Vec3f e = cam.plane_point(64.0f, 48.0f);
    EXPECT_NEAR(e.x, 0.5f * 36.0f / 50.0f, 1e-6f);
    EXPECT_NEAR(e.y, 0.5f * 0.75f * 36.0f / 50.0f, 1e-6f);
    // Planar clipping: tnear/tfar scale with the ray's obliquity.
    Ray c = cam.generate_ray(64.0f, 48.0f, 0.0f);
    EXPECT_NEAR(c.tnear * -c.dir.z, p.clip_start, 1e-6f);
    EXPECT_NEAR(c.tfar * -c.dir.z, p.clip_end, 1e-4f);
}

TEST(RenderCamera, PortraitAutoFitUsesSensorWidthOnTheLargerSide) {
    CameraParams p;
    p.width = 48; p.height = 64; p.lens_mm = 35; p.sensor_width = 36; p.shift_x = 0.1f; p.shift_y = -0.2f;
    Camera cam(p, {identity()});
    Vec3f lo = cam.plane_point(0, 0), hi = cam.plane_point(48, 64);
    const float k = 36.0f / 35.0f;
    EXPECT_NEAR(lo.y, (-0.5f - 0.2f) * k, 1e-6f);
    EXPECT_NEAR(hi.y, (0.5f - 0.2f) * k, 1e-6f);
    EXPECT_NEAR(lo.x, (-0.5f * 48.0f / 64.0f + 0.1f) * k, 1e-6f);
    p.sensor_fit = SensorFit::Vertical; p.sensor_height = 24; p.width = 64; p.height = 48;
    p.shift_x = 0; p.shift_y = 0;
    Camera v(p, {identity()});
    EXPECT_NEAR(v.plane_point(0, 48).y, 0.5f * 24.0f / 35.0f, 1e-6f);
    EXPECT_NEAR(v.plane_point(64, 0).x, 0.5f * 64.0f / 48.0f * 24.0f / 35.0f, 1e-6f);
}

TEST(RenderCamera, PixelAspectWidensPixels) {
    CameraParams p;
    p.width = 40; p.height = 40; p.pixel_aspect_x = 2.0f; p.pixel_aspect_y = 1.0f;  // X = 80 > Y = 40
    Camera cam(p, {identity()});
    const Vec3f a = cam.plane_point(0, 0), b = cam.plane_point(1, 1);
    EXPECT_NEAR((b.x - a.x) / (b.y - a.y), 2.0f, 1e-5f);             // each pixel twice as wide as high
    EXPECT_NEAR(cam.plane_point(40, 0).x, 0.5f * 36.0f / 50.0f, 1e-6f); // horizontal fit: full sensor width
}

TEST(RenderCamera, OrthographicAndMotion) {
    CameraParams p;
    p.type = CameraType::Orthographic; p.width = 100; p.height = 50; p.ortho_scale = 4.0f;
    Affine t0 = identity(), t1 = identity();
    t1.m[0][3] = 2.0f;  // moves +2 in x over the shutter
    Camera cam(p, {t0, t1});
    Ray r = cam.generate_ray(100.0f, 50.0f, 0.0f);  // top right corner at t = 0
    EXPECT_NEAR(r.org.x, 2.0f, 1e-6f);
    EXPECT_NEAR(r.org.y, 1.0f, 1e-6f);
    EXPECT_NEAR(r.dir.z, -1.0f, 1e-6f);
    Ray m = cam.generate_ray(50.0f, 25.0f, 0.25f);
    EXPECT_NEAR(m.org.x, 0.5f, 1e-6f);
    EXPECT_NEAR(cam.depth({0, 0, -7}, 0.3f), 7.0f, 1e-5f);
}

TEST(RenderFilter, BlackmanHarrisProfileAndBox) {
    PixelFilter bh(FilterType::BlackmanHarris, 1.5f), box(FilterType::Box, 1.5f);
    double m = 0.0, m2 = 0.0, mx = 0.0;
    const int n = 100000;
    for (int i = 0; i < n; ++i) {
        const float u = (i + 0.5f) / n;
        const float v = bh.sample(u);
        m += v; m2 += double(v) * v; mx = std::max(mx, double(std::fabs(v)));
        const float b = box.sample(u);
        ASSERT_LE(std::fabs(b), 0.5f + 1e-6f);
    }
    EXPECT_NEAR(m / n, 0.0, 1e-3);
    EXPECT_LE(mx, 1.5 + 1e-6);
    // Variance of the Blackman-Harris window over [-1.5, 1.5] (numerical integration).
    double num = 0, den = 0;
    for (int i = 0; i < 30000; ++i) {
        const double v = -1.5 + 3.0 * (i + 0.5) / 30000.0;
        const double phi = 2 * M_PI * (v / 3.0 + 0.5);
        const double f = 0.35875 - 0.48829 * cos(phi) + 0.14128 * cos(2 * phi) - 0.01168 * cos(3 * phi);
        num += f * v * v; den += f;
    }
    EXPECT_NEAR(m2 / n, num / den, 2e-3);
    // An edge seen through the filter: fraction of samples beyond +0.5 px (note: 0.1186).
    int beyond = 0;
    for (int i = 0; i < n; ++i) beyond += bh.sample((i + 0.5f) / n) > 0.5f;
    EXPECT_NEAR(double(beyond) / n, 0.1186, 2e-3);
}

TEST(RenderShutter, RampCurveMeanTwoThirds) {
    Shutter ramp(std::vector<float>{0.0f, 1.0f});
    double m = 0.0;
    for (int i = 0; i < 10000; ++i) m += ramp.time((i + 0.5f) / 10000.0f);
    EXPECT_NEAR(m / 10000.0, 2.0 / 3.0, 2e-3);
    Shutter flat;
    EXPECT_EQ(flat.time(0.3f), 0.3f);
    EXPECT_THROW(Shutter(std::vector<float>{0.0f, 0.0f}), std::invalid_argument);
}

// Monte Carlo irradiance of a light at point p with normal n, through sample_light.
static double irradiance(const Light& l, Vec3f p, Vec3f n, int n_side = 256) {
    double e = 0.0;
    for (int i = 0; i < n_side; ++i)
        for (int j = 0; j < n_side; ++j) {
            LightSample s;
            if (!sample_light(l, p, {(i + 0.5f) / n_side, (j + 0.5f) / n_side}, s)) continue;
            const float c = dot(n, s.wi);
            if (c > 0.0f) e += s.Li.x * c / s.pdf;
        }
    return e / (double(n_side) * n_side);
}

TEST(RenderLights, PointLightIrradianceClosedForm) {
    Light l;
    l.type = LightType::Point; l.strength = Vec3f(100.0f); l.radius = 0.25f; l.position = {0, 0, 2};
    l.finalize();
    EXPECT_NEAR(irradiance(l, {0, 0, 0}, {0, 0, 1}), 100.0 / (4 * M_PI * (4 + 0.0625)), 1e-3);
    l.radius = 0.0f; l.finalize();
    EXPECT_NEAR(irradiance(l, {0, 0, 0}, {0, 0, 1}), 100.0 / (4 * M_PI * 4), 1e-4);
}

TEST(RenderLights, DiskAreaLightClosedForm) {
    Light l;
    l.type = LightType::AreaEllipse; l.strength = Vec3f(10.0f); l.position = {0, 0, 1.5f};
    l.direction = {0, 0, -1}; l.axis_u = {2, 0, 0}; l.axis_v = {0, 2, 0};  // disk of radius 1
    l.finalize();
    // Lambertian disk of radiance L = P / (4A): E = pi L R^2 / (h^2 + R^2) on axis.
    const double L = 10.0 / (4.0 * M_PI);
    EXPECT_NEAR(irradiance(l, {0, 0, 0}, {0, 0, 1}, 512), M_PI * L / (2.25 + 1.0), 2e-3);
    // One-sided: nothing below the back.
    EXPECT_EQ(irradiance(l, {0, 0, 3}, {0, 0, -1}), 0.0);
}

TEST(RenderLights, SunIrradiance) {
    Light l;
    l.type = LightType::Sun; l.strength = Vec3f(3.0f); l.direction = {0, 0, -1}; l.angle = float(M_PI) * 10 / 180;
    l.finalize();
    const double R = std::tan(M_PI * 5 / 180);
    EXPECT_NEAR(irradiance(l, {0, 0, 0}, {0, 0, 1}), 3.0 * (2 / (R * R)) * (std::sqrt(1 + R * R) - 1), 1e-4);
    LightHit h;
    EXPECT_TRUE(eval_distant_light(l, {0, 0, 1}, h));
    EXPECT_FALSE(eval_distant_light(l, normalize(Vec3f(0.2f, 0, 1)), h));
}

TEST(RenderLights, SpotFactorKeepsCosine) {
    Light l;
    l.type = LightType::Spot; l.spot_size = float(M_PI) * 120 / 180; l.spot_blend = 0.0f; l.direction = {0, 0, -1};
    l.finalize();
    const Vec3f d = normalize(Vec3f(1, 0, -1));  // 45 degrees off axis, inside the 60 degree half-angle
    EXPECT_NEAR(l.spot_factor(d), std::cos(M_PI / 4), 1e-6);
    EXPECT_EQ(l.spot_factor(normalize(Vec3f(1, 0, -0.3f))), 0.0f);
}

TEST(RenderLights, SampledDirectionsHitTheLightWithTheSamePdf) {
    // MIS needs sample_light and intersect_light / eval_distant_light to agree on radiance and pdf.
    std::vector<Light> ls(5);
    ls[0].type = LightType::Point; ls[0].radius = 0.3f; ls[0].position = {0.5f, 0.2f, 2.0f};
    ls[1].type = LightType::Spot; ls[1].radius = 0.2f; ls[1].position = {0.0f, 0.0f, 2.5f};
    ls[1].direction = normalize(Vec3f(0.1f, 0.0f, -1.0f)); ls[1].spot_size = 1.2f; ls[1].spot_blend = 0.5f;
    ls[2].type = LightType::AreaRect; ls[2].position = {0, 0, 1.5f}; ls[2].axis_u = {0.8f, 0, 0};
    ls[2].axis_v = {0, 0.5f, 0.2f}; ls[2].direction = normalize(cross(ls[2].axis_v, ls[2].axis_u));
    ls[2].spread = 1.5f;
    ls[3] = ls[2]; ls[3].type = LightType::AreaEllipse;
    ls[4].type = LightType::Sun; ls[4].direction = normalize(Vec3f(0.3f, 0.1f, -1.0f)); ls[4].angle = 0.3f;
    for (size_t li = 0; li < ls.size(); ++li) {
        Light& l = ls[li];
        l.strength = Vec3f(5.0f);
        l.finalize();
        PixelSampler smp(7);
        int checked = 0;
        for (uint32_t i = 0; i < 64; ++i) {
            const Vec3f p(0.1f, -0.2f, 0.0f);
            LightSample s;
            if (!sample_light(l, p, smp.get2(i, 0), s)) continue;
            LightHit h;
            Ray r;
            r.org = p; r.dir = s.wi;
            const bool hit = l.type == LightType::Sun ? eval_distant_light(l, s.wi, h)
                                                      : intersect_light(l, r, 0.0f, 1e30f, h);
            ASSERT_TRUE(hit) << "light " << li << " sample " << i;
            EXPECT_NEAR(h.pdf, s.pdf, 2e-3f * s.pdf) << "light " << li;
            EXPECT_NEAR(h.Le.x, s.Li.x, 2e-3f * s.Li.x) << "light " << li;
            if (l.type != LightType::Sun) {
                EXPECT_NEAR(h.t, s.dist, 1e-4f * s.dist);
            }
            ++checked;
        }
        EXPECT_GT(checked, 16) << "light " << li;
    }
}

TEST(RenderLights, Cycles4LightsSampleAndHitWithTheSamePdf) {
    // The Cycles 4.x model: sphere point and spot lights (outside and inside the sphere), a scaled spot,
    // the sun's cone. MIS needs sample_light and intersect_light / eval_distant_light to agree.
    std::vector<Light> ls(6);
    ls[0].type = LightType::Point; ls[0].radius = 0.4f; ls[0].position = {0.5f, 0.2f, 2.0f};
    ls[1].type = LightType::Spot; ls[1].radius = 0.3f; ls[1].position = {0.0f, 0.0f, 2.5f};
    ls[1].direction = normalize(Vec3f(0.1f, 0.0f, -1.0f)); ls[1].spot_size = 1.2f; ls[1].spot_blend = 0.5f;
    ls[2] = ls[0]; ls[2].position = {0.2f, -0.1f, 0.1f};  // the shading point is inside this sphere
    ls[3] = ls[1]; ls[3].sphere = false;
    const float inv[9] = {1, 0, 0, 0, 2, 0, 0, 0, 1};  // the inverse of scale (1, 0.5, 1)
    std::copy(inv, inv + 9, ls[3].spot_inverse);
    ls[4].type = LightType::Sun; ls[4].direction = normalize(Vec3f(0.3f, 0.1f, -1.0f)); ls[4].angle = 0.3f;
    ls[5] = ls[4]; ls[5].angle = 0.0092f;  // Blender's default 0.526 degrees
    for (size_t li = 0; li < ls.size(); ++li) {
        Light& l = ls[li];
        l.cycles4 = true;
        if (l.type != LightType::Sun && li != 3) l.sphere = true;
        l.strength = Vec3f(5.0f);
        l.finalize();
        PixelSampler smp(7);
        int checked = 0;
        for (uint32_t i = 0; i < 64; ++i) {
            const Vec3f p(0.1f, -0.2f, 0.0f);
            LightSample s;
            if (!sample_light(l, p, smp.get2(i, 0), s)) continue;
            LightHit h;
            Ray r;
            r.org = p; r.dir = s.wi;
            const bool hit = l.type == LightType::Sun ? eval_distant_light(l, s.wi, h)
                                                      : intersect_light(l, r, 0.0f, 1e30f, h);
            ASSERT_TRUE(hit) << "light " << li << " sample " << i;
            EXPECT_NEAR(h.pdf, s.pdf, 2e-3f * s.pdf) << "light " << li;
            EXPECT_NEAR(h.Le.x, s.Li.x, 2e-3f * s.Li.x) << "light " << li;
            if (l.type != LightType::Sun) {
                EXPECT_NEAR(h.t, s.dist, 1e-3f * s.dist) << "light " << li;
            }
            ++checked;
        }
        EXPECT_GT(checked, 16) << "light " << li;
    }
    // The sun's normal irradiance is its strength; a sphere's is P / (4 pi d^2) (no + r^2).
    EXPECT_NEAR(irradiance(ls[4], {0, 0, 0}, -ls[4].direction), 5.0, 2e-4);
    Light pt;
    pt.type = LightType::Point; pt.strength = Vec3f(100.0f); pt.radius = 0.5f; pt.position = {0, 0, 2};
    pt.cycles4 = true; pt.sphere = true;
    pt.finalize();
    EXPECT_NEAR(irradiance(pt, {0, 0, 0}, {0, 0, 1}), 100.0 / (4 * M_PI * 4), 1e-3);
}
